#include "yaml_util.hpp"

#include <fstream>
#include <iomanip>
#include <locale>
#include <sstream>

namespace nbvgrasp::calib::detail {

YAML::Node load_yaml_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  try {
    return YAML::Load(in);
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": malformed YAML: " + e.what());
  }
}

YAML::Node require(const YAML::Node& node, const std::string& key, const std::string& file) {
  if (!node.IsMap()) throw InputError(file + ": expected a map holding '" + key + "'");
  YAML::Node child = node[key];
  if (!child) throw InputError(file + ": missing field '" + key + "'");
  return child;
}

double as_double(const YAML::Node& node, const std::string& field, const std::string& file) {
  try {
    if (!node.IsScalar()) throw YAML::Exception(YAML::Mark::null_mark(), "");
    return node.as<double>();
  } catch (const YAML::Exception&) {
    throw InputError(file + ": field '" + field + "' must be a number");
  }
}

int as_int(const YAML::Node& node, const std::string& field, const std::string& file) {
  try {
    if (!node.IsScalar()) throw YAML::Exception(YAML::Mark::null_mark(), "");
    return node.as<int>();
  } catch (const YAML::Exception&) {
    throw InputError(file + ": field '" + field + "' must be an integer");
  }
}

std::string as_string(const YAML::Node& node, const std::string& field, const std::string& file) {
  if (!node.IsScalar()) throw InputError(file + ": field '" + field + "' must be a string");
  return node.as<std::string>();
}

std::vector<double> as_doubles(const YAML::Node& node, const std::string& field,
                               const std::string& file) {
  if (!node.IsSequence())
    throw InputError(file + ": field '" + field + "' must be a list of numbers");
  std::vector<double> values;
  for (std::size_t i = 0; i < node.size(); ++i)
    values.push_back(as_double(node[i], field + "[" + std::to_string(i) + "]", file));
  return values;
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path + ": cannot write file");
  out << text;
  if (!out) throw InputError(path + ": write failed");
}

std::string format_double(double value) {
  if (value == 0.0) return "0";  // also folds -0
  for (int precision = 1; precision <= 17; ++precision) {
    std::ostringstream os;
    os.imbue(std::locale::classic());
    os << std::setprecision(precision) << value;
    if (std::stod(os.str()) == value || precision == 17) return os.str();
  }
  return "0";
}

void emit_double(YAML::Emitter& out, double value) { out << format_double(value); }

void emit_doubles(YAML::Emitter& out, const std::vector<double>& values) {
  out << YAML::Flow << YAML::BeginSeq;
  for (double v : values) out << format_double(v);
  out << YAML::EndSeq;
}

void emit_pose(YAML::Emitter& out, const Pose& pose) {
  const Eigen::Vector3d p = pose.translation();
  const Eigen::Vector4d q = quat_xyzw(pose);
  out << YAML::Key << "position" << YAML::Value;
  emit_doubles(out, {p.x(), p.y(), p.z()});
  out << YAML::Key << "quaternion_xyzw" << YAML::Value;
  emit_doubles(out, {q[0], q[1], q[2], q[3]});
  out << YAML::Key << "matrix" << YAML::Value << YAML::BeginSeq;
  const Eigen::Matrix4d m = pose.matrix();
  for (int r = 0; r < 4; ++r) emit_doubles(out, {m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  out << YAML::EndSeq;
}

Pose read_pose(const YAML::Node& node, const std::string& field, const std::string& file) {
  if (!node.IsMap()) throw InputError(file + ": field '" + field + "' must be a map");
  const auto p = as_doubles(require(node, "position", file), field + ".position", file);
  const auto q =
      as_doubles(require(node, "quaternion_xyzw", file), field + ".quaternion_xyzw", file);
  if (p.size() != 3) throw InputError(file + ": field '" + field + ".position' needs 3 numbers");
  if (q.size() != 4)
    throw InputError(file + ": field '" + field + ".quaternion_xyzw' needs 4 numbers");
  const Pose pose =
      pose_from_xyz_quat(Eigen::Vector3d(p[0], p[1], p[2]), Eigen::Vector4d(q[0], q[1], q[2], q[3]),
                         file + ": " + field);
  if (const YAML::Node m = node["matrix"]) {
    if (!m.IsSequence() || m.size() != 4)
      throw InputError(file + ": field '" + field + ".matrix' must be 4 rows of 4 numbers");
    for (int r = 0; r < 4; ++r) {
      const auto row = as_doubles(m[r], field + ".matrix", file);
      if (row.size() != 4)
        throw InputError(file + ": field '" + field + ".matrix' must be 4 rows of 4 numbers");
      for (int c = 0; c < 4; ++c) {
        if (std::abs(row[c] - pose.matrix()(r, c)) > 1e-6) {
          std::ostringstream os;
          os << file << ": field '" << field
             << ".matrix' disagrees with its position and quaternion (entry " << r << "," << c
             << ": " << row[c] << " vs " << pose.matrix()(r, c) << ")";
          throw InputError(os.str());
        }
      }
    }
  }
  return pose;
}

}  // namespace nbvgrasp::calib::detail
