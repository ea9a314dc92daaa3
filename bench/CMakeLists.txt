# Benchmarks (docs/bench.md). Built in CI so they keep compiling,
# never run there as timing tests: scripts/bench-report.sh runs them.

find_package(Threads REQUIRED)

add_executable(fbsdf_bench ${CMAKE_CURRENT_SOURCE_DIR}/fbsdf_bench.cpp)
target_include_directories(fbsdf_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fbsdf_bench PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings Threads::Threads)
target_compile_features(fbsdf_bench PRIVATE cxx_std_17)
get_filename_component(_fbsdf_bench_data "${fourierbsdf_SOURCE_DIR}/../shared/data" ABSOLUTE)
target_compile_definitions(fbsdf_bench PRIVATE FBSDF_BENCH_DEFAULT_DATA="${_fbsdf_bench_data}")

# The grid sampler against the Fourier density: variance and time per sample.
add_executable(fbsdf_grid ${CMAKE_CURRENT_SOURCE_DIR}/fbsdf_grid.cpp)
target_include_directories(fbsdf_grid PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fbsdf_grid PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings)
target_compile_features(fbsdf_grid PRIVATE cxx_std_17)

# make_layered's time split and memory on the layering benchmark's stacks
# (docs/layered.md section 7).
add_executable(fbsdf_layered ${CMAKE_CURRENT_SOURCE_DIR}/fbsdf_layered.cpp)
target_link_libraries(fbsdf_layered PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings Threads::Threads)
target_compile_features(fbsdf_layered PRIVATE cxx_std_17)

# Two copies of the library timed side by side (scripts/bench-ab.sh builds
# it from two revisions); built here from this tree twice, a/a.
foreach(_copy a b)
    add_library(fbsdf_ab_copy_${_copy} OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/ab_copy.cpp)
    target_link_libraries(fbsdf_ab_copy_${_copy} PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings)
    target_compile_features(fbsdf_ab_copy_${_copy} PRIVATE cxx_std_17)
    target_compile_definitions(fbsdf_ab_copy_${_copy} PRIVATE FBSDF_AB_COPY=${_copy})
endforeach()
add_executable(fbsdf_ab ${CMAKE_CURRENT_SOURCE_DIR}/fbsdf_ab.cpp
               $<TARGET_OBJECTS:fbsdf_ab_copy_a> $<TARGET_OBJECTS:fbsdf_ab_copy_b>)
target_link_libraries(fbsdf_ab PRIVATE fbsdf_warnings Threads::Threads)
target_compile_features(fbsdf_ab PRIVATE cxx_std_17)

# Speed against error (needs libpng for the plots).
find_package(PNG)
if(PNG_FOUND)
    add_executable(fbsdf_sweep ${CMAKE_CURRENT_SOURCE_DIR}/fbsdf_sweep.cpp)
    target_include_directories(fbsdf_sweep PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(fbsdf_sweep PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings PNG::PNG
                          Threads::Threads)
    target_compile_features(fbsdf_sweep PRIVATE cxx_std_17)
    target_compile_definitions(fbsdf_sweep PRIVATE FBSDF_BENCH_DEFAULT_DATA="${_fbsdf_bench_data}")
else()
    message(STATUS "fourierbsdf: libpng not found, bench/fbsdf_sweep is not built")
endif()

# Image error of the minipt tolerance study (needs OpenEXR, as minipt does).
find_package(OpenEXR CONFIG QUIET)
if(OpenEXR_FOUND)
    add_executable(fbsdf_imgerr ${CMAKE_CURRENT_SOURCE_DIR}/fbsdf_imgerr.cpp)
    target_link_libraries(fbsdf_imgerr PRIVATE OpenEXR::OpenEXR fbsdf_warnings)
    target_compile_features(fbsdf_imgerr PRIVATE cxx_std_17)
else()
    message(STATUS "fourierbsdf: OpenEXR not found, bench/fbsdf_imgerr is not built")
endif()

# A smoke test, not a timing test: tiny tables made in memory, a few thousand
# queries; fails only if the program breaks or library and plain reference
# disagree on eval (double, 1e-9 relative), or a row (the grid's too) has a
# time or byte count that is not finite. Writes the markdown and CSV too.
if(FBSDF_BUILD_TESTS)
    add_test(NAME bench_selftest COMMAND fbsdf_bench --selftest --grid
        --markdown ${CMAKE_CURRENT_BINARY_DIR}/selftest.md
        --csv ${CMAKE_CURRENT_BINARY_DIR}/selftest.csv)
    set_tests_properties(bench_selftest PROPERTIES LABELS "bench" TIMEOUT 300)
    # The a/a build of fbsdf_ab on a small made table: both copies must give
    # the same bits (else the renamed namespaces leak into each other).
    if(TARGET fbsdf)
        add_test(NAME bench_ab_table
                 COMMAND fbsdf make conductor --alpha 0.3 --material Au --nodes 20
                         -o ${CMAKE_CURRENT_BINARY_DIR}/ab_selftest.bsdf)
        set_tests_properties(bench_ab_table PROPERTIES FIXTURES_SETUP fbsdf_ab_table LABELS "bench")
        add_test(NAME bench_ab_selftest
                 COMMAND fbsdf_ab --table ${CMAKE_CURRENT_BINARY_DIR}/ab_selftest.bsdf
                         --types f32,f64 --rounds 20 --chunk 500 --queries 5000 --expect-same)
        set_tests_properties(bench_ab_selftest PROPERTIES FIXTURES_REQUIRED fbsdf_ab_table
                             LABELS "bench" TIMEOUT 300)
    endif()
endif()
