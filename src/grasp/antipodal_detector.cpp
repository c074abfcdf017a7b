#include "nbvgrasp/grasp/antipodal_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {

std::string to_string(GraspRejection rejection) {
  switch (rejection) {
    case GraspRejection::kNone:
      return "accepted";
    case GraspRejection::kNoContact:
      return "no-contact";
    case GraspRejection::kWidth:
      return "width";
    case GraspRejection::kFriction:
      return "friction";
    case GraspRejection::kGap:
      return "gap";
    case GraspRejection::kUnobserved:
      return "unobserved";
    case GraspRejection::kCollision:
      return "collision";
    case GraspRejection::kTable:
      return "table";
  }
  return "unknown";
}

std::vector<std::pair<std::string, std::size_t>> AntipodalDetector::diagnostics() const {
  std::vector<std::pair<std::string, std::size_t>> out;
  for (std::size_t k = 1; k < stats_.outcomes.size(); ++k)
    if (stats_.outcomes[k] > 0)
      out.emplace_back(to_string(static_cast<GraspRejection>(k)), stats_.outcomes[k]);
  return out;
}

void AntipodalOptions::validate() const {
  auto fail = [](const std::string& field, double value, const std::string& expected) {
    throw ConfigError("antipodal detector: " + field + " = " + std::to_string(value) +
                      ", expected " + expected);
  };
  auto finite = [](double v) { return std::isfinite(v); };
  if (!(finite(friction_coefficient) && friction_coefficient > 0.0))
    fail("friction_coefficient (grasp.friction_coefficient)", friction_coefficient, "> 0");
  if (!(hand.max_width > 0.0 && finite(hand.max_width)))
    fail("hand.max_width", hand.max_width, "> 0");
  if (!(hand.finger_tip_z > hand.finger_base_z))
    fail("hand.finger_tip_z", hand.finger_tip_z, "> finger_base_z");
  if (surface_block < 1) fail("surface_block", surface_block, ">= 1");
  if (yaw_count < 1) fail("yaw_count", yaw_count, ">= 1");
  if (!approach_against_normal && !approach_top_down)
    throw ConfigError(
        "antipodal detector: at least one of approach_against_normal, approach_top_down is needed");
  for (double d : depths)
    if (!(finite(d) && d >= 0.0 && d <= hand.finger_depth))
      fail("depths[]", d, "in [0, hand.finger_depth]");
  if (!(min_width >= 0.0 && finite(min_width))) fail("min_width", min_width, ">= 0");
  if (!(width_margin >= 0.0 && hand.max_width - width_margin > min_width))
    fail("width_margin", width_margin, ">= 0 and max_width - width_margin > min_width");
  if (!(approach_sweep >= 0.0 && finite(approach_sweep)))
    fail("approach_sweep", approach_sweep, ">= 0");
  if (!(contact_tolerance >= 0.0 && finite(contact_tolerance)))
    fail("contact_tolerance", contact_tolerance, ">= 0");
  if (!(sample_spacing_voxels > 0.0 && sample_spacing_voxels <= 2.0))
    fail("sample_spacing_voxels", sample_spacing_voxels, "in (0, 2]");
  if (!(table_clearance >= 0.0 && finite(table_clearance)))
    fail("table_clearance", table_clearance, ">= 0");
  if (!finite(table_height)) fail("table_height", table_height, "finite");
  if (!(width_ramp > 0.0 && finite(width_ramp))) fail("width_ramp", width_ramp, "> 0");
  if (!(nms_radius_voxels >= 0.0 && finite(nms_radius_voxels)))
    fail("nms_radius_voxels", nms_radius_voxels, ">= 0");
  const double weights[] = {weight_antipodal, weight_support, weight_width, weight_observed};
  double sum = 0.0;
  for (double w : weights) {
    if (!(w >= 0.0 && finite(w))) fail("quality weights", w, ">= 0");
    sum += w;
  }
  if (std::abs(sum - 1.0) > 1e-6) fail("sum of the quality weights", sum, "1");
}

namespace {

constexpr std::uint8_t kFree = 0;
constexpr std::uint8_t kOccupied = 1;
constexpr std::uint8_t kUnknown = 2;

// The TSDF as the detector reads it. Values are re-truncated to +-(voxel / truncation), i.e. to one
// voxel of distance: a true distance field cannot change by more than that between neighbouring
// centres, and the clamp removes the bias of projective "+1 (far in front)" values that views
// grazing a wall average into the voxels next to it, which would otherwise pull zero crossings a
// voxel into the object. The zero set of accurate values is unchanged. Unobserved voxels are NaN,
// so one check after interpolation suffices.
class MapField {
 public:
  MapField(const perception::TsdfVolume& tsdf, double table_height)
      : grid_(tsdf.grid()),
        n_(grid_.resolution()),
        h_(grid_.voxel_size()),
        inv_h_(1.0 / grid_.voxel_size()),
        origin_(grid_.origin()),
        clamp_(static_cast<float>(std::min(1.0, grid_.voxel_size() / tsdf.truncation()))),
        table_height_(table_height) {
    const std::size_t count = grid_.voxel_count();
    values_.resize(count);
    inside_.resize(count);
    state_.resize(count);
    const auto& v = tsdf.values();
    const auto& w = tsdf.weights();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (std::size_t i = 0; i < count; ++i) {
      const int k = static_cast<int>(i % n_);
      const double zc = origin_.z() + (k + 0.5) * h_;
      if (w[i] > 0.0f) {
        values_[i] = std::clamp(v[i], -clamp_, clamp_);
        state_[i] = v[i] > 0.0f ? kFree : kOccupied;
      } else {
        values_[i] = nan;
        state_[i] = kUnknown;
      }
      if (zc < table_height_) state_[i] = kOccupied;
      inside_[i] = std::isnan(values_[i]) ? -clamp_ : values_[i];
    }
  }

  const GridSpec& grid() const { return grid_; }
  double voxel_size() const { return h_; }

  // Trilinear interpolation between voxel centres (clamped to the outermost centres inside the
  // grid). NaN when a corner is unobserved. Outside the grid: +clamp (free; the table is the
  // caller's test).
  double value(const Eigen::Vector3d& p) const { return interpolate(values_, p); }
  // As value(), with unobserved voxels read as material (-clamp): the hidden interior behind
  // observed surfaces. Used where the fingers do not go (inside the object) and for contact
  // normals.
  double value_inside(const Eigen::Vector3d& p) const { return interpolate(inside_, p); }
  Eigen::Vector3d gradient_inside(const Eigen::Vector3d& p) const { return gradient(inside_, p); }

  double interpolate(const std::vector<float>& field, const Eigen::Vector3d& p) const {
    int base[3];
    double f[3];
    if (!cell(p, base, f)) return clamp_;
    const std::size_t nn = static_cast<std::size_t>(n_);
    const std::size_t i0 = (static_cast<std::size_t>(base[0]) * nn + base[1]) * nn + base[2];
    const float* c = field.data();
    const std::size_t dx = nn * nn, dy = nn;
    const double c00 = c[i0] * (1 - f[2]) + c[i0 + 1] * f[2];
    const double c01 = c[i0 + dy] * (1 - f[2]) + c[i0 + dy + 1] * f[2];
    const double c10 = c[i0 + dx] * (1 - f[2]) + c[i0 + dx + 1] * f[2];
    const double c11 = c[i0 + dx + dy] * (1 - f[2]) + c[i0 + dx + dy + 1] * f[2];
    const double c0 = c00 * (1 - f[1]) + c01 * f[1];
    const double c1 = c10 * (1 - f[1]) + c11 * f[1];
    return c0 * (1 - f[0]) + c1 * f[0];
  }

  // Gradient of the trilinear interpolant of `field` (per metre); zero outside the grid.
  Eigen::Vector3d gradient(const std::vector<float>& field, const Eigen::Vector3d& p) const {
    int base[3];
    double f[3];
    if (!cell(p, base, f)) return Eigen::Vector3d::Zero();
    double c[2][2][2];
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        for (int d = 0; d < 2; ++d) c[a][b][d] = field[lin(base[0] + a, base[1] + b, base[2] + d)];
    auto w = [](int bit, double t) { return bit ? t : 1.0 - t; };
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int b = 0; b < 2; ++b)
      for (int d = 0; d < 2; ++d) g.x() += (c[1][b][d] - c[0][b][d]) * w(b, f[1]) * w(d, f[2]);
    for (int a = 0; a < 2; ++a)
      for (int d = 0; d < 2; ++d) g.y() += (c[a][1][d] - c[a][0][d]) * w(a, f[0]) * w(d, f[2]);
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) g.z() += (c[a][b][1] - c[a][b][0]) * w(a, f[0]) * w(b, f[1]);
    return g * inv_h_;
  }

  // State of the voxel containing p; outside the grid: free (the table is the caller's test).
  std::uint8_t state(const Eigen::Vector3d& p) const {
    const double gx = (p.x() - origin_.x()) * inv_h_;
    const double gy = (p.y() - origin_.y()) * inv_h_;
    const double gz = (p.z() - origin_.z()) * inv_h_;
    if (!(gx >= 0 && gy >= 0 && gz >= 0 && gx < n_ && gy < n_ && gz < n_)) return kFree;
    return state_[lin(static_cast<int>(gx), static_cast<int>(gy), static_cast<int>(gz))];
  }

  bool observed(const Eigen::Vector3d& p) const {
    const double gx = (p.x() - origin_.x()) * inv_h_;
    const double gy = (p.y() - origin_.y()) * inv_h_;
    const double gz = (p.z() - origin_.z()) * inv_h_;
    if (!(gx >= 0 && gy >= 0 && gz >= 0 && gx < n_ && gy < n_ && gz < n_)) return false;
    return !std::isnan(
        values_[lin(static_cast<int>(gx), static_cast<int>(gy), static_cast<int>(gz))]);
  }

  // Precise occupancy for hand parts near surfaces: the sign of the interpolant where it is
  // defined, the containing voxel's state elsewhere.
  std::uint8_t fine_state(const Eigen::Vector3d& p) const {
    const double v = value(p);
    if (!std::isnan(v)) return v > 0.0 ? kFree : kOccupied;
    return state(p);
  }

  float raw(int i, int j, int k) const { return values_[lin(i, j, k)]; }
  int resolution() const { return n_; }

 private:
  std::size_t lin(int i, int j, int k) const {
    return (static_cast<std::size_t>(i) * n_ + j) * n_ + k;
  }
  bool cell(const Eigen::Vector3d& p, int* base, double* f) const {
    const double gx = (p.x() - origin_.x()) * inv_h_, gy = (p.y() - origin_.y()) * inv_h_,
                 gz = (p.z() - origin_.z()) * inv_h_;
    const double hi = n_;
    if (!(gx >= 0.0 && gy >= 0.0 && gz >= 0.0 && gx <= hi && gy <= hi && gz <= hi))
      return false;  // or NaN
    const double top = n_ - 1;
    const double g[3] = {std::min(std::max(gx - 0.5, 0.0), top),
                         std::min(std::max(gy - 0.5, 0.0), top),
                         std::min(std::max(gz - 0.5, 0.0), top)};
    for (int a = 0; a < 3; ++a) {
      const int i = std::min(static_cast<int>(g[a]), n_ - 2);
      base[a] = i;
      f[a] = g[a] - i;
    }
    return true;
  }

  GridSpec grid_;
  int n_;
  double h_;
  double inv_h_;
  Eigen::Vector3d origin_;
  float clamp_;
  double table_height_;
  std::vector<float> values_;
  std::vector<float> inside_;
  std::vector<std::uint8_t> state_;
};

// Lattice of points covering a grasp-frame box with spacing <= `spacing` per axis, corners
// included. Ordered from the box's highest z (nearest the TCP for hand parts behind it) to its
// lowest, so that collisions near the grasp are found first. visit(point) returns false to stop
// early.
template <class Visit>
void for_each_lattice_point(const Aabb& box, double spacing, Visit&& visit) {
  if (box.empty()) return;
  int n[3];
  const Eigen::Vector3d ext = box.extents();
  for (int a = 0; a < 3; ++a)
    n[a] = std::max(2, static_cast<int>(std::ceil(ext[a] / spacing - 1e-9)) + 1);
  const Eigen::Vector3d d(ext.x() / (n[0] - 1), ext.y() / (n[1] - 1), ext.z() / (n[2] - 1));
  for (int k = n[2] - 1; k >= 0; --k)
    for (int i = 0; i < n[0]; ++i)
      for (int j = 0; j < n[1]; ++j)
        if (!visit(Eigen::Vector3d(box.min.x() + d.x() * i, box.min.y() + d.y() * j,
                                   box.min.z() + d.z() * k)))
          return;
}

std::vector<Eigen::Vector3d> box_lattice(const Aabb& box, double spacing) {
  std::vector<Eigen::Vector3d> pts;
  for_each_lattice_point(box, spacing, [&](const Eigen::Vector3d& p) {
    pts.push_back(p);
    return true;
  });
  return pts;
}

// Lowest world z of a grasp-frame box under rotation R (translation excluded).
double box_min_z(const Aabb& box, const Eigen::Matrix3d& R) {
  double z = 0.0;
  for (int a = 0; a < 3; ++a) z += std::min(R(2, a) * box.min[a], R(2, a) * box.max[a]);
  return z;
}

struct Candidate {
  Eigen::Vector3d point;     // on the closing line, expected inside material
  Eigen::Vector3d approach;  // unit
  Eigen::Vector3d closing;   // unit, orthogonal to approach
};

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
    const double half = 0.5 * width;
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
    double supported[2] = {0.0, 0.0};
    for (int i = 0; i < 2; ++i) {
      const Eigen::Vector3d inward = (i == 0 ? 1.0 : -1.0) * y;
      for (const auto& [ox, oz] : pad_offsets_) {
        const double v =
            field_.value_inside(e->contacts[i] + ox * x + oz * a + o_.contact_tolerance * inward);
        if (v <= 0.0) supported[i] += 1.0;
      }
      supported[i] /= static_cast<double>(pad_offsets_.size());
    }
    e->terms.support = std::sqrt(supported[0] * supported[1]);
    if (!(e->terms.support > 0.0)) {
      e->rejection = GraspRejection::kNoContact;
      return false;
    }
    // Observed fraction of the closing region between the pads.
    {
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
      e->terms.observed = static_cast<double>(seen) / total;
    }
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

struct SurfacePoint {
  Eigen::Vector3d p;
  Eigen::Vector3d n;
};

// Zero crossings of the field along grid lines between observed neighbouring centres, at most one
// per block of b^3 voxels (the first in C order), with the normalised gradient as the outward
// normal.
std::vector<SurfacePoint> surface_points(const MapField& f, int b, double min_z) {
  std::vector<SurfacePoint> out;
  const int n = f.resolution();
  const GridSpec& grid = f.grid();
  const double h = grid.voxel_size();
  for (int bx = 0; bx < n; bx += b)
    for (int by = 0; by < n; by += b)
      for (int bz = 0; bz < n; bz += b) {
        bool found = false;
        for (int i = bx; i < std::min(n, bx + b) && !found; ++i)
          for (int j = by; j < std::min(n, by + b) && !found; ++j)
            for (int k = bz; k < std::min(n, bz + b) && !found; ++k) {
              const float v0 = f.raw(i, j, k);
              if (std::isnan(v0)) continue;
              const Eigen::Vector3d c0 = grid.voxel_center(VoxelIndex(i, j, k));
              for (int a = 0; a < 3 && !found; ++a) {
                VoxelIndex nb(i, j, k);
                nb[a] += 1;
                if (nb[a] >= n) continue;
                const float v1 = f.raw(nb.x(), nb.y(), nb.z());
                if (std::isnan(v1) || (v0 > 0.0f) == (v1 > 0.0f)) continue;
                Eigen::Vector3d p = c0;
                p[a] += h * (static_cast<double>(v0) / (static_cast<double>(v0) - v1));
                if (p.z() < min_z) continue;
                const Eigen::Vector3d g = f.gradient_inside(p);
                const double gn = g.norm();
                if (!(gn > 1e-9)) continue;
                out.push_back({p, g / gn});
                found = true;
              }
            }
      }
  return out;
}

// Unit vectors u, v spanning the plane orthogonal to unit `a`, chosen deterministically.
void plane_basis(const Eigen::Vector3d& a, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d ref =
      std::abs(a.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  *u = (ref - ref.dot(a) * a).normalized();
  *v = a.cross(*u);
}

// Calls visit(candidate) for every closing line of every surface point (docs/GRASPING.md,
// "Candidates").
template <class Visit>
void generate(const AntipodalOptions& o, const std::vector<SurfacePoint>& points, double h,
              Visit&& visit) {
  std::vector<std::pair<double, double>> yaws;  // (cos, sin) of the uniform yaws
  for (int k = 0; k < o.yaw_count; ++k)
    yaws.emplace_back(std::cos(M_PI * k / o.yaw_count), std::sin(M_PI * k / o.yaw_count));
  const double cos_facing = std::cos(M_PI / 4);
  const double cos_duplicate = std::cos(deg_to_rad(10.0));
  for (const SurfacePoint& sp : points) {
    if (sp.n.z() < -0.5) continue;  // faces looking down cannot be approached from above
    Eigen::Vector3d approaches[2];
    int na = 0;
    if (o.approach_against_normal && -sp.n.z() <= o.max_approach_up) approaches[na++] = -sp.n;
    if (o.approach_top_down) {
      const Eigen::Vector3d down(0, 0, -1);
      if (na == 0 || approaches[0].dot(down) < cos_duplicate) approaches[na++] = down;
    }
    for (int ia = 0; ia < na; ++ia) {
      const Eigen::Vector3d& a = approaches[ia];
      Eigen::Vector3d u, v;
      plane_basis(a, &u, &v);
      if (a.dot(-sp.n) >= cos_facing) {
        // The approach faces the surface: push the TCP below it, closing lines at uniform yaws.
        for (double d : o.depths)
          for (const auto& [cs, sn] : yaws) visit(Candidate{sp.p + d * a, a, cs * u + sn * v});
      } else {
        // The approach runs along the surface: close along the normal through the surface point.
        const Eigen::Vector3d nt = sp.n - sp.n.dot(a) * a;
        if (nt.norm() < 1e-6) continue;
        const double psi0 = std::atan2(nt.dot(v), nt.dot(u));
        for (double off : o.tangent_yaw_offsets_deg) {
          const double psi = psi0 + deg_to_rad(off);
          visit(Candidate{sp.p - 0.5 * h * sp.n, a, std::cos(psi) * u + std::sin(psi) * v});
        }
      }
    }
  }
}

// Canonical closing direction: the fingers are symmetric, so y and -y describe the same grasp; keep
// the one whose first non-negligible component (world x, then y, then z) is positive.
Eigen::Vector3d canonical_closing(const Eigen::Vector3d& y) {
  for (int a = 0; a < 3; ++a)
    if (std::abs(y[a]) > 1e-6) return y[a] > 0 ? y : Eigen::Vector3d(-y);
  return y;
}

}  // namespace

AntipodalDetector::AntipodalDetector(const AntipodalOptions& options) : options_(options) {
  options_.validate();
}

AntipodalDetector::AntipodalDetector(const GraspConfig& config) : options_() {
  options_.friction_coefficient = config.friction_coefficient;
  options_.validate();
}

GraspEvaluation AntipodalDetector::evaluate(const perception::TsdfVolume& tsdf,
                                            const Pose& T_world_grasp) const {
  if (!is_valid_pose(T_world_grasp, 1e-6))
    throw InputError("antipodal evaluate: T_world_grasp is not a rigid transform");
  Evaluator ev(options_, tsdf);
  GraspEvaluation e;
  const Candidate cand{T_world_grasp.translation(), T_world_grasp.linear().col(2),
                       T_world_grasp.linear().col(1)};
  if (!ev.score(cand, &e)) return e;
  e.rejection = ev.collide(e.grasp);
  return e;
}

std::vector<Grasp> AntipodalDetector::detect(const perception::TsdfVolume& tsdf) {
  stats_ = Stats();
  Evaluator ev(options_, tsdf);
  const double h = tsdf.grid().voxel_size();
  const auto points = surface_points(ev.field(), options_.surface_block,
                                     options_.table_height + options_.min_surface_height);
  stats_.surface_points = points.size();
  std::vector<Grasp> scored;
  generate(options_, points, h, [&](Candidate cand) {
    ++stats_.candidates;
    cand.closing = canonical_closing(cand.closing);
    GraspEvaluation e;
    ChordProfile profile;
    if (!ev.score(cand, &e, &profile)) {
      ++stats_.outcomes[static_cast<int>(e.rejection)];
      return;
    }
    scored.push_back(e.grasp);
    // On a curved convex object the antipodal chord is the widest one: where the width profile is
    // concave, add the chord moved to the parabola's vertex as a second candidate (both are kept:
    // the moved one may collide where the original does not). Flat faces give equal widths and no
    // move.
    if (options_.refine_chords) {
      const Eigen::Matrix3d R = e.grasp.pose.linear();
      const Eigen::Vector3d shift =
          kProfileStep * h * (profile.vertex(0) * R.col(0) + profile.vertex(1) * R.col(2));
      if (shift.norm() > 1e-3) {
        ++stats_.candidates;
        GraspEvaluation m;
        if (ev.score(Candidate{e.grasp.position() + shift, R.col(2), R.col(1)}, &m))
          scored.push_back(m.grasp);
        else
          ++stats_.outcomes[static_cast<int>(m.rejection)];
      }
    }
  });
  stats_.scored = scored.size();
  sort_by_quality(&scored);

  // Greedy non-maximum suppression in quality order; the (expensive) hand check runs only for
  // candidates that no better accepted grasp suppresses, which gives the same result as checking
  // all first.
  const double r = options_.nms_radius_voxels * h;
  const double r2 = r * r;
  const double cell = std::max(r, 1e-6);
  constexpr std::int64_t kCellY = std::int64_t{1} << 21, kCellX = kCellY << 21;
  auto key = [cell](const Eigen::Vector3d& p) {
    const auto q = [cell](double x) {
      return static_cast<std::int64_t>(std::floor(x / cell)) + (1 << 20);
    };
    // Sums of multiples, not shifts: the neighbour offsets below are negative (shifting a negative
    // value is undefined before C++20; UBSan flagged it).
    return q(p.x()) * kCellX + q(p.y()) * kCellY + q(p.z());
  };
  std::unordered_map<std::int64_t, std::vector<int>> buckets;
  std::vector<Grasp> out;
  for (const Grasp& g : scored) {
    const Eigen::Vector3d p = g.position();
    bool suppressed = false;
    const std::int64_t k0 = key(p);
    for (int dx = -1; dx <= 1 && !suppressed; ++dx)
      for (int dy = -1; dy <= 1 && !suppressed; ++dy)
        for (int dz = -1; dz <= 1 && !suppressed; ++dz) {
          auto it = buckets.find(k0 + dx * kCellX + dy * kCellY + dz);
          if (it == buckets.end()) continue;
          for (int idx : it->second)
            if ((out[idx].position() - p).squaredNorm() <= r2) {
              suppressed = true;
              break;
            }
        }
    if (suppressed) continue;
    ++stats_.collision_checked;
    const GraspRejection rejection = ev.collide(g);
    if (rejection != GraspRejection::kNone) {
      ++stats_.outcomes[static_cast<int>(rejection)];
      continue;
    }
    buckets[k0].push_back(static_cast<int>(out.size()));
    out.push_back(g);
  }
  stats_.accepted = out.size();
  return out;
}

}  // namespace nbvgrasp::grasp
