#pragma once

// Little-endian reading and writing of whole files, with every read checked
// against the file's length (the readers report which field ran short).

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "../../error.hpp"

namespace fbsdf {
namespace detail {

inline bool host_is_little_endian() noexcept {
    const uint32_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

inline void byteswap4(void *data, size_t count) noexcept {
    unsigned char *p = static_cast<unsigned char *>(data);
    for (size_t k = 0; k < count; ++k, p += 4) {
        std::swap(p[0], p[3]);
        std::swap(p[1], p[2]);
    }
}

// a * b, or false on uint64 overflow.
inline bool mul_u64(uint64_t a, uint64_t b, uint64_t &out) noexcept {
    if (a != 0 && b > UINT64_MAX / a)
        return false;
    out = a * b;
    return true;
}

// Little-endian values at p, whatever the host's byte order.
inline uint16_t get_u16(const unsigned char *p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint32_t get_u32(const unsigned char *p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
inline uint64_t get_u64(const unsigned char *p) {
    return uint64_t(get_u32(p)) | uint64_t(get_u32(p + 4)) << 32;
}
inline float get_f32(const unsigned char *p) {
    uint32_t v = get_u32(p);
    float f;
    std::memcpy(&f, &v, 4);
    return f;
}

// Sequential reader over a file opened in binary mode.
class FileReader {
public:
    explicit FileReader(const std::string &path) : path_(path), in_(path, std::ios::binary) {
        if (!in_)
            FBSDF_THROW Error(path + ": cannot open file");
        in_.seekg(0, std::ios::end);
        const std::streamoff end = in_.tellg();
        if (end < 0)
            FBSDF_THROW Error(path + ": cannot determine the file's size (not a regular file?)");
        size_ = uint64_t(end);
        in_.seekg(0, std::ios::beg);
    }
    uint64_t size() const noexcept { return size_; }
    uint64_t position() const noexcept { return pos_; }
    const std::string &path() const noexcept { return path_; }

    void read_bytes(void *dst, uint64_t bytes, const std::string &field) {
        if (bytes > size_ - pos_)
            FBSDF_THROW Error(path_ + ": " + field + ": file ends at byte " +
                              std::to_string(size_) + ", " + std::to_string(bytes) +
                              " bytes expected at " + std::to_string(pos_));
        if (bytes > 0 && !in_.read(static_cast<char *>(dst), std::streamsize(bytes)))
            FBSDF_THROW Error(path_ + ": " + field + ": read error");
        pos_ += bytes;
    }
    // count 4-byte little-endian words (uint32 or float)
    template <typename W>
    void read_words(W *dst, uint64_t count, const std::string &field) {
        static_assert(sizeof(W) == 4, "4-byte words");
        read_bytes(dst, count * 4, field);
        if (!host_is_little_endian())
            byteswap4(dst, size_t(count));
    }
    // Moves to byte `at` (random access: the .fbsdf reader reads one section
    // at a time, at the offsets of its directory).
    void seek(uint64_t at, const std::string &field) {
        if (at > size_)
            FBSDF_THROW Error(path_ + ": " + field + ": offset " + std::to_string(at) +
                              " lies past the end of the file (" + std::to_string(size_) +
                              " bytes)");
        if (!in_.seekg(std::streamoff(at), std::ios::beg))
            FBSDF_THROW Error(path_ + ": " + field + ": seek error");
        pos_ = at;
    }
    void skip(uint64_t bytes, const std::string &field) {
        if (bytes > size_ - pos_)
            FBSDF_THROW Error(path_ + ": " + field + ": file ends before the section's " +
                              std::to_string(bytes) + " bytes");
        pos_ += bytes;
        in_.seekg(std::streamoff(pos_), std::ios::beg);
    }
    // Frees the stream's buffer; reads after this fail with a read error.
    void close() { in_.close(); }

private:
    std::string path_;
    std::ifstream in_;
    uint64_t size_ = 0, pos_ = 0;
};

// Random access to the bytes of an .fbsdf file, held in memory or read from
// disk on demand: the reader takes one section at a time (section 6), so a
// file is never held whole while it is decoded. Callers check the bounds.
class MemoryBytes {
public:
    MemoryBytes(const unsigned char *data, uint64_t size) : data_(data), size_(size) {}
    uint64_t size() const noexcept { return size_; }
    void read(uint64_t at, void *dst, uint64_t bytes, const std::string &) const {
        if (bytes > 0)
            std::memcpy(dst, data_ + at, size_t(bytes));
    }
    void release() noexcept {}

private:
    const unsigned char *data_;
    uint64_t size_;
};

class FileBytes {
public:
    explicit FileBytes(const std::string &path) : in_(path) {}
    uint64_t size() const noexcept { return in_.size(); }
    void read(uint64_t at, void *dst, uint64_t bytes, const std::string &field) {
        in_.seek(at, field);
        in_.read_bytes(dst, bytes, field);
    }
    // No more reads: the stream and its buffer go (the load's peak).
    void release() { in_.close(); }

private:
    FileReader in_;
};

// Little-endian writer into a byte buffer.
class ByteWriter {
public:
    std::vector<unsigned char> bytes;

    void u8(uint8_t v) { bytes.push_back(v); }
    void u16(uint16_t v) {
        bytes.push_back(uint8_t(v));
        bytes.push_back(uint8_t(v >> 8));
    }
    void u32(uint32_t v) {
        for (int k = 0; k < 4; ++k)
            bytes.push_back(uint8_t(v >> (8 * k)));
    }
    void u64(uint64_t v) {
        for (int k = 0; k < 8; ++k)
            bytes.push_back(uint8_t(v >> (8 * k)));
    }
    void f32(float f) {
        uint32_t v;
        std::memcpy(&v, &f, 4);
        u32(v);
    }
    void raw(const void *data, size_t n) {
        const unsigned char *p = static_cast<const unsigned char *>(data);
        bytes.insert(bytes.end(), p, p + n);
    }
    void pad_to(size_t alignment) {
        while (bytes.size() % alignment)
            bytes.push_back(0);
    }
    void save(const std::string &path) const {
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        if (!out)
            FBSDF_THROW Error(path + ": cannot open for writing");
        out.write(reinterpret_cast<const char *>(bytes.data()), std::streamsize(bytes.size()));
        // A small file may still be in the stream's buffer: the error (a
        // full disk) only shows when it is written out.
        out.close();
        if (!out)
            FBSDF_THROW Error(path + ": write error");
    }
};

}  // namespace detail
}  // namespace fbsdf
