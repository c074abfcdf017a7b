// Synthetic hand-eye recordings: sampled views, rendered board images, noisy recorded poses.
#include "nbvgrasp/calib/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgcodecs.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "opencv_util.hpp"
#include "yaml_util.hpp"

namespace nbvgrasp::calib {

namespace fs = std::filesystem;

namespace {

/// The printed board (0 = black, 255 = white) with a white margin of half a square. Picture pixel
/// (i, j) has its centre at board coordinates ((i + 0.5) / ppm - margin, (j + 0.5) / ppm - margin).
/// `edges` is the integral image of the bilinear cells that are not constant, so that a pixel whose
/// footprint lies in a constant region needs one sample instead of supersampling.
struct BoardPicture {
  cv::Mat pixels;     // CV_8U
  cv::Mat edges;      // CV_32S integral image, (rows) x (cols) of (rows - 1) x (cols - 1) cells
  double ppm = 0;     // pixels per metre
  double margin = 0;  // m
};

BoardPicture make_picture(const BoardSpec& board, int square_px) {
  BoardPicture pic;
  pic.ppm = square_px / board.square_size;
  const int margin_px = square_px / 2;
  pic.margin = margin_px / pic.ppm;
  cv::Mat core8;
  const cv::Size size(board.squares_x * square_px, board.squares_y * square_px);
  if (board.type == BoardType::kCharuco) {
    detail::make_charuco_board(board)->draw(size, core8, 0, 1);
  } else {
    core8 = cv::Mat(size, CV_8UC1, cv::Scalar(255));
    for (int j = 0; j < board.squares_y; ++j)
      for (int i = 0; i < board.squares_x; ++i)
        if ((i + j) % 2 == 0)
          core8(cv::Rect(i * square_px, j * square_px, square_px, square_px)).setTo(0);
  }
  pic.pixels =
      cv::Mat(size.height + 2 * margin_px, size.width + 2 * margin_px, CV_8UC1, cv::Scalar(255));
  core8.copyTo(pic.pixels(cv::Rect(margin_px, margin_px, size.width, size.height)));
  const int rows = pic.pixels.rows - 1, cols = pic.pixels.cols - 1;
  pic.edges = cv::Mat::zeros(rows + 1, cols + 1, CV_32S);
  for (int j = 0; j < rows; ++j) {
    const std::uint8_t* r0 = pic.pixels.ptr<std::uint8_t>(j);
    const std::uint8_t* r1 = pic.pixels.ptr<std::uint8_t>(j + 1);
    const std::int32_t* above = pic.edges.ptr<std::int32_t>(j);
    std::int32_t* row = pic.edges.ptr<std::int32_t>(j + 1);
    std::int32_t run = 0;
    for (int i = 0; i < cols; ++i) {
      const std::uint8_t a = r0[i];
      run += (r0[i + 1] != a || r1[i] != a || r1[i + 1] != a) ? 1 : 0;
      row[i + 1] = above[i + 1] + run;
    }
  }
  return pic;
}

/// Bilinear sample (0..255) of the picture at continuous pixel-centre coordinates; -1 outside.
inline double sample(const cv::Mat& pic, double x, double y) {
  if (!(x >= 0.0 && y >= 0.0 && x <= pic.cols - 1.0 && y <= pic.rows - 1.0)) return -1.0;
  const int x0 = std::min(static_cast<int>(x), pic.cols - 2),
            y0 = std::min(static_cast<int>(y), pic.rows - 2);
  const double ax = x - x0, ay = y - y0;
  const std::uint8_t* r0 = pic.ptr<std::uint8_t>(y0);
  const std::uint8_t* r1 = pic.ptr<std::uint8_t>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
         ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

std::vector<double> gaussian_kernel(double sigma) {
  const int radius = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
  std::vector<double> k(2 * radius + 1);
  double sum = 0;
  for (int i = -radius; i <= radius; ++i)
    sum += k[i + radius] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& v : k) v /= sum;
  return k;
}

/// Separable Gaussian blur with replicated borders.
void blur(std::vector<double>& img, int w, int h, double sigma) {
  if (sigma <= 0) return;
  const auto k = gaussian_kernel(sigma);
  const int r = static_cast<int>(k.size() / 2);
  std::vector<double> tmp(img.size());
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      double s = 0;
      for (int i = -r; i <= r; ++i) s += k[i + r] * img[v * w + std::clamp(u + i, 0, w - 1)];
      tmp[v * w + u] = s;
    }
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      double s = 0;
      for (int i = -r; i <= r; ++i) s += k[i + r] * tmp[std::clamp(v + i, 0, h - 1) * w + u];
      img[v * w + u] = s;
    }
}

Eigen::Matrix3d random_rotation(Rng& rng, double stddev_rad) {
  const Eigen::Vector3d w(normal(rng, 0, stddev_rad), normal(rng, 0, stddev_rad),
                          normal(rng, 0, stddev_rad));
  if (w.norm() == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
}

Eigen::Vector3d random_unit(Rng& rng) {
  for (;;) {
    const Eigen::Vector3d v(normal(rng), normal(rng), normal(rng));
    if (v.norm() > 1e-6) return v.normalized();
  }
}

std::string frame_name(int k) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%03d", k);
  return buf;
}

double visible_fraction(const BoardSpec& board, const CameraModel& cam,
                        const Pose& T_camera_board) {
  int visible = 0;
  for (int id = 0; id < board.corner_count(); ++id) {
    const Eigen::Vector3d p = T_camera_board * board.corner_position(id);
    if (p.z() <= 0.05) continue;
    const Eigen::Vector2d uv = cam.project(p);
    if (uv.x() > 8 && uv.y() > 8 && uv.x() < cam.intrinsics.width - 9 &&
        uv.y() < cam.intrinsics.height - 9)
      ++visible;
  }
  return static_cast<double>(visible) / board.corner_count();
}

}  // namespace

BoardSpec default_synthetic_board() {
  BoardSpec b;
  b.type = BoardType::kCharuco;
  b.squares_x = 14;
  b.squares_y = 10;
  b.square_size = 0.02;
  b.marker_size = 0.015;
  b.dictionary = "DICT_4X4_100";
  return b;
}

Pose default_T_flange_camera() {
  Pose hand = Pose::Identity();
  hand.linear() = Eigen::AngleAxisd(-M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Pose cam = Pose::Identity();
  cam.translation() = Eigen::Vector3d(0.05, 0.0, 0.06);
  cam.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return hand * cam;
}

Image<std::uint8_t> render_board_view(const BoardSpec& board, const CameraModel& camera,
                                      const Pose& T_camera_board, const RenderOptions& o,
                                      Rng& rng) {
  board.validate();
  camera.intrinsics.validate();
  if (o.supersampling < 1 || o.supersampling > 8)
    throw InputError("render: supersampling must be in 1..8");
  const int w = camera.intrinsics.width, h = camera.intrinsics.height, f = o.supersampling;
  const double fx = camera.intrinsics.fx, fy = camera.intrinsics.fy;

  // Plane homography (normalised image coordinates <- board (X, Y, 1)) and its inverse.
  Eigen::Matrix3d H;
  H.col(0) = T_camera_board.linear().col(0);
  H.col(1) = T_camera_board.linear().col(1);
  H.col(2) = T_camera_board.translation();
  const Eigen::Matrix3d Hinv = H.inverse();

  // Picture resolution: finer than the supersampled image at the nearest board point.
  double zmin = 1e9;
  const Eigen::Vector2d size = board.size();
  for (double x : {0.0, size.x()})
    for (double y : {0.0, size.y()})
      zmin = std::min(zmin, (T_camera_board * Eigen::Vector3d(x, y, 0)).z());
  zmin = std::max(zmin, 0.05);
  const double needed_ppm = 1.25 * f * std::max(fx, fy) / zmin;
  const int square_px =
      std::clamp(16 * static_cast<int>(std::ceil(needed_ppm * board.square_size / 16.0)), 32, 512);
  const BoardPicture pic = make_picture(board, square_px);

  // Corner displacement field: an image-space offset per square corner (grid node), N(0, sigma) px.
  const int nx = board.squares_x + 1, ny = board.squares_y + 1;
  std::vector<double> nodes(2 * static_cast<std::size_t>(nx) * ny);
  for (double& d : nodes) d = normal(rng, 0.0, o.corner_noise_px);
  const double sq = board.square_size;
  const bool distorted = camera.has_distortion();
  const double cx = camera.intrinsics.cx, cy = camera.intrinsics.cy;
  const double h00 = Hinv(0, 0), h01 = Hinv(0, 1), h02 = Hinv(0, 2), h10 = Hinv(1, 0),
               h11 = Hinv(1, 1), h12 = Hinv(1, 2), h20 = Hinv(2, 0), h21 = Hinv(2, 1),
               h22 = Hinv(2, 2);
  const double pic_offset = pic.margin * pic.ppm - 0.5;

  // Image point (pu, pv) -> picture coordinates; false when the ray misses the board plane.
  auto to_picture = [&](double pu, double pv, double& x, double& y) {
    double mx, my;
    if (distorted) {
      const Eigen::Vector2d n = camera.undistort(Eigen::Vector2d(pu, pv));
      mx = n.x(), my = n.y();
    } else {
      mx = (pu - cx) / fx, my = (pv - cy) / fy;
    }
    double bz = h20 * mx + h21 * my + h22;
    if (bz <= 0) return false;
    const double X = (h00 * mx + h01 * my + h02) / bz, Y = (h10 * mx + h11 * my + h12) / bz;
    // Bilinear displacement at the board point, applied in the image.
    const double gx = std::clamp(X / sq, 0.0, nx - 1.0), gy = std::clamp(Y / sq, 0.0, ny - 1.0);
    const int i = std::min(static_cast<int>(gx), nx - 2),
              j = std::min(static_cast<int>(gy), ny - 2);
    const double ax = gx - i, ay = gy - j;
    const double* a = &nodes[2 * (j * nx + i)];
    const double* b = a + 2;
    const double* c = &nodes[2 * ((j + 1) * nx + i)];
    const double* d = c + 2;
    const double dx = (1 - ay) * ((1 - ax) * a[0] + ax * b[0]) + ay * ((1 - ax) * c[0] + ax * d[0]);
    const double dy = (1 - ay) * ((1 - ax) * a[1] + ax * b[1]) + ay * ((1 - ax) * c[1] + ax * d[1]);
    mx -= dx / fx, my -= dy / fy;
    bz = h20 * mx + h21 * my + h22;
    if (bz <= 0) return false;
    x = (h00 * mx + h01 * my + h02) / bz * pic.ppm + pic_offset;
    y = (h10 * mx + h11 * my + h12) / bz * pic.ppm + pic_offset;
    return true;
  };
  const double contrast = (o.white - o.black) / 255.0;
  auto grey = [&](double x, double y) {
    const double s = sample(pic.pixels, x, y);
    return s < 0 ? o.background : o.black + contrast * s;
  };

  // Only pixels near the board's image need sampling.
  int u_lo = w, u_hi = -1, v_lo = h, v_hi = -1;
  const double mg = pic.margin + 2 * board.square_size;
  bool all_in_front = true;
  for (double x : {-mg, size.x() + mg})
    for (double y : {-mg, size.y() + mg}) {
      const Eigen::Vector3d p = T_camera_board * Eigen::Vector3d(x, y, 0);
      if (p.z() <= 1e-3) {
        all_in_front = false;
        continue;
      }
      const Eigen::Vector2d uv = camera.project(p);
      u_lo = std::min(u_lo, static_cast<int>(std::floor(uv.x())) - 4);
      u_hi = std::max(u_hi, static_cast<int>(std::ceil(uv.x())) + 4);
      v_lo = std::min(v_lo, static_cast<int>(std::floor(uv.y())) - 4);
      v_hi = std::max(v_hi, static_cast<int>(std::ceil(uv.y())) + 4);
    }
  if (!all_in_front || distorted) {  // projections of the outline are not a safe bound
    u_lo = 0, u_hi = w - 1, v_lo = 0, v_hi = h - 1;
  }
  u_lo = std::max(u_lo, 0), v_lo = std::max(v_lo, 0), u_hi = std::min(u_hi, w - 1),
  v_hi = std::min(v_hi, h - 1);

  std::vector<double> img(static_cast<std::size_t>(w) * h, o.background);
  if (u_lo <= u_hi && v_lo <= v_hi) {
    // Picture coordinates of the pixel corners (u - 0.5, v - 0.5) over the box.
    const int gw = u_hi - u_lo + 2, gh = v_hi - v_lo + 2;
    std::vector<double> gx(static_cast<std::size_t>(gw) * gh), gy(gx.size());
    std::vector<std::uint8_t> gok(gx.size());
    for (int j = 0; j < gh; ++j)
      for (int i = 0; i < gw; ++i) {
        const std::size_t k = static_cast<std::size_t>(j) * gw + i;
        gok[k] = to_picture(u_lo + i - 0.5, v_lo + j - 0.5, gx[k], gy[k]) ? 1 : 0;
      }
    const double inv_ff = 1.0 / (f * f);
    const int pw = pic.pixels.cols, ph = pic.pixels.rows;
    for (int v = v_lo; v <= v_hi; ++v) {
      for (int u = u_lo; u <= u_hi; ++u) {
        const std::size_t k = static_cast<std::size_t>(v - v_lo) * gw + (u - u_lo);
        const std::size_t ks[4] = {k, k + 1, k + gw, k + gw + 1};
        bool ok = true;
        double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
        for (std::size_t c : ks) {
          ok = ok && gok[c];
          x0 = std::min(x0, gx[c]), x1 = std::max(x1, gx[c]), y0 = std::min(y0, gy[c]),
          y1 = std::max(y1, gy[c]);
        }
        double value = -1;
        if (ok) {
          if (x1 < -1 || y1 < -1 || x0 > pw || y0 > ph) {
            value = o.background;  // entirely off the picture
          } else {
            // Cells touched by the footprint (one cell of margin for the displacement field).
            const int ci0 = static_cast<int>(std::floor(x0)) - 1,
                      ci1 = static_cast<int>(std::floor(x1)) + 1;
            const int cj0 = static_cast<int>(std::floor(y0)) - 1,
                      cj1 = static_cast<int>(std::floor(y1)) + 1;
            if (ci0 >= 0 && cj0 >= 0 && ci1 < pw - 1 && cj1 < ph - 1) {
              const cv::Mat& E = pic.edges;
              const int n = E.at<std::int32_t>(cj1 + 1, ci1 + 1) -
                            E.at<std::int32_t>(cj0, ci1 + 1) - E.at<std::int32_t>(cj1 + 1, ci0) +
                            E.at<std::int32_t>(cj0, ci0);
              if (n == 0)
                value = grey(0.25 * (gx[ks[0]] + gx[ks[1]] + gx[ks[2]] + gx[ks[3]]),
                             0.25 * (gy[ks[0]] + gy[ks[1]] + gy[ks[2]] + gy[ks[3]]));
            }
          }
        }
        if (value <
            0) {  // an edge, the picture border or the horizon inside the pixel: supersample
          double acc = 0;
          for (int sv = 0; sv < f; ++sv)
            for (int su = 0; su < f; ++su) {
              double x, y;
              acc += to_picture(u + (su + 0.5) / f - 0.5, v + (sv + 0.5) / f - 0.5, x, y)
                         ? grey(x, y)
                         : o.background;
            }
          value = acc * inv_ff;
        }
        img[static_cast<std::size_t>(v) * w + u] = value;
      }
    }
  }
  blur(img, w, h, o.blur_sigma);
  Image<std::uint8_t> out(w, h);
  for (std::size_t i = 0; i < img.size(); ++i) {
    const double g = img[i] + (o.intensity_noise > 0 ? normal(rng, 0.0, o.intensity_noise) : 0.0);
    out.data[i] = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
  }
  return out;
}

SyntheticGroundTruth generate_synthetic_recording(const SyntheticOptions& o,
                                                  const std::string& dir) {
  o.board.validate("synthetic board");
  o.camera.intrinsics.validate();
  if (o.views < 3 || o.views > 1000)
    throw InputError("synthetic recording: views must be in 3..1000");
  if (o.corrupt < 0 || o.corrupt > o.views)
    throw InputError("synthetic recording: corrupt must be in 0..views");
  if (!(o.min_distance > 0 && o.max_distance >= o.min_distance))
    throw InputError("synthetic recording: need 0 < min_distance <= max_distance");
  if (!(o.pose_noise_mm >= 0 && o.pose_noise_deg >= 0 && o.render.corner_noise_px >= 0 &&
        o.render.intensity_noise >= 0 && o.intrinsics_error_px >= 0))
    throw InputError("synthetic recording: noise levels must be >= 0");
  if (!is_valid_pose(o.T_flange_camera))
    throw InputError("synthetic recording: T_flange_camera is not a rigid pose");

  SyntheticGroundTruth truth;
  truth.T_flange_camera = o.T_flange_camera;
  truth.camera = o.camera;
  truth.pixel_noise = o.render.corner_noise_px;
  truth.pose_noise_mm = o.pose_noise_mm;
  truth.pose_noise_deg = o.pose_noise_deg;
  truth.seed = o.seed;

  // Board face up on the table: board z (into the board) points down.
  Pose T_base_board = Pose::Identity();
  T_base_board.linear() =
      Eigen::AngleAxisd(deg_to_rad(o.board_yaw_deg), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector2d size = o.board.size();
  T_base_board.translation() =
      o.board_center - T_base_board.linear() * Eigen::Vector3d(size.x() / 2, size.y() / 2, 0);
  truth.T_base_board = T_base_board;

  Rng view_rng = make_rng(o.seed, "calib.views");
  Rng render_rng = make_rng(o.seed, "calib.render");
  Rng pose_rng = make_rng(o.seed, "calib.pose_noise");
  Rng corrupt_rng = make_rng(o.seed, "calib.corrupt");
  Rng intr_rng = make_rng(o.seed, "calib.intrinsics");
  const Pose X_inv = o.T_flange_camera.inverse();
  const Eigen::Vector3d shoulder(0.0, 0.0, 0.333);

  std::vector<Pose> camera_poses;
  for (int k = 0; k < o.views; ++k) {
    bool found = false;
    for (int attempt = 0; attempt < 2000 && !found; ++attempt) {
      const double az = deg_to_rad(o.min_azimuth_deg + (k + uniform(view_rng)) / o.views *
                                                           (o.max_azimuth_deg - o.min_azimuth_deg));
      // Elevations stratified too, decorrelated from azimuth by the golden-ratio sequence.
      const double el_frac =
          std::fmod(0.5 + k * 0.6180339887498949 + (uniform(view_rng) - 0.5) / o.views, 1.0);
      const double el =
          deg_to_rad(o.min_elevation_deg + (el_frac < 0 ? el_frac + 1 : el_frac) *
                                               (o.max_elevation_deg - o.min_elevation_deg));
      const double dist = uniform(view_rng, o.min_distance, o.max_distance);
      const double roll = deg_to_rad(uniform(view_rng, -o.max_roll_deg, o.max_roll_deg));
      const Eigen::Vector3d aim =
          o.board_center + Eigen::Vector3d(uniform(view_rng, -o.aim_jitter, o.aim_jitter),
                                           uniform(view_rng, -o.aim_jitter, o.aim_jitter), 0.0);
      Pose T_base_camera = hemisphere_view(aim, dist, az, el);
      T_base_camera.linear() = T_base_camera.linear() *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const Pose T_base_flange = T_base_camera * X_inv;
      if (o.reachable) {
        if (!o.reachable(T_base_flange)) continue;
      } else {
        const double r = (T_base_flange.translation() - shoulder).norm();
        if (r < 0.25 || r > 0.8 || T_base_flange.translation().z() < 0.05) continue;
      }
      // A chessboard is only detected whole.
      const double min_visible =
          o.board.type == BoardType::kChessboard ? 1.0 : o.min_visible_fraction;
      if (visible_fraction(o.board, o.camera, T_base_camera.inverse() * T_base_board) < min_visible)
        continue;
      camera_poses.push_back(T_base_camera);
      truth.T_base_flange.emplace_back(frame_name(k), T_base_flange);
      found = true;
    }
    if (!found)
      throw InfeasibleError(
          "synthetic recording: no reachable view with the board in the image for view " +
          std::to_string(k) + " (widen the distance/elevation/azimuth ranges)");
  }

  // Recorded poses: noise, then corruption of `corrupt` distinct frames.
  std::vector<std::pair<std::string, Pose>> recorded = truth.T_base_flange;
  for (auto& [id, T] : recorded) {
    Eigen::Vector3d dp(normal(pose_rng, 0, o.pose_noise_mm * 1e-3),
                       normal(pose_rng, 0, o.pose_noise_mm * 1e-3),
                       normal(pose_rng, 0, o.pose_noise_mm * 1e-3));
    const Eigen::Matrix3d dR = random_rotation(pose_rng, deg_to_rad(o.pose_noise_deg));
    T.translation() += dp;
    T.linear() = dR * T.linear();
  }
  std::vector<int> order(o.views);
  std::iota(order.begin(), order.end(), 0);
  for (int i = 0; i < o.corrupt; ++i) {
    const int j =
        i + static_cast<int>(uniform_index(corrupt_rng, static_cast<std::uint64_t>(o.views - i)));
    std::swap(order[i], order[j]);
  }
  std::vector<int> corrupted(order.begin(), order.begin() + o.corrupt);
  std::sort(corrupted.begin(), corrupted.end());
  for (int idx : corrupted) {
    Pose& T = recorded[idx].second;
    T.translation() += random_unit(corrupt_rng) * (o.corrupt_mm * 1e-3);
    T.linear() =
        Eigen::AngleAxisd(deg_to_rad(o.corrupt_deg), random_unit(corrupt_rng)).toRotationMatrix() *
        T.linear();
    truth.corrupted.push_back(recorded[idx].first);
  }

  CameraModel recorded_camera = o.camera;
  if (o.intrinsics_error_px > 0) {
    recorded_camera.intrinsics.fx += normal(intr_rng, 0, o.intrinsics_error_px);
    recorded_camera.intrinsics.fy += normal(intr_rng, 0, o.intrinsics_error_px);
    recorded_camera.intrinsics.cx += normal(intr_rng, 0, o.intrinsics_error_px);
    recorded_camera.intrinsics.cy += normal(intr_rng, 0, o.intrinsics_error_px);
  }

  const fs::path root(dir);
  std::error_code ec;
  fs::create_directories(root / "images", ec);
  if (ec) throw InputError(dir + ": cannot create the recording folder: " + ec.message());
  write_camera_yaml(recorded_camera, (root / "camera.yaml").string());
  write_board_yaml(o.board, (root / "board.yaml").string());
  write_poses_csv(recorded, (root / "poses.csv").string());
  for (std::size_t k = 0; k < camera_poses.size(); ++k) {
    const Pose T_camera_board = camera_poses[k].inverse() * T_base_board;
    Image<std::uint8_t> img =
        render_board_view(o.board, o.camera, T_camera_board, o.render, render_rng);
    const cv::Mat m(img.height, img.width, CV_8UC1, img.data.data());
    const std::string path = (root / "images" / (truth.T_base_flange[k].first + ".png")).string();
    if (!cv::imwrite(path, m, {cv::IMWRITE_PNG_COMPRESSION, 9}))
      throw InputError(path + ": cannot write image");
  }
  write_ground_truth_yaml(truth, (root / "ground_truth.yaml").string());
  return truth;
}

void write_ground_truth_yaml(const SyntheticGroundTruth& t, const std::string& path) {
  YAML::Emitter out;
  out << YAML::Comment(
      "Ground truth of a synthetic recording (nbvgrasp calibrate synth). The calibration "
      "never reads this file; tests and reports compare against it.");
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "nbvgrasp-calibration-ground-truth-1";
  out << YAML::Key << "seed" << YAML::Value << static_cast<unsigned long long>(t.seed);
  out << YAML::Key << "pixel_noise_px" << YAML::Value;
  detail::emit_double(out, t.pixel_noise);
  out << YAML::Key << "pose_noise_mm" << YAML::Value;
  detail::emit_double(out, t.pose_noise_mm);
  out << YAML::Key << "pose_noise_deg" << YAML::Value;
  detail::emit_double(out, t.pose_noise_deg);
  out << YAML::Key << "T_flange_camera" << YAML::Value << YAML::BeginMap;
  detail::emit_pose(out, t.T_flange_camera);
  out << YAML::EndMap;
  out << YAML::Key << "T_base_board" << YAML::Value << YAML::BeginMap;
  detail::emit_pose(out, t.T_base_board);
  out << YAML::EndMap;
  const auto& k = t.camera.intrinsics;
  out << YAML::Key << "camera" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "image_width" << YAML::Value << k.width;
  out << YAML::Key << "image_height" << YAML::Value << k.height;
  out << YAML::Key << "fx_fy_cx_cy" << YAML::Value;
  detail::emit_doubles(out, {k.fx, k.fy, k.cx, k.cy});
  out << YAML::Key << "distortion" << YAML::Value;
  detail::emit_doubles(out,
                       std::vector<double>(t.camera.distortion.begin(), t.camera.distortion.end()));
  out << YAML::EndMap;
  out << YAML::Key << "corrupted" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& c : t.corrupted) out << YAML::DoubleQuoted << c;
  out << YAML::EndSeq;
  out << YAML::Key << "T_base_flange" << YAML::Value << YAML::BeginSeq;
  for (const auto& [id, T] : t.T_base_flange) {
    const Eigen::Vector3d p = T.translation();
    const Eigen::Vector4d q = quat_xyzw(T);
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "frame" << YAML::Value << YAML::DoubleQuoted
        << id;
    out << YAML::Key << "position" << YAML::Value;
    detail::emit_doubles(out, {p.x(), p.y(), p.z()});
    out << YAML::Key << "quaternion_xyzw" << YAML::Value;
    detail::emit_doubles(out, {q[0], q[1], q[2], q[3]});
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  detail::write_text_file(path, std::string(out.c_str()) + "\n");
}

SyntheticGroundTruth load_ground_truth_yaml(const std::string& path) {
  using namespace detail;
  const YAML::Node root = load_yaml_file(path);
  const std::string format = as_string(require(root, "format", path), "format", path);
  if (format != "nbvgrasp-calibration-ground-truth-1")
    throw InputError(path + ": field 'format' is '" + format +
                     "', expected nbvgrasp-calibration-ground-truth-1");
  SyntheticGroundTruth t;
  try {
    t.seed = require(root, "seed", path).as<unsigned long long>();
  } catch (const YAML::Exception&) {
    throw InputError(path + ": field 'seed' must be a non-negative integer");
  }
  t.pixel_noise = as_double(require(root, "pixel_noise_px", path), "pixel_noise_px", path);
  t.pose_noise_mm = as_double(require(root, "pose_noise_mm", path), "pose_noise_mm", path);
  t.pose_noise_deg = as_double(require(root, "pose_noise_deg", path), "pose_noise_deg", path);
  t.T_flange_camera = read_pose(require(root, "T_flange_camera", path), "T_flange_camera", path);
  t.T_base_board = read_pose(require(root, "T_base_board", path), "T_base_board", path);
  const YAML::Node cam = require(root, "camera", path);
  t.camera.intrinsics.width = as_int(require(cam, "image_width", path), "camera.image_width", path);
  t.camera.intrinsics.height =
      as_int(require(cam, "image_height", path), "camera.image_height", path);
  const auto k = as_doubles(require(cam, "fx_fy_cx_cy", path), "camera.fx_fy_cx_cy", path);
  const auto d = as_doubles(require(cam, "distortion", path), "camera.distortion", path);
  if (k.size() != 4 || d.size() != 5)
    throw InputError(path + ": camera needs fx_fy_cx_cy[4] and distortion[5]");
  t.camera.intrinsics.fx = k[0];
  t.camera.intrinsics.fy = k[1];
  t.camera.intrinsics.cx = k[2];
  t.camera.intrinsics.cy = k[3];
  for (int i = 0; i < 5; ++i) t.camera.distortion[i] = d[i];
  const YAML::Node corrupted = require(root, "corrupted", path);
  if (!corrupted.IsSequence()) throw InputError(path + ": field 'corrupted' must be a list");
  for (const auto& c : corrupted) t.corrupted.push_back(c.as<std::string>());
  const YAML::Node flanges = require(root, "T_base_flange", path);
  if (!flanges.IsSequence()) throw InputError(path + ": field 'T_base_flange' must be a list");
  for (const auto& f : flanges)
    t.T_base_flange.emplace_back(as_string(require(f, "frame", path), "T_base_flange.frame", path),
                                 read_pose(f, "T_base_flange", path));
  return t;
}

}  // namespace nbvgrasp::calib
