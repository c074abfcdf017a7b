#include "json_util.hpp"

#include <cmath>
#include <fstream>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::replay::detail {

using nlohmann::json;

void check_keys(const json& j, const std::string& where,
                std::initializer_list<const char*> allowed) {
  for (const auto& item : j.items()) {
    bool ok = false;
    for (const char* a : allowed) ok |= item.key() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      throw InputError(where + ": unknown field '" + item.key() + "' (expected " + list + ")");
    }
  }
}

std::string get_string(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw InputError(where + ": missing field '" + key + "'");
  if (!j[key].is_string())
    throw InputError(where + ": field '" + key + "' must be a string, got " + j[key].dump());
  return j[key].get<std::string>();
}

double get_number(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw InputError(where + ": missing field '" + key + "'");
  if (!j[key].is_number())
    throw InputError(where + ": field '" + key + "' must be a number, got " + j[key].dump());
  const double v = j[key].get<double>();
  if (!std::isfinite(v)) throw InputError(where + ": field '" + key + "' must be finite");
  return v;
}

int get_int(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw InputError(where + ": missing field '" + key + "'");
  const json& v = j[key];
  if (!v.is_number_integer() || v.get<std::int64_t>() < -(1LL << 30) ||
      v.get<std::int64_t>() > (1LL << 30))
    throw InputError(where + ": field '" + key + "' must be an integer, got " + v.dump());
  return static_cast<int>(v.get<std::int64_t>());
}

std::vector<double> get_numbers(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw InputError(where + ": missing field '" + key + "'");
  const json& a = j[key];
  if (!a.is_array()) throw InputError(where + ": field '" + key + "' must be an array of numbers");
  std::vector<double> out;
  for (const auto& e : a) {
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      throw InputError(where + ": field '" + key + "' must hold finite numbers only, got " +
                       e.dump());
    out.push_back(e.get<double>());
  }
  return out;
}

std::vector<double> pose_matrix(const Pose& pose) {
  std::vector<double> m(16);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[static_cast<std::size_t>(4 * r + c)] = pose.matrix()(r, c);
  return m;
}

Pose pose_from_matrix(const std::vector<double>& m, const std::string& what) {
  if (m.size() != 16)
    throw InputError(what + ": a pose matrix needs 16 numbers (row-major 4x4), got " +
                     std::to_string(m.size()));
  Pose T = Pose::Identity();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m[static_cast<std::size_t>(4 * r + c)];
  if (std::abs(m[12]) > 1e-9 || std::abs(m[13]) > 1e-9 || std::abs(m[14]) > 1e-9 ||
      std::abs(m[15] - 1.0) > 1e-9)
    throw InputError(what + ": the last row of a pose matrix must be 0 0 0 1");
  T.matrix().row(3) << 0, 0, 0, 1;
  if (!is_valid_pose(T, 1e-6))
    throw InputError(what +
                     ": the matrix is not a rigid transform (rotation not orthonormal within 1e-6, "
                     "or not finite)");
  return T;
}

Pose pose_from_json(const json& j, const std::string& where) {
  if (!j.is_object())
    throw InputError(
        where +
        ": expected {\"matrix\": [16]} or {\"position\": [3], \"quaternion\": [x, y, z, w]}");
  check_keys(j, where, {"matrix", "position", "quaternion"});
  if (j.contains("matrix")) {
    if (j.contains("position") || j.contains("quaternion"))
      throw InputError(where + ": give either 'matrix' or 'position' + 'quaternion', not both");
    return pose_from_matrix(get_numbers(j, "matrix", where), where);
  }
  const auto p = get_numbers(j, "position", where);
  const auto q = get_numbers(j, "quaternion", where);
  if (p.size() != 3) throw InputError(where + ": field 'position' needs 3 numbers (m)");
  if (q.size() != 4) throw InputError(where + ": field 'quaternion' needs 4 numbers (x, y, z, w)");
  return pose_from_xyz_quat(Eigen::Vector3d(p[0], p[1], p[2]),
                            Eigen::Vector4d(q[0], q[1], q[2], q[3]), where);
}

json pose_to_json(const Pose& pose) { return {{"matrix", pose_matrix(pose)}}; }

VoxelBox box_from_json(const json& j, const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": expected {\"lo\": [i, j, k], \"hi\": [i, j, k]}");
  check_keys(j, where, {"lo", "hi", "voxels"});
  const auto lo = get_numbers(j, "lo", where), hi = get_numbers(j, "hi", where);
  if (lo.size() != 3 || hi.size() != 3)
    throw InputError(where + ": 'lo' and 'hi' need 3 voxel indices each");
  VoxelBox b;
  for (int i = 0; i < 3; ++i) {
    const double l = lo[static_cast<std::size_t>(i)], h = hi[static_cast<std::size_t>(i)];
    if (l != std::floor(l) || h != std::floor(h) || std::abs(l) > 1e6 || std::abs(h) > 1e6 || l > h)
      throw InputError(where + ": 'lo' and 'hi' must be integers with lo <= hi");
    b.lo[i] = static_cast<int>(l);
    b.hi[i] = static_cast<int>(h);
  }
  return b;
}

nlohmann::ordered_json box_to_json(const VoxelBox& b) {
  if (b.empty()) return nullptr;
  nlohmann::ordered_json j;
  j["lo"] = {b.lo.x(), b.lo.y(), b.lo.z()};
  j["hi"] = {b.hi.x(), b.hi.y(), b.hi.z()};
  j["voxels"] = b.count();
  return j;
}

void write_bytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) throw InputError(path + ": write failed (does the folder exist, is the disk full?)");
}

}  // namespace nbvgrasp::replay::detail
