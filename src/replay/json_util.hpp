#pragma once

// JSON field access with the project's error messages (source, field, value, expected), shared by
// the recording readers and the serve protocol.

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"

namespace nbvgrasp::replay::detail {

/// Throws InputError naming the first key of `j` that is not in `allowed` (a typo is not ignored).
void check_keys(const nlohmann::json& j, const std::string& where,
                std::initializer_list<const char*> allowed);
std::string get_string(const nlohmann::json& j, const char* key, const std::string& where);
double get_number(const nlohmann::json& j, const char* key, const std::string& where);
int get_int(const nlohmann::json& j, const char* key, const std::string& where);
std::vector<double> get_numbers(const nlohmann::json& j, const char* key, const std::string& where);

/// {"matrix": [16 numbers, row-major]} or {"position": [x, y, z], "quaternion": [x, y, z, w]}.
Pose pose_from_json(const nlohmann::json& j, const std::string& where);
/// {"matrix": [...]}: exact through JSON's shortest round-trip numbers.
nlohmann::json pose_to_json(const Pose& pose);
std::vector<double> pose_matrix(const Pose& pose);
Pose pose_from_matrix(const std::vector<double>& m, const std::string& what);

/// {"lo": [i, j, k], "hi": [i, j, k]} (inclusive voxel indices).
VoxelBox box_from_json(const nlohmann::json& j, const std::string& where);
/// null for an empty box, else {"lo", "hi", "voxels"}.
nlohmann::ordered_json box_to_json(const VoxelBox& box);

void write_bytes(const std::string& path, const std::vector<std::uint8_t>& bytes);

}  // namespace nbvgrasp::replay::detail
