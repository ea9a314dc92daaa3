# ctest script (tests/CMakeLists.txt, test headers_self_contained): every
# public header compiles alone, as the only include of a translation unit,
# with the flags of strict_header_warnings (warnings as errors). An include
# cycle that works only in the umbrella's order shows here: scatfun.hpp alone
# did not compile before 2026-12-24.
#   CXX          the C++ compiler
#   INCLUDE_DIR  include/ of the source tree
#   WORK_DIR     where the one-line sources go
#   FLAGS        ;-separated compiler flags
file(GLOB headers RELATIVE ${INCLUDE_DIR}/fourierbsdf ${INCLUDE_DIR}/fourierbsdf/*.hpp)
list(SORT headers)
list(LENGTH headers count)
if(count LESS 10)
    message(FATAL_ERROR "only ${count} headers found in ${INCLUDE_DIR}/fourierbsdf")
endif()
file(MAKE_DIRECTORY ${WORK_DIR})
set(failed "")
foreach(h IN LISTS headers)
    string(REPLACE ".hpp" "" stem ${h})
    set(src ${WORK_DIR}/first_${stem}.cpp)
    file(WRITE ${src} "#include <fourierbsdf/${h}>\n")
    execute_process(COMMAND ${CXX} ${FLAGS} -I${INCLUDE_DIR} -fsyntax-only ${src}
        RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
    if(NOT rc EQUAL 0)
        message("${h} alone: failed\n${out}")
        list(APPEND failed ${h})
    endif()
endforeach()
if(failed)
    message(FATAL_ERROR "headers that do not compile alone: ${failed}")
endif()
message("all ${count} headers compile alone")
