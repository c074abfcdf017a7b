#include "nbvgrasp/eval/reconstruction_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::eval {
namespace {

double ratio(std::int64_t num, std::int64_t den) {
  return den > 0 ? static_cast<double>(num) / static_cast<double>(den) : 0.0;
}

// 26-neighbourhood dilation of a voxel set given as a mask.
std::vector<std::uint8_t> dilate(const GridSpec& grid, const std::vector<std::uint8_t>& mask) {
  std::vector<std::uint8_t> out(mask.size(), 0);
  const int n = grid.resolution();
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (!mask[i]) continue;
    const VoxelIndex v = grid.unlinear(i);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const VoxelIndex w(v.x() + dx, v.y() + dy, v.z() + dz);
          if ((w.array() >= 0).all() && (w.array() < n).all()) out[grid.linear(w)] = 1;
        }
  }
  return out;
}

bool contains_box(const VoxelBox& outer, const VoxelBox& inner) {
  if (inner.empty()) return true;
  if (outer.empty()) return false;
  return (outer.lo.array() <= inner.lo.array()).all() &&
         (outer.hi.array() >= inner.hi.array()).all();
}

std::int64_t intersection_count(const VoxelBox& a, const VoxelBox& b) {
  if (a.empty() || b.empty()) return 0;
  VoxelBox c;
  c.lo = a.lo.cwiseMax(b.lo);
  c.hi = a.hi.cwiseMin(b.hi);
  return c.count();
}

nlohmann::ordered_json box_json(const VoxelBox& b) {
  if (b.empty()) return nullptr;
  return {{"lo", {b.lo.x(), b.lo.y(), b.lo.z()}}, {"hi", {b.hi.x(), b.hi.y(), b.hi.z()}}};
}

}  // namespace

std::string ReconstructionMetrics::to_json() const {
  nlohmann::ordered_json j;
  j["target_surface_voxels"] = target_surface_voxels;
  j["target_surface_observed"] = target_surface_observed;
  j["target_coverage"] = target_coverage;
  j["scene_surface_voxels"] = scene_surface_voxels;
  j["scene_surface_observed"] = scene_surface_observed;
  j["scene_coverage"] = scene_coverage;
  j["observed_voxels"] = observed_voxels;
  j["tsdf_error_voxels"] = tsdf_error_voxels;
  j["tsdf_rmse_voxels"] = tsdf_rmse_voxels;
  j["tsdf_mean_abs_voxels"] = tsdf_mean_abs_voxels;
  j["occupancy_iou"] = occupancy_iou;
  j["observed_occupancy_iou"] = observed_occupancy_iou;
  j["labelled_voxels"] = labelled_voxels;
  j["semantic_precision"] = semantic_precision;
  j["semantic_recall"] = semantic_recall;
  j["box"] = box_json(box);
  j["true_box"] = box_json(true_box);
  j["box_contains_target"] = box_contains_target;
  j["box_contains_target_within_voxel"] = box_contains_target_within_voxel;
  j["box_iou"] = box_iou;
  return j.dump();
}

ReconstructionMetrics evaluate_reconstruction(const GroundTruthVolume& truth, int target,
                                              const MapArrays& map) {
  const GridSpec& grid = truth.grid();
  const std::size_t count = grid.voxel_count();
  if (target < 0 || target >= truth.object_count()) {
    std::ostringstream os;
    os << "reconstruction metrics: target index " << target << " is not one of the scene's "
       << truth.object_count() << " objects";
    throw InputError(os.str());
  }
  if (map.tsdf == nullptr || map.weights == nullptr)
    throw InputError("reconstruction metrics: the map needs TSDF values and weights");
  auto check_size = [&](std::size_t n, const char* what) {
    if (n != count) {
      std::ostringstream os;
      os << "reconstruction metrics: " << what << " has " << n << " voxels, the ground truth grid "
         << grid.resolution() << "^3 has " << count;
      throw InputError(os.str());
    }
  };
  check_size(map.tsdf->size(), "the TSDF");
  check_size(map.weights->size(), "the weight grid");
  if (map.labels) check_size(map.labels->size(), "the label grid");
  if (!(map.truncation > 0.0) || !std::isfinite(map.truncation)) {
    std::ostringstream os;
    os << "reconstruction metrics: truncation " << map.truncation << " m must be positive";
    throw InputError(os.str());
  }
  if (map.truncation > truth.sdf_band() * (1.0 + 1e-9)) {
    std::ostringstream os;
    os << "reconstruction metrics: TSDF truncation " << map.truncation
       << " m exceeds the ground truth's SDF band " << truth.sdf_band()
       << " m; compute the ground truth with sdf_band >= truncation";
    throw InputError(os.str());
  }

  const std::vector<float>& tsdf = *map.tsdf;
  const std::vector<float>& weights = *map.weights;
  const double h = grid.voxel_size();
  const double trunc = map.truncation;
  ReconstructionMetrics m;

  // Coverage.
  const auto& target_surface = truth.surface_voxels(target);
  m.target_surface_voxels = static_cast<std::int64_t>(target_surface.size());
  for (const std::uint32_t i : target_surface)
    if (weights[i] > 0.0f) ++m.target_surface_observed;
  m.target_coverage = ratio(m.target_surface_observed, m.target_surface_voxels);
  std::vector<std::uint8_t> scene_surface(count, 0);
  for (int o = 0; o < truth.object_count(); ++o)
    for (const std::uint32_t i : truth.surface_voxels(o)) scene_surface[i] = 1;

  // One pass over the grid for coverage, TSDF error and occupancy.
  double sum2 = 0.0, sum_abs = 0.0;
  std::int64_t inter = 0, uni = 0, inter_obs = 0, uni_obs = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const bool observed = weights[i] > 0.0f;
    const bool truly_occupied = truth.labels()[i] != 0;
    if (scene_surface[i]) {
      ++m.scene_surface_voxels;
      if (observed) ++m.scene_surface_observed;
    }
    const bool predicted_occupied = observed && tsdf[i] < 0.0f;
    if (predicted_occupied && truly_occupied) ++inter;
    if (predicted_occupied || truly_occupied) ++uni;
    if (!observed) continue;
    ++m.observed_voxels;
    if (predicted_occupied && truly_occupied) ++inter_obs;
    if (predicted_occupied || truly_occupied) ++uni_obs;
    const double gt_sdf = truth.sdf_values()[i];
    // The truth is stored as float: a value clamped at the band reads a hair below it.
    if (std::abs(tsdf[i]) < 1.0f || std::abs(gt_sdf) < trunc * (1.0 - 1e-6)) {
      const double e =
          (static_cast<double>(tsdf[i]) * trunc - std::clamp(gt_sdf, -trunc, trunc)) / h;
      sum2 += e * e;
      sum_abs += std::abs(e);
      ++m.tsdf_error_voxels;
    }
  }
  m.scene_coverage = ratio(m.scene_surface_observed, m.scene_surface_voxels);
  if (m.tsdf_error_voxels > 0) {
    m.tsdf_rmse_voxels = std::sqrt(sum2 / static_cast<double>(m.tsdf_error_voxels));
    m.tsdf_mean_abs_voxels = sum_abs / static_cast<double>(m.tsdf_error_voxels);
  }
  m.occupancy_iou = ratio(inter, uni);
  m.observed_occupancy_iou = ratio(inter_obs, uni_obs);

  // Semantics and B_t.
  m.true_box = truth.object_box(target);
  std::vector<std::uint8_t> labelled(count, 0);
  if (map.labels) {
    for (std::size_t i = 0; i < count; ++i) {
      const std::int32_t l = (*map.labels)[i];
      if (l != 0 && (map.target_label == 0 || l == map.target_label)) {
        labelled[i] = 1;
        ++m.labelled_voxels;
        m.box.extend(grid.unlinear(i));
      }
    }
  }
  if (m.labelled_voxels > 0) {
    std::vector<std::uint8_t> target_voxels(count, 0);
    const std::int32_t target_label = 1 + target;
    for (std::size_t i = 0; i < count; ++i)
      if (truth.labels()[i] == target_label) target_voxels[i] = 1;
    for (const std::uint32_t i : target_surface) target_voxels[i] = 1;
    const std::vector<std::uint8_t> near_target = dilate(grid, target_voxels);
    const std::vector<std::uint8_t> near_label = dilate(grid, labelled);
    std::int64_t true_positive = 0, recalled = 0;
    for (std::size_t i = 0; i < count; ++i)
      if (labelled[i] && near_target[i]) ++true_positive;
    for (const std::uint32_t i : target_surface)
      if (near_label[i]) ++recalled;
    m.semantic_precision = ratio(true_positive, m.labelled_voxels);
    m.semantic_recall = ratio(recalled, m.target_surface_voxels);
  }
  m.box_contains_target = !m.box.empty() && contains_box(m.box, m.true_box);
  if (!m.box.empty()) {
    VoxelBox grown = m.box;
    grown.lo -= VoxelIndex::Ones();
    grown.hi += VoxelIndex::Ones();
    m.box_contains_target_within_voxel = contains_box(grown, m.true_box);
  }
  const std::int64_t i_box = intersection_count(m.box, m.true_box);
  m.box_iou = ratio(i_box, m.box.count() + m.true_box.count() - i_box);
  return m;
}

ReconstructionMetrics evaluate_reconstruction(const GroundTruthVolume& truth, int target,
                                              const perception::TsdfVolume& tsdf,
                                              const perception::SemanticGrid* semantic,
                                              const std::string& target_class) {
  auto same_grid = [&](const GridSpec& g) {
    return g.resolution() == truth.grid().resolution() && g.size() == truth.grid().size() &&
           g.origin() == truth.grid().origin();
  };
  if (!same_grid(tsdf.grid()))
    throw InputError("reconstruction metrics: the TSDF grid differs from the ground truth's grid");
  MapArrays map;
  map.tsdf = &tsdf.values();
  map.weights = &tsdf.weights();
  map.truncation = tsdf.truncation();
  if (semantic) {
    if (!same_grid(semantic->grid()))
      throw InputError(
          "reconstruction metrics: the semantic grid differs from the ground truth's grid");
    if (target_class.empty()) {
      map.labels = &semantic->labels();
    } else if (const int id = semantic->find_label(target_class); id != 0) {
      map.labels = &semantic->labels();
      map.target_label = id;
    }  // a class never seen labels nothing: S_t is empty
  }
  return evaluate_reconstruction(truth, target, map);
}

}  // namespace nbvgrasp::eval
