#include "nbvgrasp/perception/tsdf_volume.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <unordered_map>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/core/npy.hpp"

namespace nbvgrasp::perception {

TsdfVolume::TsdfVolume(const GridSpec& grid, double truncation_distance_m)
    : grid_(grid), truncation_(truncation_distance_m) {
  if (!(std::isfinite(truncation_distance_m) && truncation_distance_m > 0.0))
    throw InputError("tsdf: truncation distance must be positive and finite, got " +
                     std::to_string(truncation_distance_m));
  reset();
}

TsdfVolume::TsdfVolume(const Config& config)
    : TsdfVolume(config.grid(), config.tsdf.truncation_voxels * config.grid().voxel_size()) {}

void TsdfVolume::reset() {
  values_.assign(grid_.voxel_count(), 1.0f);
  weights_.assign(grid_.voxel_count(), 0.0f);
}

std::size_t TsdfVolume::observed_count() const {
  return static_cast<std::size_t>(
      std::count_if(weights_.begin(), weights_.end(), [](float w) { return w > 0.0f; }));
}

void TsdfVolume::integrate(const DepthImage& depth, const PinholeIntrinsics& K,
                           const Pose& T_world_camera, double max_depth) {
  K.validate();
  if (depth.width != K.width || depth.height != K.height ||
      depth.data.size() != static_cast<std::size_t>(K.width) * K.height)
    throw InputError("tsdf integrate: depth image is " + std::to_string(depth.width) + "x" +
                     std::to_string(depth.height) + " but the intrinsics are " +
                     std::to_string(K.width) + "x" + std::to_string(K.height));
  if (!is_valid_pose(T_world_camera, 1e-4))
    throw InputError("tsdf integrate: T_world_camera is not a finite rigid transform");
  if (!(max_depth > 0.0)) throw InputError("tsdf integrate: max_depth must be positive");

  // Camera coordinates of voxel centre (i, j, k) are base + i*ex + j*ey + k*ez: one affine map per
  // column, no matrix product per voxel.
  const Pose T_camera_world = T_world_camera.inverse();
  const Eigen::Matrix3d R = T_camera_world.linear();
  const double h = grid_.voxel_size();
  const Eigen::Vector3d base_d =
      T_camera_world * (grid_.origin() + Eigen::Vector3d::Constant(0.5 * h));
  const Eigen::Vector3f base = base_d.cast<float>();
  const Eigen::Vector3f ex = (R.col(0) * h).cast<float>();
  const Eigen::Vector3f ey = (R.col(1) * h).cast<float>();
  const Eigen::Vector3f ez = (R.col(2) * h).cast<float>();

  const int n = grid_.resolution();
  const int width = K.width;
  const int height = K.height;
  const float fw = static_cast<float>(width);
  const float fh = static_cast<float>(height);
  const float fx = static_cast<float>(K.fx);
  const float fy = static_cast<float>(K.fy);
  // Pixel centres sit at integer coordinates: nearest pixel = floor(u + 0.5).
  const float cxh = static_cast<float>(K.cx + 0.5);
  const float cyh = static_cast<float>(K.cy + 0.5);
  const float trunc = static_cast<float>(truncation_);
  const float inv_trunc = 1.0f / trunc;
  const float max_d = static_cast<float>(max_depth);
  const float* dimg = depth.data.data();

  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const Eigen::Vector3f col = base + static_cast<float>(i) * ex + static_cast<float>(j) * ey;
      const std::size_t offset = (static_cast<std::size_t>(i) * n + j) * n;
      float* __restrict vals = values_.data() + offset;
      float* __restrict wts = weights_.data() + offset;
      for (int k = 0; k < n; ++k) {
        const float fk = static_cast<float>(k);
        const float pz = col.z() + fk * ez.z();
        if (!(pz > 1e-6f)) continue;
        const float px = col.x() + fk * ez.x();
        const float py = col.y() + fk * ez.y();
        const float inv_z = 1.0f / pz;
        const float u = fx * px * inv_z + cxh;
        const float v = fy * py * inv_z + cyh;
        if (!(u >= 0.0f && v >= 0.0f && u < fw && v < fh)) continue;
        const float d =
            dimg[static_cast<std::size_t>(static_cast<int>(v)) * width + static_cast<int>(u)];
        if (!(d > 0.0f && d <= max_d)) continue;
        const float sdf = d - pz;
        if (sdf < -trunc) continue;
        const float tsdf = std::min(1.0f, sdf * inv_trunc);
        const float w = wts[k];
        const float w1 = w + 1.0f;
        vals[k] = (vals[k] * w + tsdf) / w1;
        wts[k] = w1;
      }
    }
  }
}

namespace {

// Centre coordinates of p (voxel i's centre at i) split into a base index and fractions, such that
// base and base + 1 are both inside [0, n-1]. False when p is outside the span of the centres.
bool cell_of(const GridSpec& grid, const Eigen::Vector3d& p, VoxelIndex* base,
             Eigen::Vector3d* frac) {
  const Eigen::Vector3d g = grid.to_grid(p) - Eigen::Vector3d::Constant(0.5);
  const int n = grid.resolution();
  if (n < 2) return false;
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(g[a])) return false;
    if (g[a] < 0.0 || g[a] > n - 1) return false;
    int i = static_cast<int>(std::floor(g[a]));
    if (i > n - 2) i = n - 2;  // exactly on the last centre
    (*base)[a] = i;
    (*frac)[a] = g[a] - i;
  }
  return true;
}

}  // namespace

std::optional<double> TsdfVolume::interpolate(const Eigen::Vector3d& p_world) const {
  VoxelIndex b;
  Eigen::Vector3d f;
  if (!cell_of(grid_, p_world, &b, &f)) return std::nullopt;
  double c[2][2][2];
  for (int dx = 0; dx < 2; ++dx)
    for (int dy = 0; dy < 2; ++dy)
      for (int dz = 0; dz < 2; ++dz) {
        const std::size_t idx = grid_.linear(b + VoxelIndex(dx, dy, dz));
        if (!(weights_[idx] > 0.0f)) return std::nullopt;
        c[dx][dy][dz] = values_[idx];
      }
  double acc = 0.0;
  for (int dx = 0; dx < 2; ++dx)
    for (int dy = 0; dy < 2; ++dy)
      for (int dz = 0; dz < 2; ++dz)
        acc += c[dx][dy][dz] * (dx ? f.x() : 1 - f.x()) * (dy ? f.y() : 1 - f.y()) *
               (dz ? f.z() : 1 - f.z());
  return acc;
}

std::optional<Eigen::Vector3d> TsdfVolume::gradient(const Eigen::Vector3d& p_world) const {
  VoxelIndex b;
  Eigen::Vector3d f;
  if (!cell_of(grid_, p_world, &b, &f)) return std::nullopt;
  double c[2][2][2];
  for (int dx = 0; dx < 2; ++dx)
    for (int dy = 0; dy < 2; ++dy)
      for (int dz = 0; dz < 2; ++dz) {
        const std::size_t idx = grid_.linear(b + VoxelIndex(dx, dy, dz));
        if (!(weights_[idx] > 0.0f)) return std::nullopt;
        c[dx][dy][dz] = values_[idx];
      }
  auto wgt = [](int bit, double t) { return bit ? t : 1.0 - t; };
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (int dy = 0; dy < 2; ++dy)
    for (int dz = 0; dz < 2; ++dz)
      g.x() += (c[1][dy][dz] - c[0][dy][dz]) * wgt(dy, f.y()) * wgt(dz, f.z());
  for (int dx = 0; dx < 2; ++dx)
    for (int dz = 0; dz < 2; ++dz)
      g.y() += (c[dx][1][dz] - c[dx][0][dz]) * wgt(dx, f.x()) * wgt(dz, f.z());
  for (int dx = 0; dx < 2; ++dx)
    for (int dy = 0; dy < 2; ++dy)
      g.z() += (c[dx][dy][1] - c[dx][dy][0]) * wgt(dx, f.x()) * wgt(dy, f.y());
  return g / grid_.voxel_size();
}

std::vector<float> TsdfVolume::vgn_grid() const {
  std::vector<float> out(values_.size(), 0.0f);
  for (std::size_t i = 0; i < values_.size(); ++i)
    if (weights_[i] > 0.0f && std::abs(values_[i]) < 0.98f) out[i] = 0.5f * (values_[i] + 1.0f);
  return out;
}

TriangleMesh TsdfVolume::extract_surface() const {
  TriangleMesh mesh;
  const int n = grid_.resolution();
  if (n < 2) return mesh;
  const std::uint64_t total = grid_.voxel_count();
  std::unordered_map<std::uint64_t, int> vertex_of_edge;

  // Cube corner c = dx + 2 dy + 4 dz. Six tetrahedra around the diagonal 0-7 (Kuhn triangulation);
  // neighbouring cubes split their shared faces along the same diagonal, so the surface is
  // watertight.
  static const int kTets[6][4] = {{0, 1, 3, 7}, {0, 3, 2, 7}, {0, 2, 6, 7},
                                  {0, 6, 4, 7}, {0, 4, 5, 7}, {0, 5, 1, 7}};
  std::array<std::uint64_t, 8> id;
  std::array<float, 8> s;
  std::array<Eigen::Vector3d, 8> pos;

  auto vertex = [&](int a, int b) -> int {
    // Crossing on the edge between cube corners a (value s[a]) and b, with s[a] and s[b] of
    // different signs (negative vs non-negative).
    const double t = static_cast<double>(s[a]) / (static_cast<double>(s[a]) - s[b]);
    std::uint64_t key;
    if (t <= 0.0) {
      key = id[a] * total + id[a];
    } else if (t >= 1.0) {
      key = id[b] * total + id[b];
    } else {
      key = std::min(id[a], id[b]) * total + std::max(id[a], id[b]);
    }
    auto it = vertex_of_edge.find(key);
    if (it != vertex_of_edge.end()) return it->second;
    const double tc = std::clamp(t, 0.0, 1.0);
    mesh.vertices.push_back(pos[a] + tc * (pos[b] - pos[a]));
    const int vi = static_cast<int>(mesh.vertices.size()) - 1;
    vertex_of_edge.emplace(key, vi);
    return vi;
  };
  auto emit = [&](int v0, int v1, int v2, const Eigen::Vector3d& toward_free) {
    if (v0 == v1 || v1 == v2 || v0 == v2) return;
    const Eigen::Vector3d nrm =
        (mesh.vertices[v1] - mesh.vertices[v0]).cross(mesh.vertices[v2] - mesh.vertices[v0]);
    if (nrm.dot(toward_free) >= 0.0)
      mesh.faces.push_back({v0, v1, v2});
    else
      mesh.faces.push_back({v0, v2, v1});
  };

  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j)
      for (int k = 0; k + 1 < n; ++k) {
        bool all_observed = true;
        bool any_neg = false;
        bool any_pos = false;
        for (int c = 0; c < 8 && all_observed; ++c) {
          const VoxelIndex v(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          const std::size_t idx = grid_.linear(v);
          if (!(weights_[idx] > 0.0f)) all_observed = false;
          id[c] = idx;
          s[c] = values_[idx];
          (s[c] < 0.0f ? any_neg : any_pos) = true;
        }
        if (!all_observed || !any_neg || !any_pos) continue;
        for (int c = 0; c < 8; ++c)
          pos[c] =
              grid_.voxel_center(VoxelIndex(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)));
        for (const auto& tet : kTets) {
          int neg[4], posi[4];
          int nn = 0, np = 0;
          for (int q = 0; q < 4; ++q) (s[tet[q]] < 0.0f ? neg[nn++] : posi[np++]) = tet[q];
          if (nn == 0 || np == 0) continue;
          Eigen::Vector3d cneg = Eigen::Vector3d::Zero(), cpos = Eigen::Vector3d::Zero();
          for (int q = 0; q < nn; ++q) cneg += pos[neg[q]];
          for (int q = 0; q < np; ++q) cpos += pos[posi[q]];
          const Eigen::Vector3d toward_free = cpos / np - cneg / nn;
          if (nn == 1) {
            emit(vertex(neg[0], posi[0]), vertex(neg[0], posi[1]), vertex(neg[0], posi[2]),
                 toward_free);
          } else if (np == 1) {
            emit(vertex(neg[0], posi[0]), vertex(neg[1], posi[0]), vertex(neg[2], posi[0]),
                 toward_free);
          } else {
            // Quad with corners on edges a-c, a-d, b-d, b-c (a, b negative; c, d positive).
            const int ac = vertex(neg[0], posi[0]);
            const int ad = vertex(neg[0], posi[1]);
            const int bd = vertex(neg[1], posi[1]);
            const int bc = vertex(neg[1], posi[0]);
            emit(ac, ad, bd, toward_free);
            emit(ac, bd, bc, toward_free);
          }
        }
      }
  return mesh;
}

std::vector<Eigen::Vector3d> TsdfVolume::surface_points() const {
  std::vector<Eigen::Vector3d> pts;
  const int n = grid_.resolution();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const VoxelIndex v(i, j, k);
        const std::size_t a = grid_.linear(v);
        if (!(weights_[a] > 0.0f)) continue;
        for (int axis = 0; axis < 3; ++axis) {
          VoxelIndex u = v;
          u[axis] += 1;
          if (u[axis] >= n) continue;
          const std::size_t b = grid_.linear(u);
          if (!(weights_[b] > 0.0f)) continue;
          const float sa = values_[a];
          const float sb = values_[b];
          if ((sa < 0.0f) == (sb < 0.0f)) continue;
          const double t = static_cast<double>(sa) / (static_cast<double>(sa) - sb);
          const Eigen::Vector3d pa = grid_.voxel_center(v);
          pts.push_back(pa + t * (grid_.voxel_center(u) - pa));
        }
      }
  return pts;
}

void TsdfVolume::write_surface_ply(const std::string& path) const {
  write_ply(path, extract_surface());
}

void TsdfVolume::write_point_cloud_ply(const std::string& path) const {
  nbvgrasp::write_point_cloud_ply(path, surface_points());
}

void TsdfVolume::write_npy(const std::string& prefix) const {
  const std::size_t n = static_cast<std::size_t>(grid_.resolution());
  nbvgrasp::write_npy(prefix + "_tsdf.npy", values_, {n, n, n});
  nbvgrasp::write_npy(prefix + "_weight.npy", weights_, {n, n, n});
}

void TsdfVolume::write_vgn_npy(const std::string& path) const {
  const std::size_t n = static_cast<std::size_t>(grid_.resolution());
  nbvgrasp::write_npy(path, vgn_grid(), {n, n, n});
}

}  // namespace nbvgrasp::perception
