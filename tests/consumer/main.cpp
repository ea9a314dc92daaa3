// Downstream consumer: only needs the umbrella header and the version string.
#include <fourierbsdf/fourierbsdf.hpp>

#include <cstdio>
#include <cstring>

int main() {
    const char* v = fbsdf::version_string;
    std::printf("fourierbsdf %s\n", v ? v : "(null)");
    return (v != nullptr && std::strlen(v) > 0) ? 0 : 1;
}
