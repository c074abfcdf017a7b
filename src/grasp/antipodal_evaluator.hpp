#pragma once

// Internal to the grasp module: one analytic evaluation of closing lines over a map (contacts,
// quality, hand checks).

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "candidate_sampler.hpp"
#include "hand_lattice.hpp"
#include "map_field.hpp"
#include "nbvgrasp/grasp/antipodal_detector.hpp"

namespace nbvgrasp::grasp::detail {

// Spacing (voxels) of the chord width profile.
constexpr double kProfileStep = 2.0;
// Re-centring onto the widest chord under the pads: at most this many moves, each only for a chord
// wider by more than the gain (m).
constexpr int kRecentreIterations = 3;
constexpr double kRecentreGain = 0.0005;

// Chord widths at -s, 0, +s (s = kProfileStep voxels) along the grasp x axis (k = 0) and the
// approach (k = 1); <= 0: no chord.
struct ChordProfile {
  double w[2][3] = {{-1, -1, -1}, {-1, -1, -1}};
  void set(int k, double minus, double centre, double plus) {
    w[k][0] = minus;
    w[k][1] = centre;
    w[k][2] = plus;
  }
  // Offset (in profile spacings) of the parabola's vertex through the three widths; 0 unless
  // concave.
  double vertex(int k) const {
    if (w[k][0] <= 0.0 || w[k][2] <= 0.0) return 0.0;
    const double curvature = w[k][0] + w[k][2] - 2.0 * w[k][1];
    if (curvature > -1e-4) return 0.0;  // flat or saddle
    return std::clamp(0.5 * (w[k][0] - w[k][2]) / curvature, -1.0, 1.0);
  }
};

// One detect()/evaluate() run over a map: the field plus precomputed sample patterns.
class Evaluator {
 public:
  Evaluator(const AntipodalOptions& o, const perception::TsdfVolume& tsdf)
      : o_(o), field_(tsdf, o.table_height), h_(field_.voxel_size()) {
    spacing_ = o_.sample_spacing_voxels * h_;
    step_ = h_;  // crossings are refined linearly between samples
    const HandModel& hand = o_.hand;
    const double W = hand.max_width;
    Aabb palm = hand.palm;
    palm.min.z() -= o_.approach_sweep;
    body_.push_back(box_lattice(palm, spacing_));
    if (hand.include_camera) {
      Aabb cam = hand.camera;
      cam.min.z() -= o_.approach_sweep;
      body_.push_back(box_lattice(cam, spacing_));
    }
    // Open fingers on the way in from the pregrasp (behind their final position).
    if (o_.approach_sweep > 0.0)
      for (int side = -1; side <= 1; side += 2) {
        Aabb f = hand.finger(W, side);
        f.max.z() = f.min.z();
        f.min.z() -= o_.approach_sweep;
        body_.push_back(box_lattice(f, spacing_));
      }
    for (const Aabb& part : hand.parts(W)) {
      Aabb swept = part;
      swept.min.z() -= o_.approach_sweep;
      table_boxes_.push_back(swept);
    }
    // Pad samples (x, z offsets), 3 x 3: over 90% of the pad for support, 60% for the normal.
    for (int i = -1; i <= 1; ++i)
      for (int k = -1; k <= 1; ++k) {
        pad_offsets_.emplace_back(0.9 * i * hand.pad_half_x,
                                  hand.pad_center_z + 0.9 * k * hand.pad_half_z);
        normal_offsets_.emplace_back(0.6 * i * hand.pad_half_x,
                                     hand.pad_center_z + 0.6 * k * hand.pad_half_z);
      }
    cos_max_ = 1.0 / std::sqrt(1.0 + o_.friction_coefficient * o_.friction_coefficient);
  }

  const MapField& field() const { return field_; }

  // Observed fraction of the closing region between the pads of a grasp at `c` (grasp axes x, y
  // = closing, a = approach) of opening `width`.
  double observed_closing_fraction(const Eigen::Vector3d& c, const Eigen::Vector3d& x,
                                   const Eigen::Vector3d& y, const Eigen::Vector3d& a,
                                   double width) const {
    const HandModel& hand = o_.hand;
    const double half = 0.5 * width;
    const int ny = std::max(2, static_cast<int>(std::ceil(width / h_)) + 1);
    int total = 0, seen = 0;
    for (int i = -1; i <= 1; ++i)
      for (int k = -1; k <= 1; ++k)
        for (int j = 0; j < ny; ++j) {
          const double s = -half + width * j / (ny - 1);
          const Eigen::Vector3d p =
              c + s * y + i * hand.pad_half_x * x + (hand.pad_center_z + k * hand.pad_half_z) * a;
          ++total;
          if (field_.observed(p)) ++seen;
        }
    return static_cast<double>(seen) / total;
  }

  // Fraction of the pad samples of the finger at `contact` (side 0: the -y finger, pushing along
  // +y) with material (or hidden interior) within contact_tolerance behind them.
  double pad_support(const Eigen::Vector3d& contact, const Eigen::Vector3d& x,
                     const Eigen::Vector3d& y, const Eigen::Vector3d& a, int side) const {
    const Eigen::Vector3d inward = (side == 0 ? 1.0 : -1.0) * y;
    double supported = 0.0;
    for (const auto& [ox, oz] : pad_offsets_) {
      const double v =
          field_.value_inside(contact + ox * x + oz * a + o_.contact_tolerance * inward);
      if (v <= 0.0) supported += 1.0;
    }
    return supported / static_cast<double>(pad_offsets_.size());
  }

  // Lowest point of the hand (open, swept along the approach) minus the allowed height; < 0
  // collides.
  double table_margin(const Eigen::Vector3d& c, const Eigen::Matrix3d& R) const {
    double lowest = std::numeric_limits<double>::infinity();
    for (const Aabb& b : table_boxes_) lowest = std::min(lowest, box_min_z(b, R));
    return c.z() + lowest - (o_.table_height + o_.table_clearance);
  }

  // Stage 1: contacts, width, friction cone and quality. Fills `e` (pose moved onto the contact
  // line).
  bool score(const Candidate& cand, GraspEvaluation* e, ChordProfile* profile = nullptr) const {
    if (!score_line(cand, e, profile)) return false;
    // The flat pads first touch where the material reaches furthest toward them, which on a curved
    // body need not be on the closing line: a line 1 cm off a standing can's axis meets the surface
    // 1.5 mm inside the point under the pad's edge, so the real contacts are there. The closing
    // line is moved within the pad footprint to the widest chord under the pads (samples 90% of the
    // smaller pad half-size to either side) until no sample is wider by more than kRecentreGain,
    // and the moved line is scored again: the contacts, normals and quality are then those of the
    // grasp the hand would actually make. Only horizontal moves are made (unless the pads lie
    // horizontal): the projective TSDF fattens objects toward the bottom of their sides
    // (docs/GRASPING.md), and a vertical search would follow that artefact down. Flat faces give
    // equal widths and no move. Only lines that pass every check themselves are moved (the others
    // are not output anyway).
    const Eigen::Matrix3d R = e->grasp.pose.linear();
    const Eigen::Vector3d a = R.col(2), y = R.col(1);
    Eigen::Vector3d dirs[2];
    int n_dirs = 0;
    const Eigen::Vector3d horizontal = y.cross(Eigen::Vector3d::UnitZ());
    if (horizontal.norm() > 0.3) {
      dirs[n_dirs++] = horizontal.normalized();
    } else {
      dirs[n_dirs++] = R.col(0);
      dirs[n_dirs++] = a;
    }
    const double reach = 0.9 * std::min(o_.hand.pad_half_x, o_.hand.pad_half_z);
    Eigen::Vector3d p = e->grasp.position();
    double s_plus = 0.5 * e->grasp.width, s_minus = s_plus;
    bool moved = false;
    for (int it = 0; it < kRecentreIterations; ++it) {
      double best = s_plus + s_minus + kRecentreGain;
      Eigen::Vector3d best_p = p;
      for (int d = 0; d < n_dirs; ++d)
        for (double sign : {-1.0, 1.0}) {
          const Eigen::Vector3d q = p + sign * reach * dirs[d];
          double lo = 0.0, hi = 0.0;
          if (!chord_exits(q, y, &lo, &hi) || !(lo + hi > best)) continue;
          best = lo + hi;
          best_p = q;
          s_plus = hi;
          s_minus = lo;
        }
      if (best_p == p) break;
      p = best_p;
      moved = true;
    }
    if (!moved) return true;
    return score_line(Candidate{p, a, y}, e, profile);
  }

  // score() for the given closing line, without moving it onto the widest chord.
  bool score_line(const Candidate& cand, GraspEvaluation* e, ChordProfile* profile) const {
    const HandModel& hand = o_.hand;
    const double W = hand.max_width;
    const double w_hi = W - o_.width_margin;
    const Eigen::Vector3d& a = cand.approach;
    const Eigen::Vector3d& y = cand.closing;
    const Pose pose0 = grasp_pose(cand.point, a, y);
    const Eigen::Matrix3d R = pose0.linear();

    // Even the most favourable shift along the closing line cannot lift the hand off the table.
    if (table_margin(cand.point, R) + 0.5 * W * std::abs(R(2, 1)) < 0.0) {
      e->rejection = GraspRejection::kTable;
      return false;
    }

    if (field_.value_inside(cand.point) > 0.0) {
      e->rejection = GraspRejection::kNoContact;
      return false;
    }
    // Inside-out: where the closing line leaves the material (or the unobserved interior) on both
    // sides.
    double s_plus = 0.0, s_minus = 0.0;
    if (!chord_exits(cand.point, y, &s_minus, &s_plus)) {
      e->rejection = GraspRejection::kWidth;
      return false;
    }
    if (!contact_checks(pose0, cand.point, s_minus, s_plus, e)) return false;
    const double width = e->grasp.width;
    const Eigen::Vector3d c = e->grasp.position();
    // Contact normals: the mean gradient over the pad footprint on the contact plane (the pad
    // touches a patch, and a point gradient of a 7.5 mm grid is noisy near edges).
    const Eigen::Vector3d x = R.col(0);
    double tan2_normal[2];
    for (int i = 0; i < 2; ++i) {
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      for (const auto& [ox, oz] : normal_offsets_)
        g += field_.gradient_inside(e->contacts[i] + ox * x + oz * a);
      const double gn = g.norm();
      if (!(gn > 1e-9)) {
        e->rejection = GraspRejection::kNoContact;
        return false;
      }
      e->normals[i] = g / gn;
      // The -y finger pushes along +y, the +y finger along -y; each force must lie in the cone
      // around the inward normal.
      const double cos_t = i == 0 ? -e->normals[i].dot(y) : e->normals[i].dot(y);
      if (!(cos_t > cos_max_)) {
        e->rejection = GraspRejection::kFriction;
        return false;
      }
      tan2_normal[i] = (1.0 - cos_t * cos_t) / (cos_t * cos_t);
    }
    // Surface slopes from the zero set: contact i lies at y-offset y_i(u) along the closing line;
    // moving the closing line by u along the grasp x axis (k = 0) or the approach (k = 1) traces
    // the surface y = y_i(x, z) near the contact, whose normal tilts from the closing line by
    // tan^2(theta_i) = (dy_i/dx)^2 + (dy_i/dz)^2 (per contact, so a face turned against the closing
    // line counts even where the width does not change). The TSDF gradient alone is not enough: a
    // projective TSDF's gradient leans toward the viewing rays, so on a can seen from above it
    // renders contacts tilted by 35 deg as 12-18 deg, while the zero crossings are accurate. Chords
    // two voxels to either side give central differences; where one of them leaves the object (near
    // a rim) that direction is skipped: one-sided differences over shorter steps measure the map's
    // rounding of edges rather than the surface. The larger of the gradient and zero-set tilts
    // enters the cone.
    double tan2_slope[2] = {0.0, 0.0};
    if (profile) *profile = ChordProfile();
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector3d d = kProfileStep * h_ * R.col(k == 0 ? 0 : 2);
      double lo_m = 0.0, hi_m = 0.0, lo_p = 0.0, hi_p = 0.0;
      const bool minus = chord_exits(c - d, y, &lo_m, &hi_m);
      const bool plus = chord_exits(c + d, y, &lo_p, &hi_p);
      if (profile) profile->set(k, minus ? lo_m + hi_m : -1.0, width, plus ? lo_p + hi_p : -1.0);
      if (!minus || !plus) continue;
      const double base = 2.0 * kProfileStep * h_;
      const double slope_lo = (lo_m - lo_p) / base;  // contact -y at y = -lo
      const double slope_hi = (hi_p - hi_m) / base;  // contact +y at y = +hi
      tan2_slope[0] += slope_lo * slope_lo;
      tan2_slope[1] += slope_hi * slope_hi;
    }
    double q_side[2];
    const double mu2 = o_.friction_coefficient * o_.friction_coefficient;
    for (int i = 0; i < 2; ++i) {
      const double tan2 = std::max(tan2_normal[i], tan2_slope[i]);
      if (!(tan2 < mu2)) {
        e->rejection = GraspRejection::kFriction;
        return false;
      }
      q_side[i] = 1.0 - tan2 / mu2;
    }
    e->terms.antipodal = std::sqrt(q_side[0] * q_side[1]);
    if (!(e->terms.antipodal > 0.0)) {
      e->rejection = GraspRejection::kFriction;
      return false;
    }
    // Pad support: material (or hidden interior) within contact_tolerance behind each pad sample.
    const double supported[2] = {pad_support(e->contacts[0], x, y, a, 0),
                                 pad_support(e->contacts[1], x, y, a, 1)};
    e->terms.support = std::sqrt(supported[0] * supported[1]);
    if (!(e->terms.support > 0.0)) {
      e->rejection = GraspRejection::kNoContact;
      return false;
    }
    e->terms.observed = observed_closing_fraction(c, x, y, a, width);
    // Width margin.
    {
      const double upper = std::clamp((w_hi - width) / o_.width_ramp, 0.0, 1.0);
      const double lower =
          o_.min_width > 0.0 ? std::clamp((width - o_.min_width) / o_.min_width, 0.0, 1.0) : 1.0;
      e->terms.width = upper * lower;
    }
    const QualityTerms& t = e->terms;
    if (!(t.width > 0.0 && t.observed > 0.0)) {
      e->rejection = GraspRejection::kWidth;
      return false;
    }
    e->grasp.quality = std::exp(
        o_.weight_antipodal * std::log(t.antipodal) + o_.weight_support * std::log(t.support) +
        o_.weight_width * std::log(t.width) + o_.weight_observed * std::log(t.observed));
    e->rejection = GraspRejection::kNone;
    return true;
  }

  // The contacts of the chord through `p` (exits s_minus along -y, s_plus along +y) and the checks
  // that need no normals: width, observed contacts, table, closing path. Fills e's pose (pose0's
  // frame moved to the chord's midpoint), width and contacts.
  bool contact_checks(const Pose& pose0, const Eigen::Vector3d& p, double s_minus, double s_plus,
                      GraspEvaluation* e) const {
    const double W = o_.hand.max_width;
    const double w_hi = W - o_.width_margin;
    const Eigen::Matrix3d R = pose0.linear();
    const Eigen::Vector3d y = R.col(1);
    const double half = 0.5 * (s_plus + s_minus);
    const double width = 2.0 * half;
    const Eigen::Vector3d c = p + 0.5 * (s_plus - s_minus) * y;
    e->grasp.pose = pose0;  // same frame, moved onto the contact line
    e->grasp.pose.translation() = c;
    e->grasp.width = width;
    e->contacts = {c - half * y, c + half * y};
    if (!(width > o_.min_width && width < w_hi)) {
      e->rejection = GraspRejection::kWidth;
      return false;
    }
    // The contacts must be observed surfaces, not the boundary between free and unobserved space (a
    // shadow): the material just behind each contact has been seen.
    if (!field_.observed(e->contacts[0] + 0.5 * h_ * y) ||
        !field_.observed(e->contacts[1] - 0.5 * h_ * y)) {
      e->rejection = GraspRejection::kUnobserved;
      return false;
    }
    if (table_margin(c, R) < 0.0) {
      e->rejection = GraspRejection::kTable;
      return false;
    }
    // Outside-in along the pad centre line: each finger, from full opening, must travel through
    // observed free space and meet nothing before the contact.
    for (int side = -1; side <= 1; side += 2) {
      const Eigen::Vector3d dir = side * y;  // from the centre toward this finger
      for (double s = 0.5 * W; s > half + o_.contact_tolerance; s -= step_) {
        const std::uint8_t st = field_.fine_state(c + s * dir);
        if (st == kUnknown) {
          e->rejection = GraspRejection::kUnobserved;
          return false;
        }
        if (st == kOccupied) {
          e->rejection = s == 0.5 * W ? GraspRejection::kCollision : GraspRejection::kGap;
          return false;
        }
      }
    }
    return true;
  }

  // Exits of the material (or hidden interior) along the line through `p` in directions +y (*hi)
  // and -y (*lo, both >= 0); false when p is not inside material or the chord is not closed within
  // the stroke.
  bool chord_exits(const Eigen::Vector3d& p, const Eigen::Vector3d& y, double* lo,
                   double* hi) const {
    const double v0 = field_.value_inside(p);
    if (v0 > 0.0) return false;
    const double w_hi = o_.hand.max_width - o_.width_margin;
    if (exit_along(p, y, v0, w_hi, hi) != 1) return false;
    return exit_along(p, -y, v0, w_hi - *hi, lo) == 1;
  }

  // Stage 2: the hand against the map at the re-centred pose.
  GraspRejection collide(const Grasp& g) const {
    const HandModel& hand = o_.hand;
    const double W = hand.max_width;
    const Eigen::Matrix3d R = g.pose.linear();
    const Eigen::Vector3d c = g.pose.translation();
    const double half = 0.5 * g.width;
    const double z_min = o_.table_height + o_.table_clearance;
    if (table_margin(c, R) < 0.0) return GraspRejection::kTable;

    auto verdict = [&](std::uint8_t s) {
      return s == kUnknown ? GraspRejection::kUnobserved : GraspRejection::kCollision;
    };
    // Fingers closing from full opening to within contact_tolerance of the contacts: the precise
    // interpolant test within one voxel of the contact plane, the voxel test beyond (a point a
    // voxel away from the surface lies in a voxel whose centre is on the free side).
    const double precise_until = half + o_.contact_tolerance + h_;
    for (int side = -1; side <= 1; side += 2) {
      const double inner = half + o_.contact_tolerance;
      const double outer = 0.5 * W + hand.finger_thickness;
      if (outer <= inner) continue;
      Aabb sweep(
          Eigen::Vector3d(-hand.finger_half_x, side < 0 ? -outer : inner, hand.finger_base_z),
          Eigen::Vector3d(hand.finger_half_x, side < 0 ? -inner : outer, hand.finger_tip_z));
      GraspRejection result = GraspRejection::kNone;
      for_each_lattice_point(sweep, spacing_, [&](const Eigen::Vector3d& o) {
        const Eigen::Vector3d p = c + R * o;
        if (p.z() < z_min) {
          result = GraspRejection::kTable;
          return false;
        }
        const std::uint8_t s =
            std::abs(o.y()) < precise_until ? field_.fine_state(p) : field_.state(p);
        if (s != kFree) {
          result = verdict(s);
          return false;
        }
        return true;
      });
      if (result != GraspRejection::kNone) return result;
    }
    // Palm, camera and the open fingers swept back to the pregrasp (voxel test, conservative by <=
    // h/2).
    for (const auto& lattice : body_)
      for (const Eigen::Vector3d& o : lattice) {
        const Eigen::Vector3d p = c + R * o;
        if (p.z() < z_min) return GraspRejection::kTable;
        const std::uint8_t s = field_.state(p);
        if (s != kFree) return verdict(s);
      }
    return GraspRejection::kNone;
  }

 private:
  // Marches from `o` (value v0 <= 0) along `dir` until value_inside() turns positive. 1: found (*s
  // = crossing distance); 0: not within max_s.
  int exit_along(const Eigen::Vector3d& o, const Eigen::Vector3d& dir, double v0, double max_s,
                 double* s_out) const {
    double prev_s = 0.0, prev_v = v0;
    for (double s = step_; s <= max_s + step_; s += step_) {
      const double v = field_.value_inside(o + s * dir);
      if (v > 0.0) {
        const double t = -prev_v / (v - prev_v);
        *s_out = prev_s + t * (s - prev_s);
        return *s_out <= max_s ? 1 : 0;
      }
      prev_s = s;
      prev_v = v;
    }
    return 0;
  }

  const AntipodalOptions& o_;
  MapField field_;
  double h_;
  double spacing_ = 0.0;
  double step_ = 0.0;
  double cos_max_ = 0.0;
  std::vector<std::vector<Eigen::Vector3d>> body_;
  std::vector<Aabb> table_boxes_;
  std::vector<std::pair<double, double>> pad_offsets_;
  std::vector<std::pair<double, double>> normal_offsets_;
};

}  // namespace nbvgrasp::grasp::detail
