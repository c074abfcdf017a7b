#include "nbvgrasp/robot/panda_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/QR>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::robot {
namespace {

// Modified DH: Rx(alpha) Tx(a) Rz(theta) Tz(d), written out.
inline Pose dh_transform(const DhRow& row, double theta) {
  const double ct = std::cos(theta), st = std::sin(theta);
  const double ca = std::cos(row.alpha), sa = std::sin(row.alpha);
  Pose T;
  T.matrix() << ct, -st, 0.0, row.a,       //
      st * ca, ct * ca, -sa, -row.d * sa,  //
      st * sa, ct * sa, ca, row.d * ca,    //
      0.0, 0.0, 0.0, 1.0;
  return T;
}

// Axis-angle vector of a rotation matrix, stable near 0 and pi.
Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace

const char* frame_name(Frame frame) {
  switch (frame) {
    case Frame::kFlange:
      return "flange";
    case Frame::kHand:
      return "hand";
    case Frame::kTcp:
      return "tcp";
    case Frame::kCamera:
      return "camera";
  }
  return "?";
}

Eigen::Matrix<double, 6, 1> pose_error(const Pose& current, const Pose& target) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = target.translation() - current.translation();
  e.tail<3>() = log_so3(target.linear() * current.linear().transpose());
  return e;
}

PandaModel::PandaModel(RobotDescription description) : description_(std::move(description)) {
  const Pose& T_fh = description_.T_flange_hand;
  offsets_[static_cast<int>(Frame::kFlange)] = Pose::Identity();
  offsets_[static_cast<int>(Frame::kHand)] = T_fh;
  offsets_[static_cast<int>(Frame::kTcp)] =
      T_fh * Eigen::Translation3d(0.0, 0.0, description_.hand.tcp_offset);
  offsets_[static_cast<int>(Frame::kCamera)] = T_fh * description_.T_hand_camera;
  // Triangle-inequality bound on the distance from joint 2's origin to the flange: the links
  // between the origins of frames 2, 4, 5(=6) and the flange have fixed lengths.
  const auto& dh = description_.dh;
  max_reach_ =
      std::hypot(dh[2].d, dh[3].a) + std::hypot(dh[4].a, dh[4].d) + std::hypot(dh[6].a, dh[7].d);
  // The closed form relies on these zeros and on joints 2 and 3 forming a Z-Y-Z wrist at the
  // shoulder.
  const auto zero = [](double v) { return std::abs(v) < 1e-12; };
  analytic_ok_ = zero(dh[0].a) && zero(dh[0].alpha) && zero(dh[1].a) && zero(dh[1].d) &&
                 zero(dh[2].a) && zero(dh[3].d) && zero(dh[5].a) && zero(dh[5].d) &&
                 zero(dh[6].d) && zero(dh[7].a) && zero(dh[7].alpha) &&
                 std::abs(dh[1].alpha + M_PI / 2) < 1e-9 &&
                 std::abs(dh[2].alpha - M_PI / 2) < 1e-9 && std::abs(std::sin(dh[5].alpha)) > 1e-6;
}

PandaModel PandaModel::load_default() {
  return PandaModel(load_robot_description(default_robot_description_path()));
}

std::array<Pose, 8> PandaModel::link_poses(const Joints& q) const {
  std::array<Pose, 8> out;
  Pose T = Pose::Identity();
  for (int i = 0; i < 8; ++i) {
    T = T * dh_transform(description_.dh[i], i < 7 ? q[i] : 0.0);
    out[i] = T;
  }
  return out;
}

Pose PandaModel::flange_to(Frame frame) const { return offsets_[static_cast<int>(frame)]; }

Pose PandaModel::forward(const Joints& q, Frame frame) const {
  Pose T = Pose::Identity();
  for (int i = 0; i < 8; ++i) T = T * dh_transform(description_.dh[i], i < 7 ? q[i] : 0.0);
  return T * offsets_[static_cast<int>(frame)];
}

Jacobian PandaModel::jacobian(const Joints& q, Frame frame) const {
  return jacobian_at(q, offsets_[static_cast<int>(frame)]);
}

Jacobian PandaModel::jacobian_at(const Joints& q, const Pose& T_flange_point) const {
  const auto links = link_poses(q);
  const Eigen::Vector3d p = (links[7] * T_flange_point).translation();
  Jacobian J;
  for (int i = 0; i < 7; ++i) {
    const Eigen::Vector3d z = links[i].linear().col(2);
    J.block<3, 1>(0, i) = z.cross(p - links[i].translation());
    J.block<3, 1>(3, i) = z;
  }
  return J;
}

bool PandaModel::within_limits(const Joints& q, double tol) const {
  return (q.array() >= limits().lower.array() - tol).all() &&
         (q.array() <= limits().upper.array() + tol).all();
}

Joints PandaModel::clamp_to_limits(const Joints& q, double margin) const {
  const Joints lo = limits().lower.array() + margin;
  const Joints hi = limits().upper.array() - margin;
  return q.cwiseMax(lo).cwiseMin(hi);
}

Joints PandaModel::limits_center() const { return 0.5 * (limits().lower + limits().upper); }

Joints PandaModel::random_configuration(Rng& rng, double margin) const {
  Joints q;
  for (int i = 0; i < 7; ++i)
    q[i] = uniform(rng, limits().lower[i] + margin, limits().upper[i] - margin);
  return q;
}

namespace {

Eigen::Matrix3d rot_x(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d rot_z(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// Angles equal to `a` modulo 2 pi that lie in [lo, hi] (at most two for ranges wider than 2 pi).
void wrap_into(double a, double lo, double hi, std::vector<double>* out) {
  a = std::remainder(a, 2 * M_PI);
  for (int k = -2; k <= 2; ++k) {
    const double v = a + 2 * M_PI * k;
    if (v >= lo - 1e-12 && v <= hi + 1e-12) out->push_back(std::clamp(v, lo, hi));
  }
}

}  // namespace

std::vector<Joints> PandaModel::analytic_ik(const Pose& T_world_flange, double q7,
                                            const Joints& seed, double* miss) const {
  std::vector<Joints> out;
  double geometric_miss = std::numeric_limits<double>::infinity();
  double limit_miss = std::numeric_limits<double>::infinity();
  const auto finish = [&]() {
    if (miss)
      *miss = out.empty() && limit_miss < std::numeric_limits<double>::infinity()
                  ? limit_miss
                  : (out.empty() ? 10.0 + geometric_miss : 0.0);
    return out;
  };
  if (!analytic_ok_) return finish();
  const auto& dh = description_.dh;
  const Joints& lo = limits().lower;
  const Joints& hi = limits().upper;
  // Wrist: frames 7 and 6 from the flange pose and q7.
  const Eigen::Matrix3d R7 = T_world_flange.linear();
  const Eigen::Vector3d o7 = T_world_flange.translation() - dh[7].d * R7.col(2);
  const Eigen::Matrix3d R6 = R7 * rot_z(q7).transpose() * rot_x(dh[6].alpha).transpose();
  const Eigen::Vector3d o6 = o7 - dh[6].a * R6.col(0);
  const Eigen::Vector3d o2(0.0, 0.0, dh[0].d);
  const Eigen::Vector3d D = o6 - o2;
  // u3 = o4 - o2 in frame 3, v4 = o4 - o6 in frame 4; w = u3 in frame-4 axes before joint 4 turns.
  const Eigen::Vector3d u3(dh[3].a, 0.0, dh[2].d);
  const Eigen::Vector3d v4 =
      -(Eigen::Vector3d(dh[4].a, 0.0, 0.0) + dh[4].d * rot_x(dh[4].alpha).col(2));
  const Eigen::Vector3d w = rot_x(dh[3].alpha).transpose() * u3;
  // |o6 - o2|^2 = |Rz(-q4) w - v4|^2 = |w|^2 + |v4|^2 - 2 (w_z v_z + |w_xy| |v_xy| cos(q4 + th_v -
  // th_w)).
  const double wxy = std::hypot(w.x(), w.y()), vxy = std::hypot(v4.x(), v4.y());
  const double c4 =
      (0.5 * (w.squaredNorm() + v4.squaredNorm() - D.squaredNorm()) - w.z() * v4.z()) / (wxy * vxy);
  if (std::abs(c4) > 1.0 + 1e-12) {
    geometric_miss = std::abs(c4) - 1.0;
    return finish();
  }
  const double phase = std::atan2(v4.y(), v4.x()) - std::atan2(w.y(), w.x());
  const double acos4 = std::acos(std::clamp(c4, -1.0, 1.0));
  // Angle a of joint j into its range; when it cannot be, remember by how much it misses.
  const auto keep = [&](double a, int j, std::vector<double>* v) {
    const std::size_t before = v->size();
    wrap_into(a, lo[j], hi[j], v);
    if (v->size() == before) {
      a = std::remainder(a, 2 * M_PI);
      double d = std::numeric_limits<double>::infinity();
      for (int k = -1; k <= 1; ++k) {
        const double x = a + 2 * M_PI * k;
        d = std::min(d, std::max(lo[j] - x, x - hi[j]));
      }
      limit_miss = std::min(limit_miss, d);
    }
  };
  std::vector<double> q4s;
  for (double s : {1.0, -1.0}) keep(s * acos4 - phase, 3, &q4s);

  const Eigen::Vector3d g = R6.transpose() * D;  // o6 - o2 in frame 6
  const double ca6 = std::cos(dh[5].alpha), sa6 = std::sin(dh[5].alpha);
  for (double q4 : q4s) {
    const Eigen::Vector3d b = rot_z(q4).transpose() * w - v4;  // o6 - o2 in frame 4
    const Eigen::Vector3d bp = rot_x(dh[4].alpha).transpose() * b;
    // bp = Rz(q5) Rx(alpha6) Rz(q6) g: the z row gives q6, the xy rows q5.
    const double rho = std::hypot(g.x(), g.y());
    const double kappa = (bp.z() - g.z() * ca6) / sa6;  // = g_x sin q6 + g_y cos q6
    std::vector<double> q6_raw;
    if (rho < 1e-12) {
      q6_raw.push_back(seed[5]);  // shoulder on the joint-6 axis: q6 is free
    } else {
      if (std::abs(kappa) > rho * (1.0 + 1e-12)) {
        geometric_miss = std::min(geometric_miss, std::abs(kappa) / rho - 1.0);
        continue;
      }
      const double phi = std::atan2(g.y(), g.x());
      const double as = std::asin(std::clamp(kappa / rho, -1.0, 1.0));
      q6_raw.push_back(as - phi);
      q6_raw.push_back(M_PI - as - phi);
    }
    std::vector<double> q6s;
    for (double a : q6_raw) keep(a, 5, &q6s);
    for (double q6 : q6s) {
      const Eigen::Vector3d h = rot_x(dh[5].alpha) * rot_z(q6) * g;
      const double hxy = std::hypot(h.x(), h.y()), bxy = std::hypot(bp.x(), bp.y());
      const double q5_raw = (hxy < 1e-12 || bxy < 1e-12)
                                ? seed[4]
                                : std::atan2(bp.y(), bp.x()) - std::atan2(h.y(), h.x());
      std::vector<double> q5s;
      keep(q5_raw, 4, &q5s);
      for (double q5 : q5s) {
        const Eigen::Matrix3d M = rot_x(dh[4].alpha) * rot_z(q5) * rot_x(dh[5].alpha) * rot_z(q6);
        const Eigen::Matrix3d R4 = R6 * M.transpose();
        const Eigen::Matrix3d R3 = R4 * rot_z(q4).transpose() * rot_x(dh[3].alpha).transpose();
        // R3 = Rz(q1) Ry(q2) Rz(q3) (alpha2 = -pi/2, alpha3 = pi/2).
        const double c2 = std::clamp(R3(2, 2), -1.0, 1.0);
        const double s2abs = std::sqrt(std::max(0.0, 1.0 - c2 * c2));
        std::vector<std::array<double, 3>> sh;
        if (s2abs < 1e-9) {
          // Shoulder singularity: only q1 + q3 (or q1 - q3) is determined; keep the seed's q1.
          const double q2 = c2 > 0 ? 0.0 : M_PI;
          const double sum = std::atan2(R3(1, 0), R3(0, 0));
          const double q1 = seed[0];
          const double q3 = c2 > 0 ? sum - q1 : q1 - sum;
          sh.push_back({q1, q2, q3});
        } else {
          for (double sgn : {1.0, -1.0}) {
            const double s2 = sgn * s2abs;
            sh.push_back({std::atan2(R3(1, 2) / s2, R3(0, 2) / s2), std::atan2(s2, c2),
                          std::atan2(R3(2, 1) / s2, -R3(2, 0) / s2)});
          }
        }
        for (const auto& a : sh) {
          std::vector<double> q1s, q2s, q3s;
          keep(a[0], 0, &q1s);
          keep(a[1], 1, &q2s);
          keep(a[2], 2, &q3s);
          for (double q1 : q1s)
            for (double q2 : q2s)
              for (double q3 : q3s) {
                Joints q;
                q << q1, q2, q3, q4, q5, q6, q7;
                const Eigen::Matrix<double, 6, 1> e =
                    pose_error(forward(q, Frame::kFlange), T_world_flange);
                if (e.norm() < 1e-9) out.push_back(q);
              }
        }
      }
    }
  }
  return finish();
}

std::optional<Joints> PandaModel::dls(const Pose& target, const Pose& offset, Joints q,
                                      const Joints& rest, const Joints& lo, const Joints& hi,
                                      const IkOptions& opt, IkReport& rep, double* best_pos,
                                      double* best_rot) const {
  ++rep.attempts;
  double best_cost = 0.5 * ((*best_pos) * (*best_pos) + (*best_rot) * (*best_rot));
  double prev_cost = std::numeric_limits<double>::infinity();
  int stall = 0;
  for (int it = 0; it < opt.max_iterations; ++it) {
    ++rep.iterations;
    const auto links = link_poses(q);
    const Pose T = links[7] * offset;
    const Eigen::Matrix<double, 6, 1> e = pose_error(T, target);
    const double pos_err = e.head<3>().norm();
    const double rot_err = e.tail<3>().norm();
    const double cost = 0.5 * e.squaredNorm();
    if (cost < best_cost) {
      best_cost = cost;
      *best_pos = pos_err;
      *best_rot = rot_err;
    }
    if (pos_err < opt.position_tolerance && rot_err < opt.orientation_tolerance) return q;
    // Stalled (local minimum, or pinned at a limit): restart rather than spend iterations.
    if (cost > 0.98 * prev_cost) {
      if (++stall >= 10) break;
    } else {
      stall = 0;
    }
    prev_cost = std::min(prev_cost, cost);

    Jacobian J;
    const Eigen::Vector3d p = T.translation();
    for (int i = 0; i < 7; ++i) {
      const Eigen::Vector3d z = links[i].linear().col(2);
      J.block<3, 1>(0, i) = z.cross(p - links[i].translation());
      J.block<3, 1>(3, i) = z;
    }
    // Levenberg-Marquardt damping that grows with the error (Sugihara 2011): robust far from the
    // solution, quadratic convergence close to it. A joint resting on a limit that the step would
    // push further out is taken out of the Jacobian and the step re-solved, so the other joints
    // compensate instead of the clamp eating the step (a small active-set loop).
    Joints dq = Joints::Zero();
    bool any_locked = false;
    std::array<bool, 7> locked{};
    for (int pass = 0; pass < 4; ++pass) {
      Jacobian Jw = J;
      Eigen::Matrix<double, 6, 1> rest_e = e;
      for (int i = 0; i < 7; ++i)
        if (locked[i]) {
          rest_e -= J.col(i) * dq[i];
          Jw.col(i).setZero();
        }
      Eigen::Matrix<double, 6, 6> A = Jw * Jw.transpose();
      A.diagonal().array() += opt.damping + cost;
      const Joints free_dq = Jw.transpose() * A.llt().solve(rest_e);
      bool changed = false;
      for (int i = 0; i < 7; ++i) {
        if (locked[i]) continue;
        dq[i] = free_dq[i];
        // Land exactly on the limit, fixed there for the re-solve of the other joints.
        if (q[i] + dq[i] < lo[i] || q[i] + dq[i] > hi[i]) {
          dq[i] = std::clamp(q[i] + dq[i], lo[i], hi[i]) - q[i];
          locked[i] = true;
          changed = any_locked = true;
        }
      }
      if (!changed) break;
    }
    if (opt.nullspace_gain > 0 && !any_locked) {
      // The exact (undamped) null space: a damped projector would leak the pull into the task and
      // stall convergence at ~lambda * |pull| / sigma^2. For a full-rank 6 x 7 Jacobian the null
      // space is the last column of Q in the QR decomposition of J^T.
      const Eigen::HouseholderQR<Eigen::Matrix<double, 7, 6>> qr(J.transpose());
      const Joints n = qr.householderQ() * Joints::Unit(6);
      dq += n * (n.dot(opt.nullspace_gain * (rest - q)));
    }
    const double step = dq.cwiseAbs().maxCoeff();
    if (step > opt.max_step) dq *= opt.max_step / step;
    q = (q + dq).cwiseMax(lo).cwiseMin(hi);
  }
  return std::nullopt;
}

std::optional<Joints> PandaModel::solve_ik(const Pose& target, Frame frame, const Joints& seed,
                                           const IkOptions& opt, IkReport* report) const {
  IkReport local;
  IkReport& rep = report ? *report : local;
  rep = IkReport();
  if (!is_valid_pose(target, 1e-6)) {
    rep.reason = "target pose is not a finite rigid transform";
    return std::nullopt;
  }
  if (!seed.allFinite()) {
    rep.reason = "seed configuration is not finite";
    return std::nullopt;
  }
  const Pose offset = offsets_[static_cast<int>(frame)];
  const Pose flange_target = target * offset.inverse();
  const Eigen::Vector3d shoulder(0.0, 0.0, description_.dh[0].d);
  const double reach = (flange_target.translation() - shoulder).norm();
  if (reach > max_reach_ + 1e-9) {
    std::ostringstream os;
    os << "target beyond reach: the flange would be " << reach
       << " m from the shoulder (joint 2), the arm reaches " << max_reach_ << " m";
    rep.reason = os.str();
    rep.position_error = reach - max_reach_;
    return std::nullopt;
  }

  const Joints lo = limits().lower.array() + opt.limit_margin;
  const Joints hi = limits().upper.array() - opt.limit_margin;
  const Joints rest = seed.cwiseMax(lo).cwiseMin(hi);
  double best_pos = std::numeric_limits<double>::infinity();
  double best_rot = std::numeric_limits<double>::infinity();
  const auto done = [&](const Joints& q, const char* method) {
    const Eigen::Matrix<double, 6, 1> e = pose_error(forward(q, frame), target);
    rep.success = true;
    rep.method = method;
    rep.position_error = e.head<3>().norm();
    rep.orientation_error = e.tail<3>().norm();
    return std::optional<Joints>(q);
  };

  // 1. Local refinement from the seed.
  if (auto q = dls(target, offset, rest, rest, lo, hi, opt, rep, &best_pos, &best_rot))
    return done(*q, "dls-seed");

  // 2. Closed form over q7: global, finds solutions that local iterations miss near the limits or
  //    the workspace boundary. The valid q7 interval of a pose can be narrow (a few hundredths of a
  //    radian): around the samples that miss by the least (geometrically or by a joint limit) the
  //    sweep is refined twice, each time 8x finer.
  if (analytic_ok_ && opt.q7_samples >= 0) {
    std::optional<Joints> best;
    double best_dist = std::numeric_limits<double>::infinity();
    std::vector<std::pair<double, double>> misses;  // (miss, q7)
    const auto scan = [&](double q7) {
      double miss = 0.0;
      const std::vector<Joints> sols = analytic_ik(flange_target, q7, rest, &miss);
      for (const Joints& q : sols) {
        if ((q.array() < lo.array()).any() || (q.array() > hi.array()).any()) continue;  // margin
        const double dist = (q - rest).squaredNorm();
        if (dist < best_dist) {
          best_dist = dist;
          best = q;
        }
      }
      if (sols.empty()) misses.emplace_back(miss, q7);
    };
    const auto accept = [&]() -> std::optional<Joints> {
      if (!best) return std::nullopt;
      const Eigen::Matrix<double, 6, 1> e = pose_error(forward(*best, frame), target);
      if (e.head<3>().norm() < opt.position_tolerance &&
          e.tail<3>().norm() < opt.orientation_tolerance)
        return best;
      return std::nullopt;
    };
    // The seed's own q7 giving a solution is the natural redundancy choice: stop there.
    scan(rest[6]);
    if (auto q = accept()) return done(*q, "analytic");
    const int n = std::max(1, opt.q7_samples);
    double step = (hi[6] - lo[6]) / n;
    for (int k = 0; k < n; ++k) scan(lo[6] + step * (k + 0.5));
    for (int level = 0; level < 2 && !best; ++level) {
      std::sort(misses.begin(), misses.end());
      std::vector<double> centres;
      for (const auto& m : misses) {
        if (centres.size() >= 3) break;
        if (std::none_of(centres.begin(), centres.end(),
                         [&](double c) { return std::abs(c - m.second) < 0.5 * step; }))
          centres.push_back(m.second);
      }
      misses.clear();
      for (double c : centres)
        for (int k = -8; k <= 8; ++k)
          if (k != 0) {
            const double q7 = c + step * k / 8.0;
            if (q7 >= lo[6] && q7 <= hi[6]) scan(q7);
          }
      step /= 8.0;
    }
    if (auto q = accept()) return done(*q, "analytic");
  }

  // 3. Restarts of the local method.
  Rng rng = make_rng(opt.seed, "ik-restarts");
  for (int attempt = 0; attempt < opt.max_attempts; ++attempt) {
    Joints q0;
    if (attempt == 0)
      q0 = 0.5 * (lo + hi);
    else
      for (int i = 0; i < 7; ++i) q0[i] = uniform(rng, lo[i], hi[i]);
    if (auto q = dls(target, offset, q0, rest, lo, hi, opt, rep, &best_pos, &best_rot))
      return done(*q, "dls-restart");
  }
  std::ostringstream os;
  os << "no solution within the joint limits (local search from the seed, closed form over "
     << opt.q7_samples + 1 << " values of q7, " << rep.attempts - 1
     << " restarts; best: position error " << best_pos << " m, orientation error "
     << rad_to_deg(best_rot) << " deg)";
  rep.reason = os.str();
  rep.position_error = best_pos;
  rep.orientation_error = best_rot;
  return std::nullopt;
}

}  // namespace nbvgrasp::robot
