#pragma once

// Command-line helpers shared by the benchmark programs: every bad argument
// is reported with the program and option name, then usage(2) is called.

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

namespace bench {

// A table's name in BENCH / GRID lines: the file name without .bsdf / .fbsdf.
inline std::string table_label(const std::string &path) {
    std::string base = path.substr(path.find_last_of('/') + 1);
    for (const char *ext : {".bsdf", ".fbsdf"}) {
        const size_t l = std::strlen(ext);
        if (base.size() > l && base.compare(base.size() - l, l, ext) == 0)
            return base.substr(0, base.size() - l);
    }
    return base;
}

inline std::vector<std::string> split_list(const std::string &s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ','))
        if (!item.empty())
            out.push_back(item);
    return out;
}

struct Args {
    const char *program;
    int argc;
    char **argv;
    void (*usage)(int);

    [[noreturn]] void fail(const std::string &msg) const {
        std::fprintf(stderr, "%s: %s\n", program, msg.c_str());
        usage(2);
        std::exit(2);
    }
    // The value after option argv[i] (advances i).
    std::string value(int &i) const {
        if (i + 1 >= argc)
            fail(std::string(argv[i]) + " needs a value");
        return argv[++i];
    }
    size_t count(int &i) const {
        std::string v = value(i);
        char *end = nullptr;
        unsigned long long n = std::strtoull(v.c_str(), &end, 10);
        if (!end || *end || n == 0)
            fail(std::string(argv[i - 1]) + ": expected a positive integer, got '" + v + "'");
        return size_t(n);
    }
    double number(int &i) const {
        std::string v = value(i);
        char *end = nullptr;
        double x = std::strtod(v.c_str(), &end);
        if (!end || *end || !(x > 0))
            fail(std::string(argv[i - 1]) + ": expected a positive number, got '" + v + "'");
        return x;
    }
};

}  // namespace bench
