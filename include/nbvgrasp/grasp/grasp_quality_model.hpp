#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "nbvgrasp/grasp/grasp_dataset.hpp"

namespace nbvgrasp::grasp {

/// Booster attribute values that mark a model file as ours (docs/GRASPING.md).
inline constexpr const char* kGraspQualityModelFormat = "nbvgrasp-grasp-quality-model";
inline constexpr int kGraspQualityModelVersion = 1;

/// Hyper-parameters of train_grasp_quality_model. Training runs on one thread, so the same data,
/// options and seed give the same model file byte for byte.
struct TrainOptions {
  int rounds = 300;               ///< boosting rounds (trees)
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
/// Prediction runs on one thread (nthread = 1), so a trial stays single-threaded and its results
/// deterministic. An instance must be used by one thread at a time; copies are independent
/// boosters and may be used from different threads.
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

 private:
  GraspQualityModel(void* booster, std::vector<std::string> feature_names, std::string path);

  void* booster_ = nullptr;  ///< BoosterHandle; XGBoost's headers stay in the .cpp
  std::vector<std::string> feature_names_;
  std::string path_;

  friend GraspQualityModel train_grasp_quality_model(const GraspDataset& data,
                                                     const TrainOptions& options,
                                                     const std::string& out_path);
};

/// Trains the classifier on `data` (the rows of options.engine when set), writes the model file
/// to out_path (XGBoost JSON plus the nbvgrasp attributes) and returns it. Throws InputError when
/// the options are out of range, no row is left, the rows hold only one label, or out_path cannot
/// be written.
GraspQualityModel train_grasp_quality_model(const GraspDataset& data, const TrainOptions& options,
                                            const std::string& out_path);

}  // namespace nbvgrasp::grasp
