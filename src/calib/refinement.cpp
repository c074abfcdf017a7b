// Ceres refinement of the eye-in-hand extrinsic and the board pose by reprojection error.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <set>

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>

#include "nbvgrasp/calib/hand_eye.hpp"
#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::calib {

namespace {

using PoseManifold =
    ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>;

/// Pixel residual of one board corner. Parameters: T_flange_camera and T_base_board as
/// (qx, qy, qz, qw, tx, ty, tz), intrinsics (fx, fy, cx, cy), distortion (k1, k2, p1, p2, k3).
struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& uv, const Eigen::Vector3d& board_point,
                   const Pose& T_flange_base)
      : uv_(uv),
        p_(board_point),
        R_fb_(T_flange_base.linear()),
        t_fb_(T_flange_base.translation()) {}

  template <class T>
  bool operator()(const T* extr, const T* board, const T* intr, const T* dist, T* res) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Eigen::Quaternion<T>> q_fc(extr);
    const Eigen::Map<const V3> t_fc(extr + 4);
    const Eigen::Map<const Eigen::Quaternion<T>> q_bb(board);
    const Eigen::Map<const V3> t_bb(board + 4);
    const V3 p_base = q_bb * p_.cast<T>() + t_bb;
    const V3 p_flange = R_fb_.cast<T>() * p_base + t_fb_.cast<T>();
    const V3 p = q_fc.conjugate() * (p_flange - t_fc);
    const T x = p.x() / p.z(), y = p.y() / p.z();
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (dist[0] + r2 * (dist[1] + r2 * dist[4]));
    const T xd = x * radial + T(2) * dist[2] * x * y + dist[3] * (r2 + T(2) * x * x);
    const T yd = y * radial + dist[2] * (r2 + T(2) * y * y) + T(2) * dist[3] * x * y;
    res[0] = intr[0] * xd + intr[2] - T(uv_.x());
    res[1] = intr[1] * yd + intr[3] - T(uv_.y());
    return true;
  }

  Eigen::Vector2d uv_;
  Eigen::Vector3d p_;
  Eigen::Matrix3d R_fb_;
  Eigen::Vector3d t_fb_;
};

void to_params(const Pose& T, double* x) {
  const Eigen::Quaterniond q(T.linear());
  x[0] = q.x();
  x[1] = q.y();
  x[2] = q.z();
  x[3] = q.w();
  for (int i = 0; i < 3; ++i) x[4 + i] = T.translation()(i);
}

Pose from_params(const double* x) {
  Eigen::Quaterniond q(x[3], x[0], x[1], x[2]);
  q.normalize();
  Pose T = Pose::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(x[4], x[5], x[6]);
  return T;
}

struct SolveOutput {
  Pose X, B;
  CameraModel camera;
  int iterations = 0;
  double seconds = 0;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  bool covariance_ok = false;
};

SolveOutput solve(const std::vector<const FrameObservation*>& frames, const CameraModel& camera,
                  const HandEyeEstimate& init, const CalibrationOptions& options,
                  bool with_covariance) {
  double extr[7], board[7], intr[4], dist[5];
  to_params(init.T_flange_camera, extr);
  to_params(init.T_base_board, board);
  intr[0] = camera.intrinsics.fx;
  intr[1] = camera.intrinsics.fy;
  intr[2] = camera.intrinsics.cx;
  intr[3] = camera.intrinsics.cy;
  for (int i = 0; i < 5; ++i) dist[i] = camera.distortion[i];

  ceres::Problem problem;
  ceres::LossFunction* loss =
      new ceres::HuberLoss(options.huber_px);  // shared, owned by the problem
  std::size_t residuals = 0;
  for (const FrameObservation* f : frames) {
    const Pose T_flange_base = f->T_base_flange.inverse();
    for (std::size_t i = 0; i < f->board_points.size(); ++i) {
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 7, 7, 4, 5>(
          new ReprojectionCost(f->image_points[i], f->board_points[i], T_flange_base));
      problem.AddResidualBlock(cost, loss, extr, board, intr, dist);
      residuals += 2;
    }
  }
  problem.SetManifold(extr, new PoseManifold());
  problem.SetManifold(board, new PoseManifold());
  int free_params = 12;
  if (options.refine_intrinsics) {
    problem.SetManifold(dist, new ceres::SubsetManifold(5, {2, 3, 4}));
    free_params += 6;
  } else {
    problem.SetParameterBlockConstant(intr);
    problem.SetParameterBlockConstant(dist);
  }

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-12;
  so.gradient_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(so, &problem, &summary);
  SolveOutput out;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  if (!summary.IsSolutionUsable())
    throw InfeasibleError("Ceres refinement failed: " + summary.message);
  out.X = from_params(extr);
  out.B = from_params(board);
  out.camera = camera;
  out.camera.intrinsics.fx = intr[0];
  out.camera.intrinsics.fy = intr[1];
  out.camera.intrinsics.cx = intr[2];
  out.camera.intrinsics.cy = intr[3];
  for (int i = 0; i < 5; ++i) out.camera.distortion[i] = dist[i];

  if (with_covariance) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.num_threads = 1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{extr, extr}};
    if (cov.Compute(blocks, &problem)) {
      double c[36];
      if (cov.GetCovarianceBlockInTangentSpace(extr, extr, c)) {
        // Tangent (quaternion delta, translation) -> (translation, rotation vector in the flange
        // frame), differentiated numerically through the manifold so that no convention is assumed.
        const Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> C(c);
        const PoseManifold manifold;
        Eigen::Matrix<double, 6, 6> G;
        const double h = 1e-7;
        for (int k = 0; k < 6; ++k) {
          double delta[6] = {0, 0, 0, 0, 0, 0};
          delta[k] = h;
          double moved[7];
          manifold.Plus(extr, delta, moved);
          const Pose Tm = from_params(moved);
          const Eigen::AngleAxisd aa(Tm.linear() * out.X.linear().transpose());
          G.block<3, 1>(0, k) = (Tm.translation() - out.X.translation()) / h;
          G.block<3, 1>(3, k) = aa.axis() * aa.angle() / h;
        }
        // Ceres assumes unit-variance residuals: scale by the estimated pixel noise variance.
        double sum = 0;
        for (const FrameObservation* f : frames) {
          const double r = frame_rms(*f, out.camera, out.X, out.B);
          sum += r * r * static_cast<double>(f->board_points.size()) * 1.0;
        }
        const double dof = static_cast<double>(residuals) - free_params;
        const double sigma2 = dof > 0 ? sum * 1.0 / dof : 0.0;
        out.covariance = sigma2 * G * C * G.transpose();
        out.covariance_ok = true;
      }
    }
  }
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

CalibrationResult calibrate(const std::vector<FrameObservation>& frames, const CameraModel& camera,
                            const CalibrationOptions& options) {
  if (frames.size() < 3)
    throw InfeasibleError(
        "hand-eye calibration needs at least 3 frames with a detected board, got " +
        std::to_string(frames.size()));
  CalibrationResult result;
  result.intrinsics_refined = options.refine_intrinsics;
  std::set<std::size_t> excluded;
  SolveOutput sol;
  std::vector<double> rms(frames.size(), 0.0);
  const std::size_t min_inliers = static_cast<std::size_t>(std::max(3, options.min_inliers));
  for (int round = 1; round <= std::max(1, options.max_rounds); ++round) {
    std::vector<FrameObservation> active;
    std::vector<const FrameObservation*> active_ptr;
    for (std::size_t i = 0; i < frames.size(); ++i)
      if (!excluded.count(i)) active.push_back(frames[i]);
    for (const auto& f : active) active_ptr.push_back(&f);
    result.initial = initial_hand_eye(active, camera, options.method);
    sol = solve(active_ptr, camera, result.initial, options, false);
    result.rounds = round;
    result.iterations += sol.iterations;
    result.solve_seconds += sol.seconds;

    std::vector<double> active_rms;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      rms[i] = frame_rms(frames[i], sol.camera, sol.X, sol.B);
      if (!excluded.count(i)) active_rms.push_back(rms[i]);
    }
    result.outlier_threshold_px =
        std::max(options.outlier_factor * median(active_rms), options.outlier_min_px);
    // Flag the worst frames first and never below min_inliers.
    std::vector<std::size_t> order(frames.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return rms[a] > rms[b]; });
    std::set<std::size_t> flagged;
    for (std::size_t i : order) {
      if (!(rms[i] > result.outlier_threshold_px)) break;
      if (frames.size() - flagged.size() <= min_inliers) break;
      flagged.insert(i);
    }
    if (flagged == excluded) break;  // the solve used exactly the inliers it finds: done
    excluded = flagged;
    if (round == options.max_rounds) {
      // Out of rounds: one last solve on the final inlier set so the result matches its flags.
      std::vector<FrameObservation> last;
      for (std::size_t i = 0; i < frames.size(); ++i)
        if (!excluded.count(i)) last.push_back(frames[i]);
      std::vector<const FrameObservation*> last_ptr;
      for (const auto& f : last) last_ptr.push_back(&f);
      result.initial = initial_hand_eye(last, camera, options.method);
      sol = solve(last_ptr, camera, result.initial, options, false);
      result.iterations += sol.iterations;
      result.solve_seconds += sol.seconds;
      for (std::size_t i = 0; i < frames.size(); ++i)
        rms[i] = frame_rms(frames[i], sol.camera, sol.X, sol.B);
    }
  }

  // Final: covariance on the inlier set (one more solve from the converged values is cheap).
  std::vector<FrameObservation> inliers;
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (!excluded.count(i)) inliers.push_back(frames[i]);
  std::vector<const FrameObservation*> inlier_ptr;
  for (const auto& f : inliers) inlier_ptr.push_back(&f);
  HandEyeEstimate warm;
  warm.T_flange_camera = sol.X;
  warm.T_base_board = sol.B;
  const CameraModel start_camera = options.refine_intrinsics ? sol.camera : camera;
  const SolveOutput fin = solve(inlier_ptr, start_camera, warm, options, true);
  result.iterations += fin.iterations;
  result.solve_seconds += fin.seconds;

  result.T_flange_camera = fin.X;
  result.T_base_board = fin.B;
  result.camera = fin.camera;
  result.covariance = fin.covariance;
  for (int k = 0; k < 6; ++k) result.stddev(k) = std::sqrt(std::max(0.0, fin.covariance(k, k)));

  double sum = 0;
  std::vector<double> inlier_rms;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    FrameResidual fr;
    fr.frame = frames[i].frame;
    fr.corners = static_cast<int>(frames[i].board_points.size());
    fr.rms_px = frame_rms(frames[i], fin.camera, fin.X, fin.B);
    fr.outlier = excluded.count(i) > 0;
    if (fr.outlier) {
      result.outliers.push_back(fr.frame);
    } else {
      sum += fr.rms_px * fr.rms_px * fr.corners;
      result.corners_used += fr.corners;
      inlier_rms.push_back(fr.rms_px);
    }
    result.frames.push_back(fr);
  }
  result.rms_px = std::sqrt(sum / std::max(1, result.corners_used));
  result.median_frame_rms_px = median(inlier_rms);
  result.max_frame_rms_px =
      inlier_rms.empty() ? 0.0 : *std::max_element(inlier_rms.begin(), inlier_rms.end());

  // Every closed-form method on the same inlier frames, for comparison.
  for (HandEyeMethod m : all_hand_eye_methods()) {
    try {
      result.methods.push_back(initial_hand_eye(inliers, camera, m));
    } catch (const InfeasibleError&) {
      // A method that fails on these frames is left out of the comparison.
    }
  }
  return result;
}

CalibrationResult calibrate(const Recording& recording, const CalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  DetectionReport det = detect_recording(recording, options.detection);
  const double detect_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (det.observations.size() < 3) {
    std::string why;
    for (const auto& s : det.skipped) why += "; " + s.frame + ": " + s.reason;
    throw InfeasibleError(recording.dir + ": only " + std::to_string(det.observations.size()) +
                          " usable frame(s), hand-eye calibration needs at least 3" + why);
  }
  CalibrationResult result = calibrate(det.observations, recording.camera, options);
  result.skipped = det.skipped;
  result.detect_seconds = detect_seconds;
  return result;
}

}  // namespace nbvgrasp::calib
