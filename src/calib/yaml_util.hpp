#pragma once

// Private helpers of the calib module for reading and writing YAML with actionable errors.

#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"

namespace nbvgrasp::calib::detail {

/// Parses a YAML file; InputError naming the file when it is missing or malformed.
YAML::Node load_yaml_file(const std::string& path);

/// Required field of a map; InputError "<file>: missing field '<key>'" otherwise.
YAML::Node require(const YAML::Node& node, const std::string& key, const std::string& file);

double as_double(const YAML::Node& node, const std::string& field, const std::string& file);
int as_int(const YAML::Node& node, const std::string& field, const std::string& file);
std::string as_string(const YAML::Node& node, const std::string& field, const std::string& file);
std::vector<double> as_doubles(const YAML::Node& node, const std::string& field,
                               const std::string& file);

/// Writes `text` to `path` (InputError when the file cannot be written).
void write_text_file(const std::string& path, const std::string& text);

/// Emits a pose as {position, quaternion_xyzw, matrix} into an open map.
void emit_pose(YAML::Emitter& out, const Pose& pose);
/// Reads {position, quaternion_xyzw}; when a matrix is present it must agree within 1e-6.
Pose read_pose(const YAML::Node& node, const std::string& field, const std::string& file);

/// Shortest decimal text that reads back to exactly `value` (deterministic, locale independent).
std::string format_double(double value);

/// Emits a flow sequence of numbers in format_double's text.
void emit_doubles(YAML::Emitter& out, const std::vector<double>& values);
/// Emits one number (format_double) as a plain scalar.
void emit_double(YAML::Emitter& out, double value);

}  // namespace nbvgrasp::calib::detail
