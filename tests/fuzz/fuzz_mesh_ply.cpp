// libFuzzer target: PLY meshes (read_ply, ASCII and binary little-endian).

#include "fuzz_mesh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return nbvgrasp::fuzz::fuzz_mesh_file("mesh.ply", data, size);
}
