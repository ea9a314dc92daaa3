# ctest script of no_exceptions_build (tests/CMakeLists.txt): PROGRAM, built
# with -fno-exceptions, writes a good and a truncated file to WORK_DIR, loads
# the good ones (exit 0, "ok"), and must abort on the truncated one with the
# library's message naming the file.
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
execute_process(COMMAND ${PROGRAM} write ${WORK_DIR} RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "write: exit ${rc}\n${err}")
endif()
foreach(f good.fbsdf good.bsdf)
    execute_process(COMMAND ${PROGRAM} load ${WORK_DIR}/${f}
        RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(NOT rc EQUAL 0 OR NOT out MATCHES "^ok")
        message(FATAL_ERROR "load ${f}: exit ${rc}, output '${out}'\n${err}")
    endif()
endforeach()
execute_process(COMMAND ${PROGRAM} load ${WORK_DIR}/bad.fbsdf
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0 OR out MATCHES "ok")
    message(FATAL_ERROR "load bad.fbsdf: expected an abort, got exit ${rc}, output '${out}'")
endif()
if(NOT err MATCHES "^fourierbsdf: [^\n]*bad\\.fbsdf: ")
    message(FATAL_ERROR "load bad.fbsdf: expected 'fourierbsdf: PATH: field: what' on stderr, "
        "got:\n${err}")
endif()
message("no exceptions: good files load and query as written; bad.fbsdf aborted with: ${err}")
