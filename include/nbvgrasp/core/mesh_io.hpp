#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nbvgrasp/core/triangle_mesh.hpp"

namespace nbvgrasp {

/// Reads a triangle mesh from a PLY file (ASCII or binary little-endian; vertex x/y/z as float or
/// double, faces as a list of int/uint indices; polygons are fan-triangulated). Throws InputError
/// naming the file and what is wrong.
TriangleMesh read_ply(const std::string& path);

/// Reads the `v` and `f` lines of a Wavefront OBJ file (1-based or negative indices, polygons
/// fanned).
TriangleMesh read_obj(const std::string& path);

/// Reads a mesh by extension: .ply or .obj (other formats go through the CGAL-based preparation).
TriangleMesh read_mesh(const std::string& path);

/// Writes a binary little-endian PLY with double vertices and int faces.
void write_ply(const std::string& path, const TriangleMesh& mesh);

}  // namespace nbvgrasp

namespace nbvgrasp {

/// Writes points (optionally with 0-255 RGB colours, one per point) as a binary PLY point cloud.
void write_point_cloud_ply(const std::string& path, const std::vector<Eigen::Vector3d>& points,
                           const std::vector<Eigen::Matrix<std::uint8_t, 3, 1>>& colors = {});

}  // namespace nbvgrasp
