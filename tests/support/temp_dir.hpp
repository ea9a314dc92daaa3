#pragma once

// The folder for the temporary files of the running test case: ctest runs
// every TEST_CASE as a process of its own, side by side (ctest -j), so two
// cases that write one fixed file name read each other's bytes. Each case
// writes under
//
//   <base>/<test case name, sanitized>_<hash of the name>_<process id>/
//
// (base: FBSDF_TEST_OUTPUT_DIR unless given), created on first use. The name
// keeps letters, digits and '-', every other run of characters becomes one
// '_', and it is cut at 80 characters; the hash of the whole name keeps two
// names that sanitize alike apart, the process id two runs of one case (two
// ctest runs at once). The files stay after the run, to be looked at; when a
// process first uses a case's folder it removes that case's folders of
// processes that have ended (earlier runs), so the output holds one run's.
//
// Header-only and inline: test files compile as unity units, each in a
// namespace of its own, and all of them may include this. Call it from
// inside a test case, on the test's thread (it asks Catch2 for the running
// case's name).

#include <catch2/catch.hpp>

#include <cstdint>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <stdexcept>
#include <string>
#include <system_error>

#if defined(_WIN32)
#include <process.h>
#else
#include <signal.h>
#include <unistd.h>
#endif

namespace fbsdf_test {

// The running test case's name as a file name: [A-Za-z0-9-] and '_'.
inline std::string sanitized_case_name(const std::string &name) {
    std::string out;
    for (char ch : name) {
        const bool keep = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                          (ch >= '0' && ch <= '9') || ch == '-';
        if (keep)
            out += ch;
        else if (!out.empty() && out.back() != '_')
            out += '_';
        if (out.size() >= 80)
            break;
    }
    while (!out.empty() && out.back() == '_')
        out.pop_back();
    return out.empty() ? std::string("test_case") : out;
}

inline long case_process_id() {
#if defined(_WIN32)
    return long(_getpid());
#else
    return long(getpid());
#endif
}

// Removes base/<stem><pid> for every pid but this process's whose process
// has ended (a live one may be another run of the case: left alone).
inline void remove_ended_case_dirs(const std::string &base, const std::string &stem) {
#if defined(_WIN32)
    (void)base;
    (void)stem;
#else
    std::error_code ec;
    for (const auto &e : std::filesystem::directory_iterator(base, ec)) {
        const std::string leaf = e.path().filename().string();
        if (leaf.size() <= stem.size() || leaf.compare(0, stem.size(), stem) != 0)
            continue;
        char *end = nullptr;
        const long pid = std::strtol(leaf.c_str() + stem.size(), &end, 10);
        if (*end != '\0' || pid <= 0 || pid == case_process_id())
            continue;
        if (kill(pid_t(pid), 0) != 0 && errno == ESRCH) {
            std::error_code ignored;
            std::filesystem::remove_all(e.path(), ignored);
        }
    }
#endif
}

// <base>/<case>_<hash>_<pid>, created if absent (throws if it cannot be).
inline std::string case_temp_dir(const std::string &base) {
    const std::string name = Catch::getResultCapture().getCurrentTestName();
    uint32_t h = 2166136261u;  // FNV-1a: the same on every platform and run
    for (unsigned char ch : name)
        h = (h ^ ch) * 16777619u;
    char hash[16], pid[24];
    std::snprintf(hash, sizeof hash, "_%08x_", unsigned(h));
    std::snprintf(pid, sizeof pid, "%ld", case_process_id());
    const std::string stem = sanitized_case_name(name) + hash;
    const std::string dir = base + "/" + stem + pid;
    static std::set<std::string> seen;  // the folders this process has set up
    if (seen.insert(dir).second)
        remove_ended_case_dirs(base, stem);
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec)
        throw std::runtime_error("cannot create the test case's folder " + dir + ": " +
                                 ec.message());
    return dir;
}

#ifdef FBSDF_TEST_OUTPUT_DIR
inline std::string case_temp_dir() { return case_temp_dir(FBSDF_TEST_OUTPUT_DIR); }

// A file of that folder.
inline std::string case_temp_path(const std::string &file) { return case_temp_dir() + "/" + file; }
#endif

}  // namespace fbsdf_test
