// libFuzzer target: Wavefront OBJ meshes (read_obj).

#include "fuzz_mesh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return nbvgrasp::fuzz::fuzz_mesh_file("mesh.obj", data, size);
}
