cmake_minimum_required(VERSION 3.20)

# The version lives in exactly one place: include/fourierbsdf/version.hpp.
file(STRINGS "${CMAKE_CURRENT_LIST_DIR}/include/fourierbsdf/version.hpp" _fbsdf_version_lines
     REGEX "^#define FBSDF_VERSION_(MAJOR|MINOR|PATCH) +[0-9]+")
foreach(_part MAJOR MINOR PATCH)
    string(REGEX MATCH "FBSDF_VERSION_${_part} +([0-9]+)" _match "${_fbsdf_version_lines}")
    if(NOT _match)
        message(FATAL_ERROR "fourierbsdf: FBSDF_VERSION_${_part} not found in version.hpp")
    endif()
    set(_fbsdf_version_${_part} "${CMAKE_MATCH_1}")
endforeach()
set(_fbsdf_version "${_fbsdf_version_MAJOR}.${_fbsdf_version_MINOR}.${_fbsdf_version_PATCH}")

project(fourierbsdf
    VERSION ${_fbsdf_version}
    DESCRIPTION "Header-only evaluation and sampling of tabulated Fourier-basis layered BSDFs"
    LANGUAGES CXX)

# Top-level project (built on its own) or add_subdirectory'd into another project?
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
    set(FBSDF_IS_TOP_LEVEL ON)
else()
    set(FBSDF_IS_TOP_LEVEL OFF)
endif()

option(FBSDF_BUILD_TOOLS "Build the fbsdf command-line tool (tools/)" ${FBSDF_IS_TOP_LEVEL})
option(FBSDF_BUILD_TESTS "Build the tests (tests/)" ${FBSDF_IS_TOP_LEVEL})
option(FBSDF_BUILD_EXAMPLES "Build the examples (examples/minipt/)" ${FBSDF_IS_TOP_LEVEL})
option(FBSDF_BUILD_BENCH "Build the benchmarks (bench/)" ${FBSDF_IS_TOP_LEVEL})
option(FBSDF_INSTALL "Generate the install rules" ON)
option(FBSDF_WERROR "Treat warnings as errors in the project's own targets" OFF)
option(FBSDF_UNITY_BUILD
    "Compile the tests, the fbsdf tool and minipt's core as two unity translation units each" ON)
set(FBSDF_SANITIZERS "" CACHE STRING
    "Sanitizers for the project's own targets, e.g. \"address,undefined\" (GCC/Clang)")

if(FBSDF_IS_TOP_LEVEL AND NOT CMAKE_CONFIGURATION_TYPES AND NOT CMAKE_BUILD_TYPE)
    message(STATUS "fourierbsdf: no build type given, using Release")
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
    set_property(CACHE CMAKE_BUILD_TYPE PROPERTY STRINGS Debug Release RelWithDebInfo MinSizeRel)
endif()

if(FBSDF_IS_TOP_LEVEL)
    set(CMAKE_CXX_STANDARD 17)
    set(CMAKE_CXX_STANDARD_REQUIRED ON)
    set(CMAKE_CXX_EXTENSIONS OFF)
    set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

include(GNUInstallDirs)

# ---------------------------------------------------------------------------
# The library: header-only.
add_library(fourierbsdf INTERFACE)
add_library(fourierbsdf::fourierbsdf ALIAS fourierbsdf)
# Under add_subdirectory the headers are system headers to the parent, as an
# installed package's are: a renderer's stricter warnings stay on its own
# code. (Built on its own, the project's targets see their warnings.)
if(FBSDF_IS_TOP_LEVEL)
    set(fbsdf_system_includes "")
else()
    set(fbsdf_system_includes SYSTEM)
endif()
target_include_directories(fourierbsdf ${fbsdf_system_includes} INTERFACE
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The flat include paths of 0.1 (<fourierbsdf/spline.hpp>, ...): one-line
# forwarding headers to the headers' new folders, kept until 0.3.
target_include_directories(fourierbsdf ${fbsdf_system_includes} INTERFACE
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include/compat>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/fourierbsdf_compat>)
target_compile_features(fourierbsdf INTERFACE cxx_std_17)
# Table::load builds the sampling grid beside the rest on a second thread
# (LoadOptions::threads).
find_package(Threads REQUIRED)
target_link_libraries(fourierbsdf INTERFACE Threads::Threads)

# ---------------------------------------------------------------------------
# Warnings (and optional sanitizers) for the project's own executables.
# Not installed, not exported: link it PRIVATE. fbsdf_warning_flags is the
# warnings alone (for code built without the sanitizers: Catch2's main).
add_library(fbsdf_warning_flags INTERFACE)
target_compile_options(fbsdf_warning_flags INTERFACE
    $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-Wall -Wextra -Wpedantic>
    $<$<CXX_COMPILER_ID:MSVC>:/W4>)
if(FBSDF_WERROR)
    target_compile_options(fbsdf_warning_flags INTERFACE
        $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-Werror>
        $<$<CXX_COMPILER_ID:MSVC>:/WX>)
endif()
add_library(fbsdf_warnings INTERFACE)
target_link_libraries(fbsdf_warnings INTERFACE fbsdf_warning_flags)
if(FBSDF_SANITIZERS)
    string(REPLACE ";" "," _fbsdf_san "${FBSDF_SANITIZERS}")
    target_compile_options(fbsdf_warnings INTERFACE
        $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-fsanitize=${_fbsdf_san} -fno-omit-frame-pointer>)
    target_link_options(fbsdf_warnings INTERFACE
        $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-fsanitize=${_fbsdf_san}>)
endif()

# fbsdf_unity_build(TARGET): with FBSDF_UNITY_BUILD, TARGET's sources compile
# as two unity translation units (two, for a build on two cores). Each source
# file instantiates the library's templates (BSDF<float|double> x 1|3 channels
# x f16|f32 storage) again, about 15 s of -O3 per file; fbsdf_tests' 21 files
# took about 400 s of compiler time one by one, and 90 s as two units. Each
# file keeps its helpers in its own namespace so that they can share a unit.
function(fbsdf_unity_build target)
    if(NOT FBSDF_UNITY_BUILD)
        return()
    endif()
    get_target_property(_sources ${target} SOURCES)
    set(_n 0)
    foreach(_s IN LISTS _sources)
        get_source_file_property(_skip ${_s} SKIP_UNITY_BUILD_INCLUSION)
        if(_s MATCHES "\\.cpp$" AND NOT _skip)
            math(EXPR _n "${_n} + 1")
        endif()
    endforeach()
    math(EXPR _batch "(${_n} + 1) / 2")
    if(_batch LESS 1)
        set(_batch 1)
    endif()
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${_batch})
endfunction()

# ---------------------------------------------------------------------------
# Install and package config.
if(FBSDF_INSTALL)
    include(CMakePackageConfigHelpers)
    set(FBSDF_CMAKE_INSTALL_DIR "${CMAKE_INSTALL_DATADIR}/cmake/fourierbsdf"
        CACHE STRING "Where fourierbsdfConfig.cmake is installed (relative to the prefix)")

    install(DIRECTORY include/fourierbsdf DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
    install(DIRECTORY include/compat/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fourierbsdf_compat)
    install(TARGETS fourierbsdf EXPORT fourierbsdfTargets)
    install(EXPORT fourierbsdfTargets
            NAMESPACE fourierbsdf::
            FILE fourierbsdfTargets.cmake
            DESTINATION ${FBSDF_CMAKE_INSTALL_DIR})

    configure_package_config_file(
        ${CMAKE_CURRENT_SOURCE_DIR}/cmake/fourierbsdfConfig.cmake.in
        ${CMAKE_CURRENT_BINARY_DIR}/fourierbsdfConfig.cmake
        INSTALL_DESTINATION ${FBSDF_CMAKE_INSTALL_DIR})
    write_basic_package_version_file(
        ${CMAKE_CURRENT_BINARY_DIR}/fourierbsdfConfigVersion.cmake
        VERSION ${PROJECT_VERSION}
        COMPATIBILITY SameMajorVersion
        ARCH_INDEPENDENT)
    install(FILES
            ${CMAKE_CURRENT_BINARY_DIR}/fourierbsdfConfig.cmake
            ${CMAKE_CURRENT_BINARY_DIR}/fourierbsdfConfigVersion.cmake
            DESTINATION ${FBSDF_CMAKE_INSTALL_DIR})
    install(FILES LICENSE README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
endif()

# ---------------------------------------------------------------------------
# Sub-projects: each only if its CMakeLists.txt exists (they appear over time).
if(FBSDF_BUILD_TESTS)
    enable_testing()
endif()

macro(fbsdf_optional_subdirectory option dir)
    if(${option})
        if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
            add_subdirectory(${dir})
        else()
            message(STATUS "fourierbsdf: ${option} is ON but ${dir}/CMakeLists.txt does not exist, skipping")
        endif()
    endif()
endmacro()

fbsdf_optional_subdirectory(FBSDF_BUILD_TOOLS tools)
fbsdf_optional_subdirectory(FBSDF_BUILD_EXAMPLES examples/minipt)
fbsdf_optional_subdirectory(FBSDF_BUILD_BENCH bench)
fbsdf_optional_subdirectory(FBSDF_BUILD_TESTS tests)
option(FBSDF_BUILD_FUZZ "Build the libFuzzer targets (fuzz/, Clang)" OFF)
fbsdf_optional_subdirectory(FBSDF_BUILD_FUZZ fuzz)

if(FBSDF_IS_TOP_LEVEL)
    message(STATUS "fourierbsdf ${PROJECT_VERSION}: tools=${FBSDF_BUILD_TOOLS} tests=${FBSDF_BUILD_TESTS} "
                   "examples=${FBSDF_BUILD_EXAMPLES} bench=${FBSDF_BUILD_BENCH} "
                   "build type=${CMAKE_BUILD_TYPE}")
endif()
