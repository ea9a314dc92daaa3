# ctest script (tests/CMakeLists.txt, test headers_self_contained): every
# header under include/fourierbsdf/ (all folders) and every forwarding header
# of the old flat paths (include/compat/) compiles alone, as the only include
# of a translation unit, with the flags of strict_header_warnings (warnings
# as errors). An include cycle that works only in the umbrella's order shows
# here.
#   CXX          the C++ compiler
#   INCLUDE_DIR  include/ of the source tree
#   WORK_DIR     where the one-line sources go
#   FLAGS        ;-separated compiler flags
file(GLOB_RECURSE headers RELATIVE ${INCLUDE_DIR}/fourierbsdf ${INCLUDE_DIR}/fourierbsdf/*.hpp)
file(GLOB compat RELATIVE ${INCLUDE_DIR}/compat/fourierbsdf ${INCLUDE_DIR}/compat/fourierbsdf/*.hpp)
list(SORT headers)
list(SORT compat)
list(LENGTH headers count)
if(count LESS 20)
    message(FATAL_ERROR "only ${count} headers found under ${INCLUDE_DIR}/fourierbsdf")
endif()
list(LENGTH compat compat_count)
math(EXPR count "${count} + ${compat_count}")
file(MAKE_DIRECTORY ${WORK_DIR})
set(failed "")
foreach(h IN LISTS headers compat)
    string(REPLACE ".hpp" "" stem ${h})
    string(REPLACE "/" "_" stem ${stem})
    set(src ${WORK_DIR}/first_${stem}.cpp)
    file(WRITE ${src} "#include <fourierbsdf/${h}>\n")
    execute_process(COMMAND ${CXX} ${FLAGS} -I${INCLUDE_DIR} -I${INCLUDE_DIR}/compat -fsyntax-only ${src}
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
