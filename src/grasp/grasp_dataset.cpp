#include "nbvgrasp/grasp/grasp_dataset.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {
namespace fs = std::filesystem;
namespace {

using Json = nlohmann::json;

std::string where(const std::string& file, std::size_t line) {
  return file + ":" + std::to_string(line);
}

const Json& field(const Json& j, const char* name, const std::string& at, const char* expected) {
  auto it = j.find(name);
  if (it == j.end())
    throw InputError(at + ": missing field '" + name + "' (expected " + expected + ")");
  return *it;
}

[[noreturn]] void bad_field(const std::string& at, const char* name, const Json& value,
                            const char* expected) {
  std::string shown = value.dump();
  if (shown.size() > 60) shown = shown.substr(0, 57) + "...";
  throw InputError(at + ": field '" + name + "' is " + shown + ", expected " + expected);
}

std::string string_field(const Json& j, const char* name, const std::string& at) {
  const Json& v = field(j, name, at, "a string");
  if (!v.is_string()) bad_field(at, name, v, "a string");
  return v.get<std::string>();
}

// A field that may be absent ("" then) but is a string when present.
std::string optional_string_field(const Json& j, const char* name, const std::string& at) {
  const auto it = j.find(name);
  if (it == j.end()) return std::string();
  if (!it->is_string()) bad_field(at, name, *it, "a string");
  return it->get<std::string>();
}

}  // namespace

std::vector<std::string> read_grasp_dataset_feature_names(const std::string& dir) {
  const std::string path = (fs::path(dir) / "dataset.json").string();
  if (!fs::is_directory(dir))
    throw InputError(dir +
                     ": not a directory (expected a grasp dataset directory with "
                     "dataset.json and *.jsonl label files)");
  std::ifstream in(path);
  if (!in)
    throw InputError(path +
                     ": missing (a grasp dataset directory needs dataset.json with "
                     "format \"" +
                     std::string(kGraspDatasetFormat) + "\")");
  Json j;
  try {
    j = Json::parse(in);
  } catch (const Json::exception& e) {
    throw InputError(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw InputError(path + ": expected a JSON object");
  const Json& format = field(j, "format", path, "\"nbvgrasp-grasp-data\"");
  if (format != kGraspDatasetFormat) bad_field(path, "format", format, "\"nbvgrasp-grasp-data\"");
  const Json& version = field(j, "version", path, "1");
  if (!version.is_number_integer() || version.get<int>() != kGraspDatasetVersion)
    bad_field(path, "version", version, "1 (the version this build reads)");
  const Json& names = field(j, "feature_names", path, "an array of strings");
  if (!names.is_array() || names.empty())
    bad_field(path, "feature_names", names, "a non-empty array of strings");
  std::vector<std::string> out;
  for (const Json& n : names) {
    if (!n.is_string()) bad_field(path, "feature_names", n, "a string (feature name)");
    out.push_back(n.get<std::string>());
  }
  return out;
}

namespace {

void read_label_file(const std::string& path, GraspDataset& data) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open for reading");
  const std::size_t nf = data.num_features();
  std::string text;
  std::size_t line_no = 0;
  while (std::getline(in, text)) {
    ++line_no;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string at = where(path, line_no);
    Json j;
    try {
      j = Json::parse(text);
    } catch (const Json::exception&) {
      throw InputError(at +
                       ": not valid JSON (a truncated or corrupt line; expected one JSON "
                       "object per line)");
    }
    if (!j.is_object()) throw InputError(at + ": expected a JSON object per line");
    const std::string scene = string_field(j, "scene", at);
    const std::string engine = string_field(j, "engine", at);
    const std::string outcome = string_field(j, "outcome", at);
    const Json& cand = field(j, "candidate", at, "an integer");
    if (!cand.is_number_integer()) bad_field(at, "candidate", cand, "an integer");
    const Json& label = field(j, "label", at, "0 or 1");
    if (!label.is_number_integer() || (label.get<int>() != 0 && label.get<int>() != 1))
      bad_field(at, "label", label, "0 or 1");
    const Json& aq = field(j, "analytic_quality", at, "a number in [0, 1]");
    if (!aq.is_number() || !(aq.get<double>() >= 0.0 && aq.get<double>() <= 1.0))
      bad_field(at, "analytic_quality", aq, "a number in [0, 1]");
    const Json& feats = field(j, "features", at, "an array of numbers or null");
    if (!feats.is_array()) bad_field(at, "features", feats, "an array of numbers or null");
    if (feats.size() != nf)
      throw InputError(at + ": field 'features' has " + std::to_string(feats.size()) +
                       " values, expected " + std::to_string(nf) +
                       " (one per feature_names entry of dataset.json)");
    for (std::size_t k = 0; k < nf; ++k) {
      const Json& v = feats[k];
      if (v.is_null()) {
        data.features.push_back(std::numeric_limits<float>::quiet_NaN());
      } else if (v.is_number()) {
        data.features.push_back(v.get<float>());
      } else {
        throw InputError(at + ": field 'features' value " + std::to_string(k) + " ('" +
                         data.feature_names[k] + "') is " + v.dump() +
                         ", expected a number or null");
      }
    }
    data.groups.push_back(scene);
    data.engines.push_back(engine);
    data.outcomes.push_back(outcome);
    data.objects.push_back(optional_string_field(j, "object", at));
    data.kinds.push_back(optional_string_field(j, "kind", at));
    data.candidates.push_back(cand.get<int>());
    data.labels.push_back(label.get<int>());
    data.analytic_quality.push_back(aq.get<double>());
  }
  if (in.bad()) throw InputError(path + ": read error");
}

}  // namespace

std::size_t GraspDataset::positives() const {
  return static_cast<std::size_t>(std::count(labels.begin(), labels.end(), 1));
}

void GraspDataset::append_row(const GraspDataset& other, std::size_t i) {
  const std::size_t nf = other.num_features();
  features.insert(features.end(), other.features.begin() + static_cast<std::ptrdiff_t>(i * nf),
                  other.features.begin() + static_cast<std::ptrdiff_t>((i + 1) * nf));
  labels.push_back(other.labels[i]);
  groups.push_back(other.groups[i]);
  engines.push_back(other.engines[i]);
  candidates.push_back(other.candidates[i]);
  analytic_quality.push_back(other.analytic_quality[i]);
  outcomes.push_back(other.outcomes[i]);
  objects.push_back(other.objects[i]);
  kinds.push_back(other.kinds[i]);
}

GraspDataset load_grasp_dataset(const std::string& dir) {
  GraspDataset data;
  data.feature_names = read_grasp_dataset_feature_names(dir);
  std::vector<std::string> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".jsonl") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw InputError(dir + ": no *.jsonl label files (expected one JSON line per candidate)");
  for (const std::string& f : files) read_label_file(f, data);
  return data;
}

GraspDataset load_grasp_datasets(const std::vector<std::string>& dirs) {
  if (dirs.empty()) throw InputError("grasp dataset: no directory given");
  GraspDataset all = load_grasp_dataset(dirs[0]);
  for (std::size_t d = 1; d < dirs.size(); ++d) {
    const GraspDataset next = load_grasp_dataset(dirs[d]);
    if (next.feature_names != all.feature_names)
      throw InputError(dirs[d] + "/dataset.json: feature_names differ from " + dirs[0] +
                       "/dataset.json (datasets can only be combined with the same features)");
    for (std::size_t i = 0; i < next.rows(); ++i) all.append_row(next, i);
  }
  return all;
}

namespace {

template <class Keep>
GraspDataset filter_rows(const GraspDataset& data, Keep&& keep) {
  GraspDataset out;
  out.feature_names = data.feature_names;
  for (std::size_t i = 0; i < data.rows(); ++i)
    if (keep(i)) out.append_row(data, i);
  return out;
}

}  // namespace

GraspDataset filter_by_engine(const GraspDataset& data, const std::string& engine) {
  if (engine.empty()) return data;
  return filter_rows(data, [&](std::size_t i) { return data.engines[i] == engine; });
}

GraspDataset filter_by_kind(const GraspDataset& data, const std::string& kind) {
  if (kind.empty()) return data;
  return filter_rows(data, [&](std::size_t i) { return data.kinds[i] == kind; });
}

GraspDataset select_feature_columns(const GraspDataset& data,
                                    const std::vector<std::size_t>& columns) {
  GraspDataset out = data;
  out.feature_names.clear();
  out.features.clear();
  for (std::size_t k : columns) out.feature_names.push_back(data.feature_names.at(k));
  out.features.reserve(data.rows() * columns.size());
  for (std::size_t r = 0; r < data.rows(); ++r)
    for (std::size_t k : columns)
      out.features.push_back(data.features[r * data.num_features() + k]);
  return out;
}

GraspDataset drop_features(const GraspDataset& data, const std::vector<std::string>& names) {
  std::vector<bool> drop(data.num_features(), false);
  for (const std::string& name : names) {
    const auto it = std::find(data.feature_names.begin(), data.feature_names.end(), name);
    if (it == data.feature_names.end())
      throw InputError("drop feature '" + name + "': the dataset has no such feature (it has " +
                       std::to_string(data.num_features()) + ", see its dataset.json)");
    drop[static_cast<std::size_t>(it - data.feature_names.begin())] = true;
  }
  if (names.empty()) return data;
  std::vector<std::size_t> kept;
  for (std::size_t k = 0; k < data.num_features(); ++k)
    if (!drop[k]) kept.push_back(k);
  return select_feature_columns(data, kept);
}

}  // namespace nbvgrasp::grasp
