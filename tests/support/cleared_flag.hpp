#pragma once

// A library switch (simd::f16c_available(), simd::avx2_available()) cleared
// for a scope and restored even when a REQUIRE throws: the tests run the
// code the CPU would not choose.
namespace fbsdf_test {

struct ClearedFlag {
    bool &flag;
    const bool had;
    explicit ClearedFlag(bool &f) : flag(f), had(f) { flag = false; }
    ~ClearedFlag() { flag = had; }
    ClearedFlag(const ClearedFlag &) = delete;
    ClearedFlag &operator=(const ClearedFlag &) = delete;
};

}  // namespace fbsdf_test
