# Driven by ctest (`cmake -D... -P run_consumer_test.cmake`); see tests/CMakeLists.txt.
# MODE=package:      install FBSDF_BINARY_DIR into INSTALL_PREFIX, then build the consumer
#                    with CMAKE_PREFIX_PATH=INSTALL_PREFIX and run it.
# MODE=subdirectory: build the consumer with add_subdirectory(FBSDF_ROOT) and run it.
# Any failing step fails the script (and so the test).
cmake_minimum_required(VERSION 3.20)

foreach(var MODE CONSUMER_SOURCE_DIR CONSUMER_BINARY_DIR FBSDF_ROOT GENERATOR)
    if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
        message(FATAL_ERROR "run_consumer_test: ${var} is not set")
    endif()
endforeach()
if(NOT CONFIG)
    set(CONFIG Release)
endif()

function(run_step what)
    message(STATUS "run_consumer_test [${MODE}]: ${what}: ${ARGN}")
    execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
        message(FATAL_ERROR "run_consumer_test [${MODE}]: ${what} failed (${rc})")
    endif()
endfunction()

set(configure_args -S ${CONSUMER_SOURCE_DIR} -B ${CONSUMER_BINARY_DIR} -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=${CONFIG})
if(MAKE_PROGRAM)
    list(APPEND configure_args -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM})
endif()
if(CXX_COMPILER)
    list(APPEND configure_args -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
endif()

file(REMOVE_RECURSE ${CONSUMER_BINARY_DIR})

if(MODE STREQUAL "package")
    if(NOT FBSDF_BINARY_DIR OR NOT INSTALL_PREFIX)
        message(FATAL_ERROR "run_consumer_test: package mode needs FBSDF_BINARY_DIR and INSTALL_PREFIX")
    endif()
    file(REMOVE_RECURSE ${INSTALL_PREFIX})
    run_step("install" ${CMAKE_COMMAND} --install ${FBSDF_BINARY_DIR} --prefix ${INSTALL_PREFIX}
             --config ${CONFIG})
    file(GLOB_RECURSE config_files ${INSTALL_PREFIX}/*/fourierbsdfConfig.cmake)
    if(NOT config_files)
        message(FATAL_ERROR "run_consumer_test: no fourierbsdfConfig.cmake under ${INSTALL_PREFIX}")
    endif()
    if(NOT EXISTS ${INSTALL_PREFIX}/include/fourierbsdf/version.hpp)
        message(FATAL_ERROR "run_consumer_test: headers not installed under ${INSTALL_PREFIX}/include")
    endif()
    list(APPEND configure_args -DFBSDF_CONSUMER_MODE=package
         -DCMAKE_PREFIX_PATH=${INSTALL_PREFIX}
         # Only the freshly installed package may satisfy find_package.
         -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF)
elseif(MODE STREQUAL "subdirectory")
    list(APPEND configure_args -DFBSDF_CONSUMER_MODE=subdirectory -DFBSDF_ROOT=${FBSDF_ROOT})
else()
    message(FATAL_ERROR "run_consumer_test: unknown MODE '${MODE}'")
endif()

run_step("configure" ${CMAKE_COMMAND} ${configure_args})
run_step("build" ${CMAKE_COMMAND} --build ${CONSUMER_BINARY_DIR} --config ${CONFIG})

set(app ${CONSUMER_BINARY_DIR}/app)
if(NOT EXISTS ${app})
    if(EXISTS ${CONSUMER_BINARY_DIR}/${CONFIG}/app${CMAKE_EXECUTABLE_SUFFIX})
        set(app ${CONSUMER_BINARY_DIR}/${CONFIG}/app${CMAKE_EXECUTABLE_SUFFIX})
    elseif(EXISTS ${CONSUMER_BINARY_DIR}/app.exe)
        set(app ${CONSUMER_BINARY_DIR}/app.exe)
    endif()
endif()
run_step("run" ${app})
message(STATUS "run_consumer_test [${MODE}]: all steps passed")
