#include "nbvgrasp/grasp/grasp_quality_model.hpp"

#include <xgboost/c_api.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {
namespace {

using Json = nlohmann::json;

constexpr const char* kFormatAttr = "nbvgrasp_format";
constexpr const char* kVersionAttr = "nbvgrasp_version";
constexpr const char* kFeaturesAttr = "nbvgrasp_feature_names";

// XGBoost's last error as one line: the first line without its "[hh:mm:ss] file:line: " prefix.
std::string xgb_error() {
  const char* raw = XGBGetLastError();
  std::string s = raw ? raw : "";
  s = s.substr(0, s.find('\n'));
  if (!s.empty() && s[0] == '[') {
    const std::size_t close = s.find("] ");
    if (close != std::string::npos) s = s.substr(close + 2);
    const std::size_t colon = s.find(": ");
    if (colon != std::string::npos && s.find(".cc:") < colon) s = s.substr(colon + 2);
  }
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  return s.empty() ? "unknown XGBoost error" : s;
}

void check(int rc, const std::string& context) {
  if (rc != 0) throw InputError(context + ": " + xgb_error());
}

BoosterHandle as_booster(void* p) { return static_cast<BoosterHandle>(p); }

// Prediction and training both run on one thread and print nothing.
void set_quiet_single_thread(BoosterHandle b, const std::string& context) {
  check(XGBoosterSetParam(b, "nthread", "1"), context);
  check(XGBoosterSetParam(b, "verbosity", "0"), context);
}

std::string save_to_json(BoosterHandle b, const std::string& context) {
  bst_ulong len = 0;
  const char* buf = nullptr;
  check(XGBoosterSaveModelToBuffer(b, R"({"format": "json"})", &len, &buf), context);
  return std::string(buf, len);
}

BoosterHandle booster_from_json(const std::string& bytes, const std::string& context) {
  BoosterHandle b = nullptr;
  check(XGBoosterCreate(nullptr, 0, &b), context);
  if (XGBoosterLoadModelFromBuffer(b, bytes.data(), bytes.size()) != 0) {
    const std::string err = xgb_error();
    XGBoosterFree(b);
    throw InputError(context + ": not an XGBoost JSON model (" + err + ")");
  }
  try {
    set_quiet_single_thread(b, context);
  } catch (...) {
    XGBoosterFree(b);
    throw;
  }
  return b;
}

// The nbvgrasp attributes of a parsed model file (learner.attributes); the feature names.
std::vector<std::string> read_attributes(const Json& model, const std::string& path) {
  const std::string expected = std::string("a model written by `nbvgrasp grasp-model train` (") +
                               kFormatAttr + " = \"" + kGraspQualityModelFormat + "\")";
  const Json* attrs = nullptr;
  if (model.is_object() && model.contains("learner") && model["learner"].is_object() &&
      model["learner"].contains("attributes"))
    attrs = &model["learner"]["attributes"];
  if (!attrs || !attrs->is_object() || !attrs->contains(kFormatAttr))
    throw InputError(path + ": XGBoost model without the nbvgrasp attributes, expected " +
                     expected);
  const Json& format = (*attrs)[kFormatAttr];
  if (format != kGraspQualityModelFormat)
    throw InputError(path + ": attribute " + kFormatAttr + " is " + format.dump() +
                     ", expected \"" + kGraspQualityModelFormat + "\"");
  const std::string version = attrs->value(kVersionAttr, "");
  if (version != std::to_string(kGraspQualityModelVersion))
    throw InputError(path + ": attribute " + kVersionAttr + " is \"" + version + "\", expected \"" +
                     std::to_string(kGraspQualityModelVersion) +
                     "\" (the version this build reads)");
  std::vector<std::string> names;
  try {
    const Json list = Json::parse(attrs->value(kFeaturesAttr, ""));
    for (const Json& n : list) names.push_back(n.get<std::string>());
  } catch (const Json::exception&) {
    names.clear();
  }
  if (names.empty())
    throw InputError(path + ": attribute " + kFeaturesAttr +
                     " missing or not a JSON array of feature names");
  return names;
}

// __array_interface__ of a float32 row-major matrix, as XGBoost's in-place prediction reads it.
std::string array_interface(const float* data, std::size_t rows, std::size_t cols) {
  std::ostringstream s;
  s << R"({"data": [)" << reinterpret_cast<std::uintptr_t>(data) << R"(, true], "shape": [)" << rows
    << ", " << cols << R"(], "typestr": "<f4", "version": 3})";
  return s.str();
}

constexpr const char* kPredictConfig =
    R"({"type": 0, "training": false, "iteration_begin": 0, "iteration_end": 0, )"
    R"("strict_shape": false, "missing": NaN, "cache_id": 0})";

}  // namespace

// The trees of a binary:logistic gbtree model as one flat node array. A leaf points to itself on
// both sides and keeps its value in `threshold`, so every row of a tree takes the tree's depth in
// steps without a branch on the node kind, and the rows of a block walk the tree together.
struct detail::GraspQualityForest {
  static constexpr std::uint32_t kDefaultRight = 0x80000000u;
  struct Node {
    float threshold;        ///< split: go left when value < threshold; leaf: the leaf value
    std::uint32_t feature;  ///< split feature | kDefaultRight when a missing value goes right
    std::int32_t child[2];  ///< left, right (relative to the tree's first node)
  };
  std::vector<Node> nodes;
  std::vector<std::uint32_t> tree_begin;
  std::vector<std::uint32_t> tree_depth;  ///< edges on the tree's longest root-to-leaf path
  float base_margin = 0.0f;
  std::size_t num_features = 0;

  void predict(const float* x, std::size_t rows, double* out) const;
};

namespace {

using Forest = detail::GraspQualityForest;

// Same float arithmetic as XGBoost: margin = base + sum of leaves in tree order, then sigmoid.
float sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

const Json& member(const Json& j, const char* key, const std::string& path) {
  if (!j.is_object() || !j.contains(key))
    throw InputError(path + ": XGBoost model without '" + key + "' (corrupt model file)");
  return j[key];
}

float number(const Json& v, const std::string& path, const char* what) {
  if (v.is_number()) return v.get<float>();
  if (v.is_string()) {
    try {
      return std::stof(v.get<std::string>());
    } catch (const std::exception&) {
    }
  }
  throw InputError(path + ": XGBoost model field " + what + " is " + v.dump() +
                   ", expected a number");
}

std::shared_ptr<const Forest> compile_forest(const Json& model, std::size_t num_features,
                                             const std::string& path) {
  const Json& learner = member(model, "learner", path);
  const std::string objective = member(member(learner, "objective", path), "name", path).dump();
  if (objective != "\"binary:logistic\"")
    throw InputError(path + ": objective is " + objective + ", expected \"binary:logistic\"");
  const Json& booster = member(learner, "gradient_booster", path);
  if (member(booster, "name", path) != "gbtree")
    throw InputError(path + ": booster is " + booster["name"].dump() + ", expected \"gbtree\"");
  const float base_score = number(
      member(member(learner, "learner_model_param", path), "base_score", path), path, "base_score");
  if (!(base_score > 0.0f && base_score < 1.0f))
    throw InputError(path + ": base_score " + std::to_string(base_score) + " outside (0, 1)");
  auto forest = std::make_shared<Forest>();
  forest->num_features = num_features;
  forest->base_margin = -std::log(1.0f / base_score - 1.0f);
  for (const Json& tree : member(member(booster, "model", path), "trees", path)) {
    const Json& lefts = member(tree, "left_children", path);
    const Json& rights = member(tree, "right_children", path);
    const Json& conds = member(tree, "split_conditions", path);
    const Json& features = member(tree, "split_indices", path);
    const Json& defaults = member(tree, "default_left", path);
    const std::size_t n = lefts.size();
    const std::string bad = path + ": tree " + std::to_string(forest->tree_begin.size());
    if (n == 0 || rights.size() != n || conds.size() != n || features.size() != n ||
        defaults.size() != n)
      throw InputError(bad + " has node arrays of different lengths (corrupt model file)");
    if (tree.contains("split_type"))
      for (const Json& t : tree["split_type"])
        if (t != 0) throw InputError(bad + " has categorical splits, which are not supported");
    forest->tree_begin.push_back(static_cast<std::uint32_t>(forest->nodes.size()));
    for (std::size_t i = 0; i < n; ++i) {
      Forest::Node node{};
      node.threshold = number(conds[i], path, "split_conditions");
      const int left = lefts[i].get<int>(), right = rights[i].get<int>();
      if (left == -1) {  // leaf
        node.child[0] = node.child[1] = static_cast<std::int32_t>(i);
      } else {
        const long f = features[i].get<long>();
        if (left < 0 || right < 0 || static_cast<std::size_t>(left) >= n ||
            static_cast<std::size_t>(right) >= n || f < 0 ||
            static_cast<std::size_t>(f) >= num_features)
          throw InputError(bad + " node " + std::to_string(i) +
                           ": child or feature index out of range (corrupt model file)");
        const bool default_left =
            defaults[i].is_boolean() ? defaults[i].get<bool>() : defaults[i].get<int>() != 0;
        node.feature = static_cast<std::uint32_t>(f) | (default_left ? 0u : Forest::kDefaultRight);
        node.child[0] = left;
        node.child[1] = right;
      }
      forest->nodes.push_back(node);
    }
    // Depth by walking down from the root; a cycle (corrupt file) would exceed n.
    std::vector<std::pair<std::int32_t, std::uint32_t>> stack = {{0, 0}};
    std::uint32_t depth = 0;
    const Forest::Node* t = forest->nodes.data() + forest->tree_begin.back();
    while (!stack.empty()) {
      const auto [id, d] = stack.back();
      stack.pop_back();
      if (d > n) throw InputError(bad + " is not a tree (corrupt model file)");
      depth = std::max(depth, d);
      if (t[id].child[0] != id) {
        stack.push_back({t[id].child[0], d + 1});
        stack.push_back({t[id].child[1], d + 1});
      }
    }
    forest->tree_depth.push_back(depth);
  }
  return forest;
}

}  // namespace

namespace {

// Adds the leaf values of every tree to margin[0..n) for rows block[0..n); kFull: n == kBlock, a
// compile-time trip count. The rows walk each tree together: their node loads are independent,
// so they overlap.
template <std::size_t kBlock, bool kFull>
void walk_trees(const Forest& f, const float* block, std::size_t n, float* margin) {
  const std::size_t nf = f.num_features;
  const std::size_t count = kFull ? kBlock : n;
  for (std::size_t t = 0; t < f.tree_begin.size(); ++t) {
    const Forest::Node* tree = f.nodes.data() + f.tree_begin[t];
    std::int32_t id[kBlock] = {};
    for (std::uint32_t d = 0; d < f.tree_depth[t]; ++d) {
      for (std::size_t r = 0; r < count; ++r) {
        const Forest::Node& node = tree[id[r]];
        const float v = block[r * nf + (node.feature & ~Forest::kDefaultRight)];
        // Right when v >= threshold, or when v is missing and its default is right.
        const unsigned right = static_cast<unsigned>(v >= node.threshold) |
                               (static_cast<unsigned>(v != v) & (node.feature >> 31));
        id[r] = node.child[right];
      }
    }
    for (std::size_t r = 0; r < count; ++r) margin[r] += tree[id[r]].threshold;
  }
}

}  // namespace

void detail::GraspQualityForest::predict(const float* x, std::size_t rows, double* out) const {
  constexpr std::size_t kBlock = 16;
  for (std::size_t r0 = 0; r0 < rows; r0 += kBlock) {
    const std::size_t n = std::min(kBlock, rows - r0);
    float margin[kBlock];
    std::fill(margin, margin + kBlock, base_margin);
    if (n == kBlock) {
      walk_trees<kBlock, true>(*this, x + r0 * num_features, n, margin);
    } else {
      walk_trees<kBlock, false>(*this, x + r0 * num_features, n, margin);
    }
    for (std::size_t r = 0; r < n; ++r) out[r0 + r] = static_cast<double>(sigmoid(margin[r]));
  }
}

GraspQualityModel::GraspQualityModel(void* booster, std::shared_ptr<const Forest> forest,
                                     std::vector<std::string> feature_names, std::string path)
    : booster_(booster),
      forest_(std::move(forest)),
      feature_names_(std::move(feature_names)),
      path_(std::move(path)) {}

std::shared_ptr<const GraspQualityModel> load_shared_grasp_quality_model(const std::string& path) {
  // Never destroyed: XGBoost's own statics may be gone when this map's destructor would run at
  // exit, and freeing a booster then aborts.
  static std::mutex mutex;
  static auto* models = new std::map<std::string, std::shared_ptr<const GraspQualityModel>>();
  std::lock_guard<std::mutex> lock(mutex);
  auto it = models->find(path);
  if (it != models->end()) return it->second;
  auto model = std::make_shared<const GraspQualityModel>(GraspQualityModel::load(path));
  (*models)[path] = model;
  return model;
}

GraspQualityModel GraspQualityModel::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in || std::filesystem::is_directory(path))
    throw InputError(path +
                     ": cannot open the grasp quality model (expected a model .json file "
                     "written by `nbvgrasp grasp-model train`)");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Json model;
  try {
    model = Json::parse(bytes);
  } catch (const Json::exception&) {
    throw InputError(path +
                     ": not valid JSON (corrupt or truncated grasp quality model; expected "
                     "XGBoost's JSON model written by `nbvgrasp grasp-model train`)");
  }
  std::vector<std::string> names;
  try {
    names = read_attributes(model, path);
  } catch (const Json::exception& e) {
    throw InputError(path + ": nbvgrasp attributes of the wrong type (expected strings; " +
                     e.what() + ")");
  }
  BoosterHandle b = booster_from_json(bytes, path);
  bst_ulong num_features = 0;
  if (XGBoosterGetNumFeature(b, &num_features) != 0 || num_features > names.size()) {
    XGBoosterFree(b);
    throw InputError(path + ": the trees use " + std::to_string(num_features) + " features but " +
                     kFeaturesAttr + " names " + std::to_string(names.size()));
  }
  std::shared_ptr<const Forest> forest;
  try {
    forest = compile_forest(model, names.size(), path);
  } catch (const Json::exception& e) {
    XGBoosterFree(b);
    throw InputError(path + ": unexpected tree layout (corrupt model file: " + e.what() + ")");
  } catch (...) {
    XGBoosterFree(b);
    throw;
  }
  return GraspQualityModel(b, std::move(forest), std::move(names), path);
}

GraspQualityModel::GraspQualityModel(const GraspQualityModel& other)
    : forest_(other.forest_), feature_names_(other.feature_names_), path_(other.path_) {
  if (other.booster_)
    booster_ = booster_from_json(save_to_json(as_booster(other.booster_), path_), path_);
}

GraspQualityModel& GraspQualityModel::operator=(const GraspQualityModel& other) {
  if (this != &other) {
    GraspQualityModel copy(other);
    *this = std::move(copy);
  }
  return *this;
}

GraspQualityModel::GraspQualityModel(GraspQualityModel&& other) noexcept
    : booster_(std::exchange(other.booster_, nullptr)),
      forest_(std::move(other.forest_)),
      feature_names_(std::move(other.feature_names_)),
      path_(std::move(other.path_)) {}

GraspQualityModel& GraspQualityModel::operator=(GraspQualityModel&& other) noexcept {
  if (this != &other) {
    if (booster_) XGBoosterFree(as_booster(booster_));
    booster_ = std::exchange(other.booster_, nullptr);
    forest_ = std::move(other.forest_);
    feature_names_ = std::move(other.feature_names_);
    path_ = std::move(other.path_);
  }
  return *this;
}

GraspQualityModel::~GraspQualityModel() {
  if (booster_) XGBoosterFree(as_booster(booster_));
}

double GraspQualityModel::predict(const std::vector<float>& features) const {
  if (features.size() != feature_names_.size())
    throw InputError(path_ + ": predict() got " + std::to_string(features.size()) +
                     " features, the model expects " + std::to_string(feature_names_.size()));
  return predict_batch(features.data(), 1)[0];
}

std::vector<double> GraspQualityModel::predict_batch(const std::vector<float>& row_major,
                                                     std::size_t rows) const {
  if (row_major.size() != rows * feature_names_.size())
    throw InputError(path_ + ": predict_batch() got " + std::to_string(row_major.size()) +
                     " values for " + std::to_string(rows) + " rows, expected rows x " +
                     std::to_string(feature_names_.size()) + " features");
  return predict_batch(row_major.data(), rows);
}

std::vector<double> GraspQualityModel::predict_batch(const float* row_major,
                                                     std::size_t rows) const {
  if (!forest_) throw InputError("GraspQualityModel: used after being moved from");
  std::vector<double> out(rows);
  forest_->predict(row_major, rows, out.data());
  return out;
}

std::vector<double> GraspQualityModel::predict_batch_xgboost(const float* row_major,
                                                             std::size_t rows) const {
  if (!booster_) throw InputError("GraspQualityModel: used after being moved from");
  if (rows == 0) return {};
  const std::string values = array_interface(row_major, rows, feature_names_.size());
  const bst_ulong* shape = nullptr;
  bst_ulong dim = 0;
  const float* out = nullptr;
  check(XGBoosterPredictFromDense(as_booster(booster_), values.c_str(), kPredictConfig, nullptr,
                                  &shape, &dim, &out),
        path_ + ": prediction");
  // `out` belongs to the booster until its next call: copy now.
  return std::vector<double>(out, out + rows);
}

GraspQualityModel train_grasp_quality_model(const GraspDataset& all, const TrainOptions& options,
                                            const std::string& out_path) {
  if (options.rounds < 1)
    throw InputError("train: rounds is " + std::to_string(options.rounds) +
                     ", expected at least 1");
  if (options.max_depth < 1 || options.max_depth > 16)
    throw InputError("train: max_depth is " + std::to_string(options.max_depth) +
                     ", expected 1 to 16");
  if (!(options.eta > 0.0 && options.eta <= 1.0)) throw InputError("train: eta must be in (0, 1]");
  if (!(options.subsample > 0.0 && options.subsample <= 1.0) ||
      !(options.colsample_bytree > 0.0 && options.colsample_bytree <= 1.0))
    throw InputError("train: subsample and colsample_bytree must be in (0, 1]");
  const GraspDataset data = filter_by_engine(all, options.engine);
  const std::size_t rows = data.rows(), cols = data.num_features();
  if (rows == 0)
    throw InputError("train: no rows" + (options.engine.empty()
                                             ? std::string()
                                             : " labelled by engine '" + options.engine + "'"));
  if (cols == 0 || data.features.size() != rows * cols)
    throw InputError("train: the dataset's features are not rows x feature_names");
  const std::size_t positives = data.positives();
  if (positives == 0 || positives == rows)
    throw InputError("train: all " + std::to_string(rows) + " rows have label " +
                     std::to_string(positives ? 1 : 0) + ", expected both successes and failures");

  const std::string context = "train";
  DMatrixHandle dtrain = nullptr;
  check(XGDMatrixCreateFromMat_omp(data.features.data(), rows, cols,
                                   std::numeric_limits<float>::quiet_NaN(), &dtrain, 1),
        context);
  BoosterHandle b = nullptr;
  std::string bytes;
  try {
    const std::vector<float> labels(data.labels.begin(), data.labels.end());
    check(XGDMatrixSetFloatInfo(dtrain, "label", labels.data(), rows), context);
    check(XGBoosterCreate(&dtrain, 1, &b), context);
    auto num = [](double v) {
      std::ostringstream s;
      s.precision(17);
      s << v;
      return s.str();
    };
    const std::pair<const char*, std::string> params[] = {
        {"objective", "binary:logistic"},
        {"tree_method", "hist"},
        {"eval_metric", "logloss"},
        {"nthread", "1"},
        {"verbosity", "0"},
        {"seed", std::to_string(options.seed)},
        {"max_depth", std::to_string(options.max_depth)},
        {"eta", num(options.eta)},
        {"subsample", num(options.subsample)},
        {"colsample_bytree", num(options.colsample_bytree)},
        {"min_child_weight", num(options.min_child_weight)},
    };
    for (const auto& [key, value] : params)
      check(XGBoosterSetParam(b, key, value.c_str()), context + std::string(": parameter ") + key);
    for (int i = 0; i < options.rounds; ++i)
      check(XGBoosterUpdateOneIter(b, i, dtrain), context + ": round " + std::to_string(i));
    check(XGBoosterSetAttr(b, kFormatAttr, kGraspQualityModelFormat), context);
    check(XGBoosterSetAttr(b, kVersionAttr, std::to_string(kGraspQualityModelVersion).c_str()),
          context);
    check(XGBoosterSetAttr(b, kFeaturesAttr, Json(data.feature_names).dump().c_str()), context);
    bytes = save_to_json(b, context);
    std::ofstream out(out_path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) throw InputError(out_path + ": cannot write the grasp quality model");
  } catch (...) {
    if (b) XGBoosterFree(b);
    XGDMatrixFree(dtrain);
    throw;
  }
  XGDMatrixFree(dtrain);
  std::shared_ptr<const Forest> forest;
  try {
    forest = compile_forest(Json::parse(bytes), cols, out_path);
  } catch (...) {
    XGBoosterFree(b);
    throw;
  }
  return GraspQualityModel(b, std::move(forest), data.feature_names, out_path);
}

std::vector<std::size_t> model_feature_columns(const GraspQualityModel& model,
                                               const std::vector<std::string>& available,
                                               const std::string& context) {
  std::vector<std::size_t> columns;
  columns.reserve(model.feature_names().size());
  for (const std::string& name : model.feature_names()) {
    const auto it = std::find(available.begin(), available.end(), name);
    if (it == available.end())
      throw InputError(context + ": lacks the feature '" + name + "' of the model " + model.path() +
                       " (" + std::to_string(available.size()) + " features vs " +
                       std::to_string(model.feature_names().size()) +
                       "); retrain the model or recompute the features with `nbvgrasp grasp-data "
                       "featurize`");
    columns.push_back(static_cast<std::size_t>(it - available.begin()));
  }
  return columns;
}

}  // namespace nbvgrasp::grasp
