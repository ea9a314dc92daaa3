#pragma once

// FBSDF_NO_CONTRACT_BEGIN ... _END: no FMA contraction in the code between,
// whatever the build's flags (docs/api.md: the queries give the same bits in
// a build with -mfma or -march=native as in the default build). Around the
// queries (bsdf.hpp, detail/query/, detail/math/fourier.hpp) and around
// every header whose code they inline or whose load-time sums give a table, a
// grid, its bits (detail/math/spline.hpp, detail/table/, detail/ringing/,
// ...). GCC chooses per function which products it
// contracts (-mfma -mtune=znver3, as -march=native on a Zen CPU, rounded the
// luminance series of pdf() and of eval_pdf() differently), while
// sample().pdf must be pdf() bit for bit; Clang marks a product as fusable
// where it parses it, so the helpers must be parsed in a region too.
// tests/bits/query_bits.cpp checks both compilers.
#if defined(__clang__)
#define FBSDF_NO_CONTRACT_BEGIN _Pragma("float_control(push)") _Pragma("clang fp contract(off)")
#define FBSDF_NO_CONTRACT_END _Pragma("float_control(pop)")
#elif defined(__GNUC__) && defined(__FMA__)
// GCC 12 also fuses the products of a complex multiply that its SLP
// vectorizer recognizes (a vfmaddsub), whatever fp-contract says: the
// rotation of wo in sample() in double did. Only builds with FMA lose that
// vectorizer here; without FMA there is nothing to fuse.
#define FBSDF_NO_CONTRACT_BEGIN       \
    _Pragma("GCC push_options")       \
    _Pragma("GCC optimize(\"fp-contract=off\", \"no-tree-slp-vectorize\")")
#define FBSDF_NO_CONTRACT_END _Pragma("GCC pop_options")
#elif defined(__GNUC__)
#define FBSDF_NO_CONTRACT_BEGIN \
    _Pragma("GCC push_options") _Pragma("GCC optimize(\"fp-contract=off\")")
#define FBSDF_NO_CONTRACT_END _Pragma("GCC pop_options")
#else
#define FBSDF_NO_CONTRACT_BEGIN
#define FBSDF_NO_CONTRACT_END
#endif
