# cmake -DINPUT=<json> -DOUTPUT=<cpp> -P embed_world.cmake
# Writes a translation unit defining semnav::sim::DefaultWorldJson() from the file's bytes.
file(READ ${INPUT} hex HEX)
string(LENGTH "${hex}" hex_len)
math(EXPR size "${hex_len} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
set(content "// Generated from ${INPUT} by embed_world.cmake. Do not edit.
#include <string_view>

#include \"semnav/sim/world.h\"

namespace semnav::sim {
namespace {
constexpr unsigned char kOfficeJson[] = {${bytes} 0x00};
}  // namespace
std::string_view DefaultWorldJson() { return std::string_view(reinterpret_cast<const char*>(kOfficeJson), ${size}); }
}  // namespace semnav::sim
")
file(WRITE ${OUTPUT}.tmp "${content}")
file(COPY_FILE ${OUTPUT}.tmp ${OUTPUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUTPUT}.tmp)
