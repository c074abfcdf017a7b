#pragma once

// Shared body of the mesh targets: read a file the way the catalog does (read_mesh by extension),
// then run what `objects check` and the physics backends run on an accepted mesh.

#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/core/triangle_mesh.hpp"

namespace nbvgrasp::fuzz {

inline int fuzz_mesh_file(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::string path = write_input(name, data, size);
  try {
    const TriangleMesh mesh = read_mesh(path);
    require(!mesh.faces.empty(), "an accepted mesh has faces");
    const int n = static_cast<int>(mesh.vertices.size());
    for (const auto& f : mesh.faces)
      for (int i : f) require(i >= 0 && i < n, "face indices in range");
    for (const auto& v : mesh.vertices) require(v.allFinite(), "finite vertices");
    const MeshTopology topo = analyze_topology(mesh);
    (void)topo.describe();
    (void)mesh.signed_volume();
    if (topo.valid()) (void)compute_mass_properties(mesh, 1.0);
  } catch (const Error&) {
  }
  return 0;
}

}  // namespace nbvgrasp::fuzz
