# libFuzzer targets, one per reader (FBSDF_BUILD_FUZZ=ON, Clang only; see
# scripts/run-fuzz.sh), and the program that writes the committed seed corpus.

add_executable(fbsdf_make_seeds make_seeds.cpp)
target_link_libraries(fbsdf_make_seeds PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(STATUS "fourierbsdf: the fuzz targets need Clang (libFuzzer); "
                   "configure with -DCMAKE_CXX_COMPILER=clang++. Skipping them.")
    return()
endif()

file(GLOB _fbsdf_fuzz_targets CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(_src ${_fbsdf_fuzz_targets})
    get_filename_component(_name ${_src} NAME_WE)
    add_executable(${_name} ${_src})
    target_link_libraries(${_name} PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings)
    # Without UBSan's pointer-overflow check (address wrap-around in pointer
    # arithmetic; ASan still checks every access): with it, Clang 14 took
    # 2.6x as long to compile each target (150 s against 57 s on two cores).
    target_compile_options(${_name} PRIVATE -fsanitize=fuzzer,address,undefined
                                            -fno-sanitize=pointer-overflow
                                            -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
    target_link_options(${_name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
