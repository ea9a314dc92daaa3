# Tests. Every tests/test_*.cpp is compiled into ONE executable, fbsdf_tests
# (Catch2 v2: its implementation and main in catch_main.cpp); every
# TEST_CASE becomes one ctest test. The files compile as two unity units
# (fbsdf_unity_build): each puts its code in a namespace named for the file
# (namespace test_eval { ... }), so that their helpers cannot collide.

find_package(Catch2 REQUIRED)   # Debian: /usr/lib/cmake/Catch2, target Catch2::Catch2
include(Catch)                  # catch_discover_tests (Catch2Config adds its dir to the module path)

get_filename_component(_fbsdf_default_shared_data "${fourierbsdf_SOURCE_DIR}/../shared/data" ABSOLUTE)
set(FBSDF_SHARED_DATA_DIR "${_fbsdf_default_shared_data}" CACHE PATH
    "Folder with the shared reference tables (*.bsdf, *.ref.txt); tests skip if it is absent")

file(GLOB FBSDF_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(SORT FBSDF_TEST_SOURCES)
# A subset of those files, by name (test_eval.cpp;test_spline.cpp): what
# scripts/run-sanitizers.sh builds, the files that hold the tests it runs
# (compiling the others under ASan + UBSan took minutes). Empty: all.
set(FBSDF_TEST_FILES "" CACHE STRING "Test files to compile into fbsdf_tests (default: all)")
if(FBSDF_TEST_FILES)
    set(_fbsdf_selected)
    foreach(_f IN LISTS FBSDF_TEST_FILES)
        if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_f})
            message(FATAL_ERROR "FBSDF_TEST_FILES: no file tests/${_f}")
        endif()
        list(APPEND _fbsdf_selected ${CMAKE_CURRENT_SOURCE_DIR}/${_f})
    endforeach()
    set(FBSDF_TEST_SOURCES ${_fbsdf_selected})
endif()

# Catch2's implementation and main, once for every test executable below
# (catch_main.cpp; each defines fbsdf_test_skip()).
# Compiled at -O1 and without the sanitizers (FBSDF_SANITIZERS): it is
# Catch2's code, not ours, and at -O3 it was the slowest file of the build
# (17 s with GCC, 33 s with Clang under ASan + UBSan; 12 s and 13 s now).
# Sanitized executables link it as they link other uninstrumented code.
add_library(fbsdf_catch_main OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/catch_main.cpp)
target_link_libraries(fbsdf_catch_main PRIVATE fbsdf_warning_flags Catch2::Catch2)
target_compile_options(fbsdf_catch_main PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-O1>)
target_compile_features(fbsdf_catch_main PRIVATE cxx_std_17)

add_executable(fbsdf_tests ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp ${FBSDF_TEST_SOURCES}
    $<TARGET_OBJECTS:fbsdf_catch_main>)
target_link_libraries(fbsdf_tests PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings Catch2::Catch2)
# test_cmake_smoke.cpp checks what the umbrella header alone brings: it keeps
# a translation unit of its own.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/test_cmake_smoke.cpp PROPERTIES
    SKIP_UNITY_BUILD_INCLUSION ON)
fbsdf_unity_build(fbsdf_tests)
target_compile_features(fbsdf_tests PRIVATE cxx_std_17)
target_compile_definitions(fbsdf_tests PRIVATE
    FBSDF_SHARED_DATA_DIR="${FBSDF_SHARED_DATA_DIR}"
    FBSDF_SOURCE_DIR="${fourierbsdf_SOURCE_DIR}"
    FBSDF_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output"
    FBSDF_EXPECTED_VERSION_MAJOR=${PROJECT_VERSION_MAJOR}
    FBSDF_EXPECTED_VERSION_MINOR=${PROJECT_VERSION_MINOR}
    FBSDF_EXPECTED_VERSION_PATCH=${PROJECT_VERSION_PATCH}
    FBSDF_EXPECTED_VERSION_STRING="${PROJECT_VERSION}")
# Without the AVX2 copy of the queries (bsdf.hpp): it doubles the query code
# that each of these files compiles, and avx2_dispatch_copy below checks,
# bit for bit, that it gives this code's results. The shared-data tests, the
# tools, the benchmarks and minipt keep it. (All files of one executable
# must agree on FBSDF_NO_DISPATCH: BSDF<T> differs with it.)
target_compile_definitions(fbsdf_tests PRIVATE FBSDF_NO_DISPATCH)
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/output)

# -w NoTests: a ctest test whose filter matches no test case fails (exit 2)
# instead of passing with "No tests ran". A ';' in a TEST_CASE name splits it
# into two ctest names (a CMake list), neither of which matches: two cases of
# test_tool.cpp ran nowhere that way.
catch_discover_tests(fbsdf_tests
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    EXTRA_ARGS -w NoTests
    PROPERTIES LABELS "unit"
    DISCOVERY_TIMEOUT 60)

# ---------------------------------------------------------------------------
# Packaging tests: a tiny consumer project (tests/consumer/) built against
#   install_consumer       - `cmake --install` of this build + find_package(fourierbsdf CONFIG)
#   subdirectory_consumer  - add_subdirectory(<repo root>) with the default (OFF) sub-options
# Both are driven by tests/consumer/run_consumer_test.cmake so that one ctest test runs
# every step (install, configure, build, run) and fails if any step fails.
set(_fbsdf_consumer_common
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DFBSDF_ROOT=${fourierbsdf_SOURCE_DIR}
    -DFBSDF_BINARY_DIR=${fourierbsdf_BINARY_DIR}
    -DGENERATOR=${CMAKE_GENERATOR}
    -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DCONFIG=$<CONFIG>)

add_test(NAME install_consumer
    COMMAND ${CMAKE_COMMAND}
        -DMODE=package
        -DINSTALL_PREFIX=${CMAKE_BINARY_DIR}/install_test
        -DCONSUMER_BINARY_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_package
        ${_fbsdf_consumer_common}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)

add_test(NAME subdirectory_consumer
    COMMAND ${CMAKE_COMMAND}
        -DMODE=subdirectory
        -DCONSUMER_BINARY_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_subdirectory
        ${_fbsdf_consumer_common}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)

set_tests_properties(install_consumer subdirectory_consumer PROPERTIES
    LABELS "packaging"
    TIMEOUT 600)

# Cross-checks against the reference tables of ../shared/data (FBSDF_SHARED_DATA_DIR):
# their own executable, whose main exits 77 when the folder is absent so that ctest
# reports the test as skipped (a fresh clone has no ../shared).
file(GLOB FBSDF_SHARED_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shared_data/test_*.cpp)
list(SORT FBSDF_SHARED_TEST_SOURCES)
add_executable(fbsdf_shared_data_tests ${CMAKE_CURRENT_SOURCE_DIR}/shared_data/main.cpp
    ${FBSDF_SHARED_TEST_SOURCES} $<TARGET_OBJECTS:fbsdf_catch_main>)
target_link_libraries(fbsdf_shared_data_tests PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings
    Catch2::Catch2)
target_compile_features(fbsdf_shared_data_tests PRIVATE cxx_std_17)
target_compile_definitions(fbsdf_shared_data_tests PRIVATE
    FBSDF_SHARED_DATA_DIR="${FBSDF_SHARED_DATA_DIR}")
add_test(NAME shared_data_reference COMMAND fbsdf_shared_data_tests)
set_tests_properties(shared_data_reference PROPERTIES SKIP_RETURN_CODE 77 LABELS "shared")

# test_tool.cpp runs the fbsdf executable when the tools are built.
if(TARGET fbsdf)
    target_compile_definitions(fbsdf_tests PRIVATE FBSDF_TOOL_PATH="$<TARGET_FILE:fbsdf>")
    add_dependencies(fbsdf_tests fbsdf)
endif()

# The query paths compiled for AVX2 + FMA + F16C (simd.hpp's 32-byte vectors,
# fused multiply-adds, binary16 conversions), which the default flags never build: only the test file gets
# the flags, so that main can skip (exit 77) on a CPU without them. Tuned as
# -march=native is on a Zen CPU: with that scheduling GCC contracted the
# luminance series of pdf() and eval_pdf() into FMAs differently (about a
# fifth of sample().pdf off pdf() by an ulp) until FBSDF_NO_CONTRACT_BEGIN.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    add_executable(fbsdf_avx_tests ${CMAKE_CURRENT_SOURCE_DIR}/avx/main.cpp
        ${CMAKE_CURRENT_SOURCE_DIR}/avx/test_avx_paths.cpp $<TARGET_OBJECTS:fbsdf_catch_main>)
    set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/avx/test_avx_paths.cpp PROPERTIES
        COMPILE_OPTIONS "-mavx2;-mfma;-mf16c;-mtune=znver3")
    target_include_directories(fbsdf_avx_tests PRIVATE ${fourierbsdf_SOURCE_DIR}/bench)
    target_link_libraries(fbsdf_avx_tests PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings
        Catch2::Catch2)
    target_compile_features(fbsdf_avx_tests PRIVATE cxx_std_17)
    add_test(NAME avx2_query_paths COMMAND fbsdf_avx_tests)
    set_tests_properties(avx2_query_paths PROPERTIES SKIP_RETURN_CODE 77 LABELS "unit")
endif()

# The same bits whatever the flags (docs/api.md): tests/bits/query_bits.cpp
# built with the default flags and with -mavx2 -mfma (where the compiler may
# fuse multiply-adds outside the library's no-contraction regions) must
# print the same hash of many queries; skipped (77) on a CPU without AVX2 +
# FMA. The default build leaves out the AVX2 copy (avx2_dispatch_copy
# compares that one), which halves its compile.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    add_executable(fbsdf_query_bits ${CMAKE_CURRENT_SOURCE_DIR}/bits/query_bits.cpp)
    add_executable(fbsdf_query_bits_fma ${CMAKE_CURRENT_SOURCE_DIR}/bits/query_bits.cpp)
    target_compile_definitions(fbsdf_query_bits PRIVATE FBSDF_NO_DISPATCH)
    target_compile_options(fbsdf_query_bits_fma PRIVATE -mavx2 -mfma -mf16c -mtune=znver3)
    foreach(t fbsdf_query_bits fbsdf_query_bits_fma)
        target_link_libraries(${t} PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings)
        target_compile_features(${t} PRIVATE cxx_std_17)
    endforeach()
    add_test(NAME fma_build_same_bits
        COMMAND fbsdf_query_bits --compare $<TARGET_FILE:fbsdf_query_bits_fma>)
    set_tests_properties(fma_build_same_bits PROPERTIES SKIP_RETURN_CODE 77 LABELS "unit")
endif()

# A program built with -fno-exceptions (tests/noexcept/): tables load and
# answer as written, and a bad file aborts with the library's message
# (FBSDF_THROW, error.hpp; docs/api.md).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    add_executable(fbsdf_no_exceptions ${CMAKE_CURRENT_SOURCE_DIR}/noexcept/no_exceptions.cpp)
    target_compile_options(fbsdf_no_exceptions PRIVATE -fno-exceptions)
    target_link_libraries(fbsdf_no_exceptions PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings)
    target_compile_features(fbsdf_no_exceptions PRIVATE cxx_std_17)
    add_test(NAME no_exceptions_build
        COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:fbsdf_no_exceptions>
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/output/no_exceptions
            -P ${CMAKE_CURRENT_SOURCE_DIR}/noexcept/run_no_exceptions.cmake)
    set_tests_properties(no_exceptions_build PROPERTIES LABELS "unit")
endif()

# The AVX2 copy of the queries against the default copy (bsdf.hpp), built with
# the default flags; main exits with 77 (skipped) where the build has no copy
# or the CPU does not run it.
add_executable(fbsdf_dispatch_tests ${CMAKE_CURRENT_SOURCE_DIR}/dispatch/test_dispatch.cpp
    $<TARGET_OBJECTS:fbsdf_catch_main>)
target_link_libraries(fbsdf_dispatch_tests PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings
    Catch2::Catch2)
target_compile_features(fbsdf_dispatch_tests PRIVATE cxx_std_17)
add_test(NAME avx2_dispatch_copy COMMAND fbsdf_dispatch_tests)
set_tests_properties(avx2_dispatch_copy PROPERTIES SKIP_RETURN_CODE 77 LABELS "unit")

# The headers compile without a warning under the extra flags renderer builds
# often use: tests/strict/all_headers.cpp includes every public header and
# instantiates the queries, the loaders and the tools' helpers; the compiler
# checks it (-fsyntax-only) with the warnings as errors. A test, not part of
# the build, so that a new compiler's new warning fails here and not in a
# user's build. Also without the AVX2 copy, and compiled for AVX2 + F16C
# (simd.hpp's and half.hpp's other paths).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    set(_fbsdf_strict_flags -std=c++17 -fsyntax-only -Wall -Wextra -Wpedantic -Wconversion
        -Wsign-conversion -Wold-style-cast -Wdouble-promotion -Wshadow -Werror
        -I${fourierbsdf_SOURCE_DIR}/include)
    set(_fbsdf_strict_source ${CMAKE_CURRENT_SOURCE_DIR}/strict/all_headers.cpp)
    add_test(NAME strict_header_warnings
        COMMAND ${CMAKE_CXX_COMPILER} ${_fbsdf_strict_flags} ${_fbsdf_strict_source})
    add_test(NAME strict_header_warnings_no_dispatch
        COMMAND ${CMAKE_CXX_COMPILER} ${_fbsdf_strict_flags} -DFBSDF_NO_DISPATCH
            ${_fbsdf_strict_source})
    set(_fbsdf_strict_tests strict_header_warnings strict_header_warnings_no_dispatch)
    if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
        add_test(NAME strict_header_warnings_avx2
            COMMAND ${CMAKE_CXX_COMPILER} ${_fbsdf_strict_flags} -mavx2 -mfma -mf16c
                ${_fbsdf_strict_source})
        list(APPEND _fbsdf_strict_tests strict_header_warnings_avx2)
    endif()
    # And every public header alone, as the only include of a translation
    # unit, with the same flags (tests/headers/check_headers.cmake).
    add_test(NAME headers_self_contained
        COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER}
            -DINCLUDE_DIR=${fourierbsdf_SOURCE_DIR}/include
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/headers
            "-DFLAGS=${_fbsdf_strict_flags}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/headers/check_headers.cmake)
    list(APPEND _fbsdf_strict_tests headers_self_contained)
    set_tests_properties(${_fbsdf_strict_tests} PROPERTIES LABELS "unit" TIMEOUT 300)
    # About 25 s of one core: started first (ctest -j runs the costliest
    # first), so that it does not run alone at the end of a clean build's run.
    set_tests_properties(headers_self_contained PROPERTIES COST 30)
endif()
