#include "learned_features.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {

const std::vector<std::string>& grasp_feature_names() {
  static const std::vector<std::string> names = {
      "width",              // m between the contacts
      "width_margin",       // m to the hand's maximum opening
      "approach_z",         // world z of the approach (-1: straight down)
      "closing_z",          // |world z| of the closing direction
      "height",             // m of the TCP above the table
      "table_margin",       // m between the lowest hand point (swept) and the table
      "depth",              // m of material above the TCP along -approach (finger engagement)
      "contacts_observed",  // 0, 1, 2 contacts whose material behind was seen
      "cos_normal_min",     // contact normals against the closing line
      "cos_normal_max",
      "cone_tan2_min",  // tan^2 of the larger of normal and zero-set tilt, per contact
      "cone_tan2_max",
      "support_min",  // pad samples with material behind them, per pad
      "support_max",
      "observed_closing",  // observed fraction of the region between the pads
      "closing_unknown",   // fraction of the finger paths (full opening -> contact) unseen
      "closing_occupied",  // ... in occupied space before the contact (a gap, a neighbour)
      "palm_unknown",      // unseen fraction of palm samples (swept back to the pregrasp)
      "camera_unknown",
      "approach_fingers_unknown",  // open fingers on the way in from the pregrasp
      "approach_fingers_occupied",
      "finger_sweep_unknown",  // the fingers' closing sweep volume at the grasp
      "finger_sweep_occupied",
      "analytic_antipodal",  // the analytic detector's four factors, unclamped by its rules
      "analytic_support",
      "analytic_observed",
      "analytic_width",
      "gradient_norm",  // mean TSDF gradient at the contacts (map sharpness)
      // What the hand lifts beyond its pads: material or hidden space (not observed free) in
      // world-aligned cubes around the TCP, as a mass proxy, and the horizontal distance of its
      // centroid from the closing line, the lever arm gravity twists the grasp about the pads with.
      "mass_5cm",   // litres not free within 5 cm (cube half side) of the TCP
      "arm_5cm",    // m from the closing line to that volume's centroid, horizontally
      "mass_10cm",  // ... within 10 cm
      "arm_10cm",
      "rise_10cm",  // m of that centroid above the TCP (world z)
      // How close the hand body (palm and camera) comes to what it might hit: the gap along the
      // approach from the body's face at the grasp to the first occupied (not free) point in its
      // footprint, and the occupied and unseen fractions of a 1 cm shell around the body's sweep.
      "palm_gap_occupied",  // m, capped at 0.04
      "palm_gap_nonfree",
      "body_shell_occupied",
      "body_shell_unknown",
      // The open fingers' lateral clearance: from their inner faces over the approach (pregrasp
      // to grasp) inward along the closing line to the first occupied (not free) point.
      "finger_gap_occupied",  // m, capped at 0.02
      "finger_gap_nonfree",
  };
  return names;
}

std::string to_string(CertainRejection rejection) {
  switch (rejection) {
    case CertainRejection::kNone:
      return "none";
    case CertainRejection::kNoMaterial:
      return "no-material";
    case CertainRejection::kWidth:
      return "width";
    case CertainRejection::kTable:
      return "table";
    case CertainRejection::kOccupied:
      return "occupied";
    case CertainRejection::kDescent:
      return "descent";
  }
  return "unknown";
}

LearnedDetectorOptions learned_detector_options(const GraspConfig& config) {
  LearnedDetectorOptions options;
  options.sampler.friction_coefficient = config.friction_coefficient;
  options.tilted_approaches = config.tilted_approaches;
  options.tilted_approach_deg = config.tilted_approach_deg;
  return options;
}

void LearnedDetectorOptions::validate() const {
  sampler.validate();
  if (!(feature_spacing_voxels >= 0.5 && feature_spacing_voxels <= 8.0))
    throw ConfigError("learned detector: feature_spacing_voxels must be in [0.5, 8], got " +
                      std::to_string(feature_spacing_voxels));
  if (!(descent_height >= 0.0 && descent_height <= 1.0))
    throw ConfigError("learned detector: descent_height must be in [0, 1] m, got " +
                      std::to_string(descent_height));
  if (!(approach_margin >= 0.0 && approach_margin <= 0.05))
    throw ConfigError("learned detector: approach_margin must be in [0, 0.05] m, got " +
                      std::to_string(approach_margin));
  if (tilted_approaches < 0 || tilted_approaches > 16)
    throw ConfigError("learned detector: tilted_approaches must be in [0, 16], got " +
                      std::to_string(tilted_approaches));
  if (!(tilted_approach_deg >= 0.0 && tilted_approach_deg <= 60.0))
    throw ConfigError("learned detector: tilted_approach_deg must be in [0, 60], got " +
                      std::to_string(tilted_approach_deg));
}

namespace detail {

namespace {

constexpr double kShellMargin = 0.01;   // m around the hand body for the shell features
constexpr double kMaxGap = 0.04;        // m: the body gaps are not looked for farther
constexpr double kMaxFingerGap = 0.02;  // m: nor the finger gaps
// The body's lattices (gap columns, shell) are this much coarser than the hand parts': the body
// is large, and its features are computed for every candidate of every tick.
constexpr double kCoarse = 2.0;

float clip(double v, double lo, double hi) { return static_cast<float>(std::clamp(v, lo, hi)); }

}  // namespace

unsigned feature_groups_of(const std::vector<std::size_t>& columns) {
  unsigned groups = kCoreFeatures;
  for (std::size_t k : columns) groups |= feature_group(static_cast<int>(k));
  return groups;
}

unsigned feature_group(int index) {
  // By name, so that the groups follow grasp_feature_names() wherever entries are added.
  static const std::vector<unsigned> groups = [] {
    auto starts = [](const std::string& name, const char* prefix) {
      return name.rfind(prefix, 0) == 0;
    };
    std::vector<unsigned> g;
    for (const std::string& n : grasp_feature_names()) {
      if (starts(n, "mass_") || starts(n, "arm_") || starts(n, "rise_"))
        g.push_back(kMassFeatures);
      else if (starts(n, "palm_gap_"))
        g.push_back(kBodyGapFeatures);
      else if (starts(n, "body_shell_"))
        g.push_back(kBodyShellFeatures);
      else if (starts(n, "finger_gap_"))
        g.push_back(kFingerGapFeatures);
      else
        g.push_back(kCoreFeatures);
    }
    return g;
  }();
  assert(index >= 0 && index < static_cast<int>(groups.size()));
  return groups[static_cast<std::size_t>(index)];
}

FeatureEvaluator::FeatureEvaluator(const LearnedDetectorOptions& options,
                                   const perception::TsdfVolume& tsdf, unsigned groups)
    : o_(options),
      groups_(groups),
      analytic_(options.sampler, tsdf),
      h_(tsdf.grid().voxel_size()),
      n_(tsdf.grid().resolution()) {
  const AntipodalOptions& s = o_.sampler;
  const HandModel& hand = s.hand;
  const double spacing = o_.feature_spacing_voxels * h_;
  const double W = hand.max_width;
  Aabb palm = hand.palm;
  palm.min.z() -= s.approach_sweep;
  palm_ = lattice_box(palm, spacing);
  if (hand.include_camera) {
    Aabb cam = hand.camera;
    cam.min.z() -= s.approach_sweep;
    camera_ = lattice_box(cam, spacing);
  }
  for (int side = -1; side <= 1; side += 2) {
    Aabb f = hand.finger(W, side);
    f.max.z() = f.min.z();
    f.min.z() -= s.approach_sweep;
    approach_fingers_.push_back(lattice_box(f, spacing));
  }
  // The descent: the open hand at the pregrasp, inflated by the margin.
  const Eigen::Vector3d m = Eigen::Vector3d::Constant(o_.approach_margin);
  for (const Aabb& part : hand.parts(W)) {
    // Not inflated along the approach: at the pregrasp the finger tips are where the approach
    // starts, and the approach itself is judged by the features.
    Aabb box(part.min - m, part.max + m);
    box.max.z() = part.max.z();
    box.min.z() -= s.approach_sweep;
    box.max.z() -= s.approach_sweep;
    descent_.push_back(box_lattice(box, spacing));
  }
  for (int i = -1; i <= 1; ++i)
    for (int k = -1; k <= 1; ++k)
      normal_offsets_.emplace_back(0.6 * i * hand.pad_half_x,
                                   hand.pad_center_z + 0.6 * k * hand.pad_half_z);
  // The body's footprint on its face (palm and camera, grasp frame x-y) and the shell around its
  // sweep: the faces of each box inflated by kShellMargin sideways and in front, one lattice
  // layer each (the back is where the descent came from).
  std::vector<Aabb> body = {hand.palm};
  if (hand.include_camera) body.push_back(hand.camera);
  for (const Aabb& part : body) {
    const LatticeBox b = lattice_box(part, kCoarse * spacing);
    for (int i = 0; i < b.n[0]; ++i)
      for (int j = 0; j < b.n[1]; ++j)
        gap_columns_body_.emplace_back(b.min.x() + b.d.x() * i, b.min.y() + b.d.y() * j,
                                       part.max.z());
    const Aabb shell(part.min - Eigen::Vector3d(kShellMargin, kShellMargin, s.approach_sweep),
                     part.max + Eigen::Vector3d::Constant(kShellMargin));
    for (int axis = 0; axis < 3; ++axis)
      for (int end = 0; end < 2; ++end) {
        if (axis == 2 && end == 0) continue;
        LatticeBox face = lattice_box(shell, kCoarse * spacing);
        face.min[axis] = end == 0 ? shell.min[axis] : shell.max[axis];
        face.d[axis] = 0.0;
        face.n[axis] = 1;
        body_shell_.push_back(face);
      }
  }
  // Nearest the approach axis first: the grasp's own object is usually there, and the first
  // short gap found bounds the march of the other columns (the result is the same in any order).
  std::stable_sort(gap_columns_body_.begin(), gap_columns_body_.end(),
                   [](const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
                     return p.head<2>().squaredNorm() < q.head<2>().squaredNorm();
                   });
  {
    // The inner face of each finger at full opening, swept back over the approach.
    const Aabb f = hand.finger(W, 1);
    const LatticeBox b = lattice_box(
        Aabb(Eigen::Vector3d(f.min.x(), f.min.y(), f.min.z() - s.approach_sweep), f.max), spacing);
    for (int side = -1; side <= 1; side += 2)
      for (int i = 0; i < b.n[0]; ++i)
        for (int k = 0; k < b.n[2]; ++k)
          gap_columns_fingers_.emplace_back(b.min.x() + b.d.x() * i, side * f.min.y(),
                                            b.min.z() + b.d.z() * k);
  }
  // Column prefix counts of occupied voxels for the descent check.
  const MapField& f = analytic_.field();
  occupied_below_.assign(static_cast<std::size_t>(n_) * n_ * (n_ + 1), 0);
  for (int i = 0; i < n_; ++i)
    for (int j = 0; j < n_; ++j) {
      int* col = &occupied_below_[(static_cast<std::size_t>(i) * n_ + j) * (n_ + 1)];
      for (int k = 0; k < n_; ++k) col[k + 1] = col[k] + (f.voxel_state(i, j, k) == kOccupied);
    }
  // Summed-volume tables of the voxels that are not free: their count and, for the mass
  // features, their index moments (hidden space inside and below objects included). One pass.
  const std::size_t side = static_cast<std::size_t>(n_) + 1;
  std::vector<int>* tables[4] = {&nonfree_sums_, &mass_i_sums_, &mass_j_sums_, &mass_k_sums_};
  const int table_count = groups_ & kMassFeatures ? 4 : 1;
  for (int t = 0; t < table_count; ++t) tables[t]->assign(side * side * side, 0);
  for (int i = 1; i <= n_; ++i)
    for (int j = 1; j <= n_; ++j)
      for (int k = 1; k <= n_; ++k) {
        const bool nonfree = f.voxel_state(i - 1, j - 1, k - 1) != kFree;
        const int value[4] = {nonfree ? 1 : 0, nonfree ? i - 1 : 0, nonfree ? j - 1 : 0,
                              nonfree ? k - 1 : 0};
        const std::size_t x = (static_cast<std::size_t>(i) * side + j) * side + k;
        const std::size_t di = side * side, dj = side;
        for (int t = 0; t < table_count; ++t) {
          int* a = tables[t]->data();
          a[x] = value[t] + a[x - di] + a[x - dj] + a[x - 1] - a[x - di - dj] - a[x - di - 1] -
                 a[x - dj - 1] + a[x - di - dj - 1];
        }
      }
}

int FeatureEvaluator::box_sum(const std::vector<int>& table, const int* lo, const int* hi) const {
  const std::size_t side = static_cast<std::size_t>(n_) + 1;
  const int* t = table.data();
  const std::size_t i0 = lo[0] * side, i1 = (hi[0] + 1) * side, j0 = lo[1], j1 = hi[1] + 1;
  const std::size_t k0 = lo[2], k1 = hi[2] + 1;
  auto at = [&](std::size_t i, std::size_t j, std::size_t k) { return t[(i + j) * side + k]; };
  return at(i1, j1, k1) - at(i0, j1, k1) - at(i1, j0, k1) - at(i1, j1, k0) + at(i0, j0, k1) +
         at(i0, j1, k0) + at(i1, j0, k0) - at(i0, j0, k0);
}

FeatureEvaluator::Mass FeatureEvaluator::mass_near(const Eigen::Vector3d& c, double half) const {
  Mass m;
  const Eigen::Vector3d& origin = analytic_.field().origin();
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    // The voxels whose centres lie in [c - half, c + half].
    lo[a] = std::max(0, static_cast<int>(std::ceil((c[a] - half - origin[a]) / h_ - 0.5)));
    hi[a] = std::min(n_ - 1, static_cast<int>(std::floor((c[a] + half - origin[a]) / h_ - 0.5)));
  }
  // Above the table only: the grid reaches below its top, where the table's own surface lies.
  lo[2] = std::max(lo[2], static_cast<int>(std::ceil((o_.sampler.table_height - origin.z()) / h_)));
  for (int a = 0; a < 3; ++a)
    if (lo[a] > hi[a]) return m;
  const int count = box_sum(nonfree_sums_, lo, hi);
  if (count == 0) return m;
  m.volume = count * h_ * h_ * h_;
  const double inv = 1.0 / count;
  m.centroid = origin + h_ * Eigen::Vector3d(box_sum(mass_i_sums_, lo, hi) * inv + 0.5,
                                             box_sum(mass_j_sums_, lo, hi) * inv + 0.5,
                                             box_sum(mass_k_sums_, lo, hi) * inv + 0.5);
  return m;
}

bool FeatureEvaluator::box_free(const int* lo, const int* hi) const {
  return box_sum(nonfree_sums_, lo, hi) == 0;
}

bool FeatureEvaluator::voxels_free(const double* glo, const double* ghi) const {
  for (int a = 0; a < 3; ++a)
    if (ghi[a] < 0 || glo[a] >= n_) return true;  // every point outside the grid
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = glo[a] > 0 ? static_cast<int>(glo[a]) : 0;
    hi[a] = ghi[a] < n_ ? static_cast<int>(ghi[a]) : n_ - 1;
  }
  return box_free(lo, hi);
}

FeatureEvaluator::Counts FeatureEvaluator::count_states(const LatticeBox& b,
                                                        const Eigen::Vector3d& c,
                                                        const Eigen::Matrix3d& R,
                                                        bool stop_at_occupied) const {
  Counts n;
  const MapField& f = analytic_.field();
  // c + R * o per point with o = (x_i, y_j, z_k), without the 3x3 product per point: Eigen
  // evaluates R * o as (R(r,0) o_x + R(r,1) o_y) + R(r,2) o_z for rows 0 and 1 (one SSE2 packet)
  // and R(2,0) o_x + (R(2,1) o_y + R(2,2) o_z) for row 2, so the per-axis products are formed once
  // and summed in that order: the same bits as c + R * o (tests/grasp_test.cpp checks it).
  constexpr int kMaxZ = 64;
  if (b.size() == 0) return n;
  if (b.n[2] > kMaxZ) {
    for (int k = 0; k < b.n[2]; ++k)
      for (int i = 0; i < b.n[0]; ++i)
        for (int j = 0; j < b.n[1]; ++j) {
          const std::uint8_t s = f.state(c + R * b.point(i, j, k));
          ++n.total;
          if (s == kUnknown) ++n.unknown;
          if (s == kOccupied) {
            ++n.occupied;
            if (stop_at_occupied) return n;
          }
        }
    return n;
  }
  double z0[kMaxZ], z1[kMaxZ], z2[kMaxZ];
  for (int k = 0; k < b.n[2]; ++k) {
    const double z = b.min.z() + b.d.z() * k;
    z0[k] = R(0, 2) * z;
    z1[k] = R(1, 2) * z;
    z2[k] = R(2, 2) * z;
  }
  const Eigen::Vector3d& origin = f.origin();
  const double inv_h = f.inv_voxel_size();
  n.total = b.size();
  {
    // The whole lattice: its 8 corners bound the grid coordinates of all points (see below).
    double glo[3], ghi[3];
    for (int t = 0; t < 8; ++t) {
      const double x = b.min.x() + b.d.x() * (t & 1 ? b.n[0] - 1 : 0);
      const double y = b.min.y() + b.d.y() * (t & 2 ? b.n[1] - 1 : 0);
      const int k = t & 4 ? b.n[2] - 1 : 0;
      const double g[3] = {((c.x() + ((R(0, 0) * x + R(0, 1) * y) + z0[k])) - origin.x()) * inv_h,
                           ((c.y() + ((R(1, 0) * x + R(1, 1) * y) + z1[k])) - origin.y()) * inv_h,
                           ((c.z() + (R(2, 0) * x + (R(2, 1) * y + z2[k]))) - origin.z()) * inv_h};
      for (int a = 0; a < 3; ++a) {
        glo[a] = t == 0 ? g[a] : std::min(glo[a], g[a]);
        ghi[a] = t == 0 ? g[a] : std::max(ghi[a], g[a]);
      }
    }
    if (voxels_free(glo, ghi)) return n;
  }
  for (int i = 0; i < b.n[0]; ++i) {
    const double x = b.min.x() + b.d.x() * i;
    const double x0 = R(0, 0) * x, x1 = R(1, 0) * x, x2 = R(2, 0) * x;
    for (int j = 0; j < b.n[1]; ++j) {
      const double y = b.min.y() + b.d.y() * j;
      const double s0 = x0 + R(0, 1) * y, s1 = x1 + R(1, 1) * y, y2 = R(2, 1) * y;
      int unknown = 0, occupied = 0;
      {
        // Each grid coordinate is monotonic in k (sums and products of monotonic terms), so the
        // column's first and last points bound the voxels of all of them: a column in voxels that
        // are all free needs no per-point look-up.
        const int last = b.n[2] - 1;
        const double g0[3] = {((c.x() + (s0 + z0[0])) - origin.x()) * inv_h,
                              ((c.y() + (s1 + z1[0])) - origin.y()) * inv_h,
                              ((c.z() + (x2 + (y2 + z2[0]))) - origin.z()) * inv_h};
        const double g1[3] = {((c.x() + (s0 + z0[last])) - origin.x()) * inv_h,
                              ((c.y() + (s1 + z1[last])) - origin.y()) * inv_h,
                              ((c.z() + (x2 + (y2 + z2[last]))) - origin.z()) * inv_h};
        double glo[3], ghi[3];
        for (int a = 0; a < 3; ++a) {
          glo[a] = std::min(g0[a], g1[a]);
          ghi[a] = std::max(g0[a], g1[a]);
        }
        if (voxels_free(glo, ghi)) continue;
      }
      for (int k = 0; k < b.n[2]; ++k) {
        const double px = c.x() + (s0 + z0[k]);
        const double py = c.y() + (s1 + z1[k]);
        const double pz = c.z() + (x2 + (y2 + z2[k]));
        const std::uint8_t s = f.grid_state((px - origin.x()) * inv_h, (py - origin.y()) * inv_h,
                                            (pz - origin.z()) * inv_h);
        unknown += s == kUnknown;
        occupied += s == kOccupied;
      }
      n.unknown += unknown;
      n.occupied += occupied;
      if (stop_at_occupied && occupied > 0) return n;
    }
  }
  return n;
}

CertainRejection FeatureEvaluator::evaluate(const Candidate& cand, GraspCandidate* out,
                                            bool with_analytic) const {
  const AntipodalOptions& s = o_.sampler;
  const HandModel& hand = s.hand;
  const MapField& f = analytic_.field();
  const double W = hand.max_width;
  const double w_hi = W - s.width_margin;
  const Eigen::Vector3d& a = cand.approach;
  Eigen::Vector3d y = cand.closing;
  Eigen::Matrix3d R = grasp_pose(cand.point, a, y).linear();
  Eigen::Vector3d x = R.col(0);
  // table_margin() subtracts the analytic clearance; the certain test is the table itself.
  auto above_table = [&](const Eigen::Vector3d& c) {
    return analytic_.table_margin(c, R) + s.table_clearance;
  };
  if (above_table(cand.point) + 0.5 * W * std::abs(R(2, 1)) < 0.0) return CertainRejection::kTable;
  double lo = 0.0, hi = 0.0;
  if (f.value_inside(cand.point) > 0.0) return CertainRejection::kNoMaterial;
  if (!analytic_.chord_exits(cand.point, y, &lo, &hi)) return CertainRejection::kWidth;
  const double width = lo + hi;
  if (!(width > s.min_width && width < w_hi)) return CertainRejection::kWidth;
  const Eigen::Vector3d c = cand.point + 0.5 * (hi - lo) * y;
  const double half = 0.5 * width;
  const double margin = above_table(c);
  if (margin < 0.0) return CertainRejection::kTable;
  // The palm, the camera and the open fingers at the grasp (voxel states: observed occupied is
  // certain; the fingers' closing sweep may push a neighbour and is a feature).
  // The open fingers standing in occupied space (the first step of the finger paths below) is
  // the same rejection and cheaper: tested first.
  for (int side = -1; side <= 1; side += 2) {
    const Eigen::Vector3d dir = side * y;
    const double t = 0.5 * W;
    if (t > half + s.contact_tolerance && f.fine_state(c + t * dir) == kOccupied)
      return CertainRejection::kOccupied;
  }
  // Complete unless occupied.
  const Counts palm = count_states(palm_, c, R, true);
  if (palm.occupied > 0) return CertainRejection::kOccupied;
  // The hand is symmetric under a half turn about the approach except for the camera on its +x
  // face, and the executor drives the pose as given: the grasp takes the camera side that is
  // clear (then the less unseen one). Every other feature is symmetric under the turn.
  Eigen::Matrix3d R_turned = R;
  R_turned.col(0) = -R.col(0);
  R_turned.col(1) = -R.col(1);
  Counts camera = count_states(camera_, c, R, true);
  const Counts camera_turned = count_states(camera_, c, R_turned, true);
  const bool turn = camera_turned.occupied == 0 &&
                    (camera.occupied > 0 || camera_turned.unknown < camera.unknown);
  if (!turn && camera.occupied > 0) return CertainRejection::kOccupied;
  if (turn) {
    R = R_turned;
    x = -x;
    y = -y;
    camera = camera_turned;
  }
  std::array<Eigen::Vector3d, 2> contacts = {c - half * y, c + half * y};
  // Finger paths from full opening to the contacts.
  int path_total = 0, path_unknown = 0, path_occupied = 0;
  for (int side = -1; side <= 1; side += 2) {
    const Eigen::Vector3d dir = side * y;
    for (double t = 0.5 * W; t > half + s.contact_tolerance; t -= h_) {
      const std::uint8_t st = f.fine_state(c + t * dir);
      ++path_total;
      if (st == kUnknown) ++path_unknown;
      if (st == kOccupied) {
        if (t == 0.5 * W) return CertainRejection::kOccupied;  // the open finger stands in it
        ++path_occupied;
      }
    }
  }
  // Finger bodies over their closing sweep (outer face at full opening to the contact).
  Counts sweep;
  for (int side = -1; side <= 1; side += 2) {
    const double inner = half + s.contact_tolerance;
    const double outer = 0.5 * W + hand.finger_thickness;
    if (outer <= inner) continue;
    const Aabb box(
        Eigen::Vector3d(-hand.finger_half_x, side < 0 ? -outer : inner, hand.finger_base_z),
        Eigen::Vector3d(hand.finger_half_x, side < 0 ? -inner : outer, hand.finger_tip_z));
    sweep.add(count_states(lattice_box(box, o_.feature_spacing_voxels * h_), c, R, false));
  }
  Counts fingers;
  for (const LatticeBox& b : approach_fingers_) fingers.add(count_states(b, c, R, false));
  Counts shell;
  if (groups_ & kBodyShellFeatures)
    for (const LatticeBox& b : body_shell_) shell.add(count_states(b, c, R, false));
  double gap_occupied = kMaxGap, gap_nonfree = kMaxGap;
  if (groups_ & kBodyGapFeatures)
    first_along(gap_columns_body_, 2, 1.0, kMaxGap, c, R, &gap_occupied, &gap_nonfree);
  double finger_occupied = kMaxFingerGap, finger_nonfree = kMaxFingerGap;
  // Inward: -y for the +y finger, +y for the other (their columns' y has the finger's sign).
  if (groups_ & kFingerGapFeatures)
    first_along(gap_columns_fingers_, 1, -1.0, kMaxFingerGap, c, R, &finger_occupied,
                &finger_nonfree);
  // Contact normals and tilts.
  double cos_n[2], tan2[2], grad = 0.0;
  for (int i = 0; i < 2; ++i) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (const auto& [ox, oz] : normal_offsets_)
      g += f.gradient_inside(contacts[i] + ox * x + oz * a);
    const double gn = g.norm();
    grad += 0.5 * gn / static_cast<double>(normal_offsets_.size());
    const Eigen::Vector3d n = gn > 1e-9 ? Eigen::Vector3d(g / gn) : Eigen::Vector3d::Zero();
    cos_n[i] = i == 0 ? -n.dot(y) : n.dot(y);
    tan2[i] = cos_n[i] > 1e-3 ? (1.0 - cos_n[i] * cos_n[i]) / (cos_n[i] * cos_n[i]) : 100.0;
  }
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d d = kProfileStep * h_ * R.col(k == 0 ? 0 : 2);
    double lo_m = 0.0, hi_m = 0.0, lo_p = 0.0, hi_p = 0.0;
    if (!analytic_.chord_exits(c - d, y, &lo_m, &hi_m) ||
        !analytic_.chord_exits(c + d, y, &lo_p, &hi_p))
      continue;
    const double base = 2.0 * kProfileStep * h_;
    const double sl = (lo_m - lo_p) / base, sh = (hi_p - hi_m) / base;
    tan2[0] = std::max(tan2[0], sl * sl);
    tan2[1] = std::max(tan2[1], sh * sh);
  }
  const double mu2 = s.friction_coefficient * s.friction_coefficient;
  const double q_anti =
      std::sqrt(std::max(0.0, 1.0 - tan2[0] / mu2) * std::max(0.0, 1.0 - tan2[1] / mu2));
  const double support[2] = {analytic_.pad_support(contacts[0], x, y, a, 0),
                             analytic_.pad_support(contacts[1], x, y, a, 1)};
  const double observed = analytic_.observed_closing_fraction(c, x, y, a, width);
  const int contacts_observed = (f.observed(contacts[0] + 0.5 * h_ * y) ? 1 : 0) +
                                (f.observed(contacts[1] - 0.5 * h_ * y) ? 1 : 0);
  double depth = 0.0;
  for (double t = h_; t <= 0.1; t += 0.5 * h_) {
    if (f.value_inside(c - t * a) > 0.0) break;
    depth = t;
  }
  const double upper = std::clamp((w_hi - width) / s.width_ramp, 0.0, 1.0);
  const double lower = std::clamp((width - s.min_width) / s.min_width, 0.0, 1.0);
  auto frac = [](int num, int den) { return den > 0 ? static_cast<double>(num) / den : 0.0; };

  out->grasp.pose.linear() = R;
  out->grasp.pose.translation() = c;
  out->grasp.width = width;
  out->grasp.quality = 0.0;
  auto& v = out->features;
  int i = 0;
  v[i++] = clip(width, 0.0, 0.1);
  v[i++] = clip(W - width, 0.0, 0.1);
  v[i++] = clip(a.z(), -1.0, 1.0);
  v[i++] = clip(std::abs(y.z()), 0.0, 1.0);
  v[i++] = clip(c.z() - s.table_height, -0.1, 0.5);
  v[i++] = clip(margin, -0.1, 0.5);
  v[i++] = clip(depth, 0.0, 0.1);
  v[i++] = static_cast<float>(contacts_observed);
  v[i++] = clip(std::min(cos_n[0], cos_n[1]), -1.0, 1.0);
  v[i++] = clip(std::max(cos_n[0], cos_n[1]), -1.0, 1.0);
  v[i++] = clip(std::min(tan2[0], tan2[1]), 0.0, 100.0);
  v[i++] = clip(std::max(tan2[0], tan2[1]), 0.0, 100.0);
  v[i++] = clip(std::min(support[0], support[1]), 0.0, 1.0);
  v[i++] = clip(std::max(support[0], support[1]), 0.0, 1.0);
  v[i++] = clip(observed, 0.0, 1.0);
  v[i++] = clip(frac(path_unknown, path_total), 0.0, 1.0);
  v[i++] = clip(frac(path_occupied, path_total), 0.0, 1.0);
  v[i++] = clip(frac(palm.unknown, palm.total), 0.0, 1.0);
  v[i++] = clip(frac(camera.unknown, camera.total), 0.0, 1.0);
  v[i++] = clip(frac(fingers.unknown, fingers.total), 0.0, 1.0);
  v[i++] = clip(frac(fingers.occupied, fingers.total), 0.0, 1.0);
  v[i++] = clip(frac(sweep.unknown, sweep.total), 0.0, 1.0);
  v[i++] = clip(frac(sweep.occupied, sweep.total), 0.0, 1.0);
  v[i++] = clip(q_anti, 0.0, 1.0);
  v[i++] = clip(std::sqrt(support[0] * support[1]), 0.0, 1.0);
  v[i++] = clip(observed, 0.0, 1.0);
  v[i++] = clip(upper * lower, 0.0, 1.0);
  v[i++] = clip(grad, 0.0, 1000.0);
  // Gravity's torque about the closing line is the weight times the centroid's horizontal
  // distance from that line: |(r x -e_z) . y| for r = centroid - TCP.
  auto arm = [&](const Mass& m) {
    const Eigen::Vector3d r = m.centroid - c;
    return std::abs(r.y() * y.x() - r.x() * y.y());
  };
  // A group the caller does not need is NaN (XGBoost's missing value), not a plausible value.
  const auto put = [&](unsigned group, double value, double lo, double hi) {
    v[i++] = groups_ & group ? clip(value, lo, hi) : std::numeric_limits<float>::quiet_NaN();
  };
  Mass near5, near10;
  if (groups_ & kMassFeatures) {
    near5 = mass_near(c, 0.05);
    near10 = mass_near(c, 0.10);
  }
  put(kMassFeatures, 1000.0 * near5.volume, 0.0, 1.0);
  put(kMassFeatures, near5.volume > 0.0 ? arm(near5) : 0.0, 0.0, 0.1);
  put(kMassFeatures, 1000.0 * near10.volume, 0.0, 8.0);
  put(kMassFeatures, near10.volume > 0.0 ? arm(near10) : 0.0, 0.0, 0.2);
  put(kMassFeatures, near10.volume > 0.0 ? near10.centroid.z() - c.z() : 0.0, -0.2, 0.2);
  put(kBodyGapFeatures, gap_occupied, 0.0, kMaxGap);
  put(kBodyGapFeatures, gap_nonfree, 0.0, kMaxGap);
  put(kBodyShellFeatures, frac(shell.occupied, shell.total), 0.0, 1.0);
  put(kBodyShellFeatures, frac(shell.unknown, shell.total), 0.0, 1.0);
  put(kFingerGapFeatures, finger_occupied, 0.0, kMaxFingerGap);
  put(kFingerGapFeatures, finger_nonfree, 0.0, kMaxFingerGap);
  assert(i == kGraspFeatureCount);

  if (!with_analytic) return CertainRejection::kNone;
  // The analytic verdict of the same closing line, for comparison.
  GraspEvaluation e;
  if (analytic_.score(cand, &e)) {
    e.rejection = analytic_.collide(e.grasp);
    out->analytic_rejection = e.rejection;
    out->analytic_quality = e.rejection == GraspRejection::kNone ? e.grasp.quality : 0.0;
  } else {
    out->analytic_rejection = e.rejection;
    out->analytic_quality = 0.0;
  }
  return CertainRejection::kNone;
}

void FeatureEvaluator::first_along(const std::vector<Eigen::Vector3d>& columns, int axis,
                                   double sign, double reach, const Eigen::Vector3d& c,
                                   const Eigen::Matrix3d& R, double* occupied,
                                   double* nonfree) const {
  const MapField& f = analytic_.field();
  const Eigen::Vector3d& origin = f.origin();
  const double inv_h = f.inv_voxel_size();
  // In steps of half a voxel; per column the states at o + t e (e the grasp-frame axis, signed
  // by the column's own side for the closing axis) from t = 0 to reach, in grid coordinates.
  const double step = 0.5 * h_;
  const int steps = static_cast<int>(std::floor(reach / step + 1e-9));
  for (const Eigen::Vector3d& o : columns) {
    const double dir = axis == 1 ? sign * (o.y() < 0.0 ? -1.0 : 1.0) : sign;
    const Eigen::Vector3d g0 = (c + R * o - origin) * inv_h;
    const Eigen::Vector3d dg = (dir * step * inv_h) * R.col(axis);
    for (int k = 0; k <= steps; ++k) {
      const double t = k * step;
      if (t >= *occupied && t >= *nonfree) break;  // this column cannot lower either
      const Eigen::Vector3d g = g0 + k * dg;
      const std::uint8_t st = f.grid_state(g.x(), g.y(), g.z());
      if (st == kFree) continue;
      *nonfree = std::min(*nonfree, t);
      if (st == kOccupied) {
        *occupied = std::min(*occupied, t);
        break;
      }
    }
  }
}

bool FeatureEvaluator::descent_clear(const Grasp& g) const {
  const AntipodalOptions& s = o_.sampler;
  const Eigen::Matrix3d R = g.pose.linear();
  const Eigen::Vector3d c = g.pose.translation();
  // From the pregrasp straight up in steps of a voxel: the heights of the hand's origin.
  const double top = s.table_height + o_.descent_height;
  std::vector<double> heights;
  for (double dz = 0.0;; dz += h_) {
    heights.push_back(c.z() + dz);
    if (c.z() + dz - s.approach_sweep >= top) break;
  }
  const MapField& f = analytic_.field();
  const Eigen::Vector3d& origin = f.origin();
  const double inv_h = f.inv_voxel_size();
  // Every lattice point rises through one column of voxels (x and y do not change with the
  // height, z grows monotonically), so one prefix count per column settles most points; only
  // points whose z range holds an occupied voxel are stepped through as before.
  const double gz_table = (s.table_height - origin.z()) * inv_h;
  const double bx = c.x() + 0.0, by = c.y() + 0.0;  // as c + (0, 0, dz)
  for (const auto& lattice : descent_)
    for (const Eigen::Vector3d& o : lattice) {
      const Eigen::Vector3d ro = R * o;
      const double gx = ((bx + ro.x()) - origin.x()) * inv_h;
      const double gy = ((by + ro.y()) - origin.y()) * inv_h;
      if (!(gx >= 0 && gy >= 0 && gx < n_ && gy < n_)) continue;  // free at every height
      const double gz_hi = ((heights.back() + ro.z()) - origin.z()) * inv_h;
      const double gz_lo = std::max(((heights.front() + ro.z()) - origin.z()) * inv_h, gz_table);
      if (!(gz_hi >= 0) || !(gz_lo < n_)) continue;
      const int k0 = gz_lo > 0 ? static_cast<int>(gz_lo) : 0;
      const int k1 = gz_hi < n_ ? static_cast<int>(gz_hi) : n_ - 1;
      const int i = static_cast<int>(gx), j = static_cast<int>(gy);
      if (k0 > k1 || !column_occupied(i, j, k0, k1)) continue;
      for (const double z : heights) {
        const double pz = z + ro.z();
        if (pz < s.table_height) continue;  // the table is the certain test's job
        if (f.grid_state(gx, gy, (pz - origin.z()) * inv_h) == kOccupied) return false;
      }
    }
  return true;
}

}  // namespace detail

}  // namespace nbvgrasp::grasp
