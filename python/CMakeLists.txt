# The Python extension fourierbsdf._core (nanobind), built by scikit-build-core
# from the repository root's pyproject.toml. The library itself is the
# header-only fourierbsdf target of the root CMakeLists.txt (no copy).
cmake_minimum_required(VERSION 3.20)
project(fourierbsdf_python LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# The root project as a sub-project: tools, tests, examples, benchmarks are
# OFF there by default; no install rules of the C++ package in the wheel.
set(FBSDF_INSTALL OFF CACHE BOOL "" FORCE)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. fourierbsdf EXCLUDE_FROM_ALL)

find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(nanobind CONFIG REQUIRED)

# NOMINSIZE: the queries want -O3, not the -Os nanobind uses by default.
nanobind_add_module(_core NB_STATIC NOMINSIZE src/module.cpp)
target_link_libraries(_core PRIVATE fourierbsdf::fourierbsdf)
install(TARGETS _core LIBRARY DESTINATION fourierbsdf)
