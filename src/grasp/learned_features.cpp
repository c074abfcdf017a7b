#include "learned_features.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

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
}

namespace detail {

namespace {

float clip(double v, double lo, double hi) { return static_cast<float>(std::clamp(v, lo, hi)); }

}  // namespace

FeatureEvaluator::FeatureEvaluator(const LearnedDetectorOptions& options,
                                   const perception::TsdfVolume& tsdf)
    : o_(options), analytic_(options.sampler, tsdf), h_(tsdf.grid().voxel_size()) {
  const AntipodalOptions& s = o_.sampler;
  const HandModel& hand = s.hand;
  const double spacing = o_.feature_spacing_voxels * h_;
  const double W = hand.max_width;
  Aabb palm = hand.palm;
  palm.min.z() -= s.approach_sweep;
  palm_ = box_lattice(palm, spacing);
  if (hand.include_camera) {
    Aabb cam = hand.camera;
    cam.min.z() -= s.approach_sweep;
    camera_ = box_lattice(cam, spacing);
  }
  for (int side = -1; side <= 1; side += 2) {
    Aabb f = hand.finger(W, side);
    f.max.z() = f.min.z();
    f.min.z() -= s.approach_sweep;
    for (const auto& p : box_lattice(f, spacing)) approach_fingers_.push_back(p);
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
}

FeatureEvaluator::Counts FeatureEvaluator::count_states(const std::vector<Eigen::Vector3d>& lattice,
                                                        const Eigen::Vector3d& c,
                                                        const Eigen::Matrix3d& R) const {
  Counts n;
  const MapField& f = analytic_.field();
  for (const Eigen::Vector3d& o : lattice) {
    const std::uint8_t s = f.state(c + R * o);
    ++n.total;
    if (s == kUnknown) ++n.unknown;
    if (s == kOccupied) ++n.occupied;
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
  const Counts palm = count_states(palm_, c, R);
  if (palm.occupied > 0) return CertainRejection::kOccupied;
  // The hand is symmetric under a half turn about the approach except for the camera on its +x
  // face, and the executor drives the pose as given: the grasp takes the camera side that is
  // clear (then the less unseen one). Every other feature is symmetric under the turn.
  Eigen::Matrix3d R_turned = R;
  R_turned.col(0) = -R.col(0);
  R_turned.col(1) = -R.col(1);
  Counts camera = count_states(camera_, c, R);
  const Counts camera_turned = count_states(camera_, c, R_turned);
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
    const Counts k = count_states(box_lattice(box, o_.feature_spacing_voxels * h_), c, R);
    sweep.total += k.total;
    sweep.unknown += k.unknown;
    sweep.occupied += k.occupied;
  }
  const Counts fingers = count_states(approach_fingers_, c, R);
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

bool FeatureEvaluator::descent_clear(const Grasp& g) const {
  const AntipodalOptions& s = o_.sampler;
  const Eigen::Matrix3d R = g.pose.linear();
  const Eigen::Vector3d c = g.pose.translation();
  // From the pregrasp straight up in steps of a voxel.
  const double top = s.table_height + o_.descent_height;
  const MapField& f = analytic_.field();
  for (double dz = 0.0;; dz += h_) {
    const Eigen::Vector3d base = c + Eigen::Vector3d(0, 0, dz);
    for (const auto& lattice : descent_)
      for (const Eigen::Vector3d& o : lattice) {
        const Eigen::Vector3d p = base + R * o;
        if (p.z() < s.table_height) continue;  // the table is the certain test's job
        if (f.state(p) == kOccupied) return false;
      }
    if (c.z() + dz - s.approach_sweep >= top) break;
  }
  return true;
}

}  // namespace detail

}  // namespace nbvgrasp::grasp
