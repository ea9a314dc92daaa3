# A minimal downstream project, used by the install_consumer / subdirectory_consumer tests.
#   -DFBSDF_CONSUMER_MODE=package       find_package(fourierbsdf CONFIG REQUIRED)
#   -DFBSDF_CONSUMER_MODE=subdirectory  add_subdirectory(${FBSDF_ROOT} fbsdf)
cmake_minimum_required(VERSION 3.20)
project(fbsdf_consumer LANGUAGES CXX)

set(FBSDF_CONSUMER_MODE "package" CACHE STRING "package or subdirectory")

if(FBSDF_CONSUMER_MODE STREQUAL "package")
    find_package(fourierbsdf CONFIG REQUIRED)
    message(STATUS "consumer: found fourierbsdf ${fourierbsdf_VERSION} in ${fourierbsdf_DIR}")
    if(NOT fourierbsdf_VERSION)
        message(FATAL_ERROR "consumer: fourierbsdf_VERSION is empty (version file missing?)")
    endif()
elseif(FBSDF_CONSUMER_MODE STREQUAL "subdirectory")
    if(NOT FBSDF_ROOT)
        message(FATAL_ERROR "consumer: set FBSDF_ROOT to the fourierbsdf source tree")
    endif()
    add_subdirectory(${FBSDF_ROOT} fbsdf)
    # As a sub-project, fourierbsdf must not build its tests (the options default OFF).
    if(TARGET fbsdf_tests)
        message(FATAL_ERROR "consumer: add_subdirectory(fourierbsdf) built its tests by default")
    endif()
else()
    message(FATAL_ERROR "consumer: unknown FBSDF_CONSUMER_MODE '${FBSDF_CONSUMER_MODE}'")
endif()

if(NOT TARGET fourierbsdf::fourierbsdf)
    message(FATAL_ERROR "consumer: target fourierbsdf::fourierbsdf is missing")
endif()

add_executable(app main.cpp)
target_link_libraries(app PRIVATE fourierbsdf::fourierbsdf)
