#pragma once

// Regions compiled without FMA contraction (docs/api.md, "the same bits
// whatever the flags").

// FBSDF_NO_CONTRACT_BEGIN ... _END: no FMA contraction in the code between,
// whatever the build's flags. GCC chooses per function which products it
// contracts (-mfma -mtune=znver3, as -march=native on a Zen CPU, rounds the
// luminance series of pdf() and of eval_pdf() differently), while
// sample().pdf must be pdf() bit for bit; uncontracted, such a build also
// gives the answers of the default and AVX2 copies.
#if defined(__clang__)
#define FBSDF_NO_CONTRACT_BEGIN _Pragma("float_control(push)") _Pragma("clang fp contract(off)")
#define FBSDF_NO_CONTRACT_END _Pragma("float_control(pop)")
#elif defined(__GNUC__)
#define FBSDF_NO_CONTRACT_BEGIN \
    _Pragma("GCC push_options") _Pragma("GCC optimize(\"fp-contract=off\")")
#define FBSDF_NO_CONTRACT_END _Pragma("GCC pop_options")
#else
#define FBSDF_NO_CONTRACT_BEGIN
#define FBSDF_NO_CONTRACT_END
#endif
// The same for Clang alone, around whole headers (spline.hpp, table.hpp,
// ...): Clang marks a product as fusable where it parses it, so the helpers
// that the queries inline, and the load-time sums that give a table its
// bits, must be parsed in such a region too. GCC fuses per function, with
// the options of the function the code is inlined into (the queries'), and
// its optimize pragma would keep these helpers from being inlined into
// callers compiled without it.
#if defined(__clang__)
#define FBSDF_CLANG_NO_CONTRACT_BEGIN FBSDF_NO_CONTRACT_BEGIN
#define FBSDF_CLANG_NO_CONTRACT_END FBSDF_NO_CONTRACT_END
#else
#define FBSDF_CLANG_NO_CONTRACT_BEGIN
#define FBSDF_CLANG_NO_CONTRACT_END
#endif
