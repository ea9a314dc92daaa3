# examples/minipt: a small Embree 3 path tracer rendering fourierbsdf materials.
# Needs Embree 3, OpenEXR, libpng and GLM (Debian: libembree-dev libopenexr-dev
# libpng-dev libglm-dev); skipped with a message when one is missing.

find_package(embree 3 QUIET)
find_package(OpenEXR CONFIG QUIET)
find_package(PNG QUIET)
find_path(MINIPT_GLM_INCLUDE_DIR glm/glm.hpp)
if(NOT embree_FOUND OR NOT OpenEXR_FOUND OR NOT PNG_FOUND OR NOT MINIPT_GLM_INCLUDE_DIR)
    message(WARNING "minipt: skipped (needs Embree 3, OpenEXR, libpng and GLM: "
                    "embree=${embree_FOUND} OpenEXR=${OpenEXR_FOUND} PNG=${PNG_FOUND} "
                    "GLM=${MINIPT_GLM_INCLUDE_DIR}); run scripts/install-deps.sh")
    return()
endif()

# Projected tables are cached here (override at run time with MINIPT_CACHE_DIR).
# The cache key includes a hash of the projector's headers, so a changed
# projector never serves stale tables; CMake re-runs when they change.
set(MINIPT_CACHE_DIR "${CMAKE_CURRENT_BINARY_DIR}/tables")
set(_minipt_projector_hash "")
foreach(_h build/project.hpp build/analytic.hpp build/truncate.hpp detail/math/fft.hpp
        build/layered.hpp build/layer.hpp build/layer_sources.hpp build/layer_spec.hpp
        build/quadrature.hpp)
    set(_f "${fourierbsdf_SOURCE_DIR}/include/fourierbsdf/${_h}")
    if(NOT EXISTS "${_f}")
        message(FATAL_ERROR "minipt: the projector header ${_f} does not exist (moved?)")
    endif()
    file(SHA1 "${_f}" _sha)
    string(APPEND _minipt_projector_hash "${_sha}")
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_f}")
endforeach()
string(SHA1 MINIPT_PROJECTOR_HASH "${_minipt_projector_hash}")

add_library(minipt_core STATIC
    src/environment.cpp
    src/image_io.cpp
    src/material.cpp
    src/mesh.cpp
    src/render.cpp
    src/scene.cpp
    src/scene_file.cpp
    src/tables.cpp)
target_include_directories(minipt_core PUBLIC src ${MINIPT_GLM_INCLUDE_DIR})
target_link_libraries(minipt_core
    PUBLIC fourierbsdf::fourierbsdf embree OpenEXR::OpenEXR PNG::PNG
    PRIVATE fbsdf_warnings)
target_compile_features(minipt_core PUBLIC cxx_std_17)
fbsdf_unity_build(minipt_core)
target_compile_definitions(minipt_core PRIVATE
    MINIPT_DEFAULT_CACHE_DIR="${MINIPT_CACHE_DIR}"
    MINIPT_PROJECTOR_HASH="${MINIPT_PROJECTOR_HASH}")
find_package(Threads REQUIRED)
target_link_libraries(minipt_core PUBLIC Threads::Threads)

add_executable(minipt src/main.cpp)
target_link_libraries(minipt PRIVATE minipt_core fbsdf_warnings)

if(FBSDF_BUILD_TESTS)
    find_package(Catch2 REQUIRED)
    add_executable(minipt_tests tests/minipt_tests.cpp)
    target_link_libraries(minipt_tests PRIVATE minipt_core fbsdf_warnings Catch2::Catch2)
    # tests/support/temp_dir.hpp: each test case writes in a folder of its own.
    target_include_directories(minipt_tests PRIVATE ${fourierbsdf_SOURCE_DIR}/tests)
    target_compile_definitions(minipt_tests PRIVATE
        MINIPT_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests"
        MINIPT_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/test_output")
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/test_output)
endif()

# ctest: small images, a few seconds each.
if(FBSDF_BUILD_TESTS)
    foreach(_t furnace mis lambert finite determinism scene)
        add_test(NAME minipt_${_t} COMMAND minipt_tests "[${_t}]")
        set_tests_properties(minipt_${_t} PROPERTIES LABELS "minipt" TIMEOUT 300
            ENVIRONMENT "MINIPT_CACHE_DIR=${MINIPT_CACHE_DIR}")
    endforeach()
    # The command line itself: render, then check what it wrote.
    add_test(NAME minipt_cli_render
        COMMAND minipt --width 40 --height 24 --spp 2 --threads 2 --seed 3
                -o ${CMAKE_CURRENT_BINARY_DIR}/test_output/cli.exr)
    set_tests_properties(minipt_cli_render PROPERTIES FIXTURES_SETUP minipt_cli LABELS "minipt"
        TIMEOUT 300 ENVIRONMENT "MINIPT_CACHE_DIR=${MINIPT_CACHE_DIR}")
    add_test(NAME minipt_cli_output COMMAND minipt_tests "[cli]")
    set_tests_properties(minipt_cli_output PROPERTIES FIXTURES_REQUIRED minipt_cli LABELS "minipt")
    add_test(NAME minipt_cli_bad_flag COMMAND minipt --widht 10)
    set_tests_properties(minipt_cli_bad_flag PROPERTIES WILL_FAIL TRUE LABELS "minipt")
    add_test(NAME minipt_cli_bad_sampler COMMAND minipt --sampler fast --width 8 --height 8)
    set_tests_properties(minipt_cli_bad_sampler PROPERTIES WILL_FAIL TRUE LABELS "minipt")
    add_test(NAME minipt_cli_fourier
        COMMAND minipt --width 40 --height 24 --spp 2 --threads 2 --seed 3 --sampler fourier
                -o ${CMAKE_CURRENT_BINARY_DIR}/test_output/cli_fourier.exr)
    set_tests_properties(minipt_cli_fourier PROPERTIES LABELS "minipt" TIMEOUT 300
        ENVIRONMENT "MINIPT_CACHE_DIR=${MINIPT_CACHE_DIR}")
endif()
