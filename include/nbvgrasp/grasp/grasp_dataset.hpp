#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace nbvgrasp::grasp {

/// The `format` tag of a grasp dataset's dataset.json and the version this reader understands.
inline constexpr const char* kGraspDatasetFormat = "nbvgrasp-grasp-data";
inline constexpr int kGraspDatasetVersion = 1;

/// Labelled grasp candidates for the learned grasp quality (docs/GRASPING.md, "Learned grasp
/// quality"): one row per executed candidate, its feature vector, whether physics judged it a
/// success, and the analytic detector's hand-set quality as the baseline score. Row i of every
/// per-row vector describes the same candidate; features are row-major (rows() x num_features()),
/// NaN where the data file had null (a missing feature).
struct GraspDataset {
  std::vector<std::string> feature_names;
  std::vector<float> features;           ///< row-major, rows() * num_features() values
  std::vector<int> labels;               ///< 1 = success, 0 = failure
  std::vector<std::string> groups;       ///< scene id ("packed-2001")
  std::vector<std::string> engines;      ///< physics engine that labelled the row ("ode")
  std::vector<int> candidates;           ///< candidate index within its scene (detector order)
  std::vector<double> analytic_quality;  ///< the analytic detector's quality in [0, 1]
  std::vector<std::string> outcomes;     ///< "success", "collision", "slipped", ...
  std::vector<std::string> objects;      ///< the grasp's object id ("" when the line has none)
  std::vector<std::string> kinds;        ///< the scene's kind ("packed", "pile"; "" when none)

  std::size_t rows() const { return labels.size(); }
  std::size_t num_features() const { return feature_names.size(); }
  /// Number of rows with label 1.
  std::size_t positives() const;
  /// Appends row i of `other` (same feature names).
  void append_row(const GraspDataset& other, std::size_t i);
};

/// Reads the dataset directory `dir`: dir/dataset.json ({"format": "nbvgrasp-grasp-data",
/// "version": 1, "feature_names": [...]}) and every dir/*.jsonl label file in sorted file-name
/// order (blank lines skipped). Throws InputError naming the file, line and field for a missing
/// dataset.json, a wrong format or version, a directory without .jsonl files, a line that is not
/// JSON (a truncated last line included), a missing or mistyped field or a features array whose
/// length differs from feature_names.
GraspDataset load_grasp_dataset(const std::string& dir);

/// Reads several dataset directories and concatenates their rows in the given order. Throws
/// InputError when the list is empty or the directories' feature names differ.
GraspDataset load_grasp_datasets(const std::vector<std::string>& dirs);

/// The rows labelled by `engine` ("ode", "simbody"); an empty engine keeps every row.
GraspDataset filter_by_engine(const GraspDataset& data, const std::string& engine);

/// The rows of scenes of `kind` ("packed", "pile"); an empty kind keeps every row.
GraspDataset filter_by_kind(const GraspDataset& data, const std::string& kind);

/// Reads and checks dir/dataset.json (format, version, feature names) as load_grasp_dataset does
/// and returns its feature names; InputError naming the file and field otherwise.
std::vector<std::string> read_grasp_dataset_feature_names(const std::string& dir);

/// The dataset with only the feature columns `columns` (indices into data.feature_names), in that
/// order; the rows and their other fields unchanged.
GraspDataset select_feature_columns(const GraspDataset& data,
                                    const std::vector<std::size_t>& columns);

/// The dataset without the features named in `names` (the others keep their order): trains a
/// model on a subset, as an ablation or to retrain a model of an older build that computed fewer.
/// Throws InputError naming a feature the dataset does not have.
GraspDataset drop_features(const GraspDataset& data, const std::vector<std::string>& names);

}  // namespace nbvgrasp::grasp
