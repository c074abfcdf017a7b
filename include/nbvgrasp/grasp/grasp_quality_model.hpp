#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "nbvgrasp/grasp/grasp_dataset.hpp"

namespace nbvgrasp::grasp {

namespace detail {
struct GraspQualityForest;  ///< the trees as flat arrays (grasp_quality_model.cpp)
}  // namespace detail

/// Booster attribute values that mark a model file as ours (docs/GRASPING.md).
inline constexpr const char* kGraspQualityModelFormat = "nbvgrasp-grasp-quality-model";
inline constexpr int kGraspQualityModelVersion = 1;

/// Hyper-parameters of train_grasp_quality_model. Training runs on one thread, so the same data,
/// options and seed give the same model file byte for byte.
struct TrainOptions {
  int rounds = 300;  ///< boosting rounds (trees)
  int max_depth = 6;
  double eta = 0.1;               ///< learning rate
  double subsample = 0.8;         ///< row fraction per tree
  double colsample_bytree = 0.8;  ///< feature fraction per tree
  double min_child_weight = 1.0;
  std::uint64_t seed = 1;
  std::string engine;  ///< train only on rows labelled by this engine; empty = all rows
};

/// The learned grasp success probability: a gradient-boosted tree classifier (XGBoost,
/// binary:logistic) over the candidate features of a GraspDataset. The model file is XGBoost's
/// JSON model with three booster attributes: nbvgrasp_format (kGraspQualityModelFormat),
/// nbvgrasp_version and nbvgrasp_feature_names (a JSON array, the order predict() expects).
///
/// Prediction runs on the calling thread only, so a trial stays single-threaded and its results
/// deterministic. predict_batch evaluates the trees itself from a flat copy made at load (the
/// same comparisons, missing-value directions and float sums as XGBoost, several rows per tree at
/// once: about 2.5x faster than XGBoost's in-place prediction with nthread = 1, which
/// predict_batch_xgboost runs as the reference). predict/predict_batch are safe from several
/// threads; predict_batch_xgboost must be used by one thread per instance (copies are
/// independent boosters).
class GraspQualityModel {
 public:
  /// Loads a model file written by train_grasp_quality_model. Throws InputError naming the file
  /// when it is missing, unreadable, not an XGBoost model (corrupt or truncated JSON) or lacks the
  /// nbvgrasp attributes.
  static GraspQualityModel load(const std::string& path);

  GraspQualityModel(const GraspQualityModel& other);
  GraspQualityModel& operator=(const GraspQualityModel& other);
  GraspQualityModel(GraspQualityModel&& other) noexcept;
  GraspQualityModel& operator=(GraspQualityModel&& other) noexcept;
  ~GraspQualityModel();

  /// The features predict() expects, in order.
  const std::vector<std::string>& feature_names() const { return feature_names_; }
  /// The file the model was loaded from or saved to.
  const std::string& path() const { return path_; }

  /// Success probability in [0, 1] of one candidate; NaN features count as missing. Throws
  /// InputError when features.size() != feature_names().size().
  double predict(const std::vector<float>& features) const;
  /// Success probabilities of `rows` candidates, row-major (rows x feature_names().size()). Throws
  /// InputError when row_major.size() != rows * feature_names().size().
  std::vector<double> predict_batch(const std::vector<float>& row_major, std::size_t rows) const;
  /// predict_batch over a pointer (no copy).
  std::vector<double> predict_batch(const float* row_major, std::size_t rows) const;
  /// The same probabilities from XGBoost's own in-place prediction (nthread = 1): the reference
  /// predict_batch is tested against; slower.
  std::vector<double> predict_batch_xgboost(const float* row_major, std::size_t rows) const;

 private:
  GraspQualityModel(void* booster, std::shared_ptr<const detail::GraspQualityForest> forest,
                    std::vector<std::string> feature_names, std::string path);

  void* booster_ = nullptr;  ///< BoosterHandle; XGBoost's headers stay in the .cpp
  std::shared_ptr<const detail::GraspQualityForest> forest_;  ///< immutable, shared by copies
  std::vector<std::string> feature_names_;
  std::string path_;

  friend GraspQualityModel train_grasp_quality_model(const GraspDataset& data,
                                                     const TrainOptions& options,
                                                     const std::string& out_path);
};

/// The model of `path`, read once per process and shared by every caller (an experiment builds one
/// detector per trial; a grasp-data worker scores many scenes). Safe from several threads. The
/// models are never freed: XGBoost's statics may be gone when they would be at exit. Throws as
/// GraspQualityModel::load.
std::shared_ptr<const GraspQualityModel> load_shared_grasp_quality_model(const std::string& path);

/// Where each of the model's features sits in `available` (the detector's or a dataset's feature
/// list, by name), so that a model trained on fewer features than a later build computes keeps
/// working. Throws InputError naming `context` and the first feature `available` lacks.
std::vector<std::size_t> model_feature_columns(const GraspQualityModel& model,
                                               const std::vector<std::string>& available,
                                               const std::string& context);

/// Trains the classifier on `data` (the rows of options.engine when set), writes the model file
/// to out_path (XGBoost JSON plus the nbvgrasp attributes) and returns it. Throws InputError when
/// the options are out of range, no row is left, the rows hold only one label, or out_path cannot
/// be written.
GraspQualityModel train_grasp_quality_model(const GraspDataset& data, const TrainOptions& options,
                                            const std::string& out_path);

}  // namespace nbvgrasp::grasp
