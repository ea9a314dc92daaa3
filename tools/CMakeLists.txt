# The fbsdf command-line tool: every tools/*.cpp is one part of it (fbsdf.cpp has
# main and the info / eval / sample commands; other files add subcommands).
file(GLOB FBSDF_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(SORT FBSDF_TOOL_SOURCES)

add_executable(fbsdf ${FBSDF_TOOL_SOURCES})
target_link_libraries(fbsdf PRIVATE fourierbsdf::fourierbsdf fbsdf_warnings)
target_compile_features(fbsdf PRIVATE cxx_std_17)
fbsdf_unity_build(fbsdf)

# Subcommands whose source file is not there yet answer with a clear error.
foreach(_cmd make convert)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_cmd}.cpp)
        string(TOUPPER ${_cmd} _CMD)
        target_compile_definitions(fbsdf PRIVATE FBSDF_TOOL_HAS_${_CMD}=1)
    endif()
endforeach()

if(FBSDF_INSTALL)
    include(GNUInstallDirs)
    install(TARGETS fbsdf RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
