// libFuzzer target: raw meshes read by `nbvgrasp objects prepare` (eval::read_raw_mesh, CGAL's
// polygon-soup reader: STL ASCII/binary here; OBJ, PLY and OFF go through the same reader).

#include "fuzz_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/eval/mesh_preparation.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  const std::string path = fuzz::write_input("raw.stl", data, size);
  try {
    const TriangleMesh mesh = eval::read_raw_mesh(path);
    const int n = static_cast<int>(mesh.vertices.size());
    for (const auto& f : mesh.faces)
      for (int i : f) fuzz::require(i >= 0 && i < n, "face indices in range");
  } catch (const Error&) {
  }
  return 0;
}
