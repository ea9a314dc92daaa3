#pragma once

// Subcommands of the fbsdf tool that live in their own source files. Each takes
// the arguments after `fbsdf` (argv[0] is the subcommand name) and returns the
// process exit status.

int fbsdf_make_main(int argc, char **argv);     // tools/make.cpp
int fbsdf_convert_main(int argc, char **argv);  // tools/convert.cpp
int fbsdf_make_layered_main(int argc, char **argv);  // tools/layered.cpp (fbsdf make layered)
