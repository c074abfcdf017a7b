#include "nbvgrasp/perception/tsdf_volume.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_map>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/perception/trilinear_sampler.hpp"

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

namespace {

// Integration of one voxel column (fixed i, j; k = 0..n-1) in three passes, so that the projection
// and the update run 4 voxels at a time without branches: (1) nearest pixel of every voxel centre,
// (2) gather of the depth samples, (3) running average. The SSE2 and scalar paths perform the same
// IEEE operations in the same order (no FMA), so they give identical bits.
struct ColumnKernel {
  float fx, fy, cxh, cyh, fw, fh, width, trunc, inv_trunc, max_d;
  Eigen::Vector3f ez;

  // Voxels that do not project into the image get pixel 0 and depth z = +inf, so sdf = -inf and
  // pass 3 leaves them alone.
  void project_scalar(const Eigen::Vector3f& col, int k, int* pix, float* zk) const {
    const float fk = static_cast<float>(k);
    const float pz = col.z() + fk * ez.z();
    const float px = col.x() + fk * ez.x();
    const float py = col.y() + fk * ez.y();
    const float inv_z = 1.0f / std::max(pz, kMinZ);
    const float u = fx * px * inv_z + cxh;
    const float v = fy * py * inv_z + cyh;
    const bool inside = pz > kMinZ && u >= 0.0f && v >= 0.0f && u < fw && v < fh;
    const float uf = static_cast<float>(static_cast<int>(std::min(std::max(u, 0.0f), fw - 1.0f)));
    const float vf = static_cast<float>(static_cast<int>(std::min(std::max(v, 0.0f), fh - 1.0f)));
    pix[k] = inside ? static_cast<int>(vf * width + uf) : 0;
    zk[k] = inside ? pz : std::numeric_limits<float>::infinity();
  }

  void update_scalar(int k, const float* dk, const float* zk, float* vals, float* wts) const {
    const float d = dk[k];
    const float sdf = d - zk[k];
    // Invalid depth (0, NaN, beyond max_depth) and voxels far behind the surface are not updated.
    if (!(d > 0.0f && d <= max_d && sdf >= -trunc)) return;
    const float tsdf = std::min(1.0f, sdf * inv_trunc);
    const float w = wts[k];
    const float w1 = w + 1.0f;
    vals[k] = (vals[k] * w + tsdf) / w1;
    wts[k] = w1;
  }

  void run(const Eigen::Vector3f& col, int n, const float* dimg, int* pix, float* zk, float* dk,
           float* vals, float* wts) const {
    int k = 0;
#if defined(__SSE2__)
    const __m128 zero = _mm_setzero_ps();
    const __m128 one = _mm_set1_ps(1.0f);
    const __m128 min_z = _mm_set1_ps(kMinZ);
    const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
    const __m128 vfx = _mm_set1_ps(fx), vfy = _mm_set1_ps(fy), vcx = _mm_set1_ps(cxh),
                 vcy = _mm_set1_ps(cyh);
    const __m128 vfw = _mm_set1_ps(fw), vfh = _mm_set1_ps(fh);
    const __m128 vfw1 = _mm_set1_ps(fw - 1.0f), vfh1 = _mm_set1_ps(fh - 1.0f),
                 vwidth = _mm_set1_ps(width);
    const __m128 c0x = _mm_set1_ps(col.x()), c0y = _mm_set1_ps(col.y()), c0z = _mm_set1_ps(col.z());
    const __m128 ezx = _mm_set1_ps(ez.x()), ezy = _mm_set1_ps(ez.y()), ezz = _mm_set1_ps(ez.z());
    const __m128 lane = _mm_set_ps(3.0f, 2.0f, 1.0f, 0.0f);
    for (; k + 4 <= n; k += 4) {
      const __m128 fk = _mm_add_ps(_mm_set1_ps(static_cast<float>(k)), lane);
      const __m128 pz = _mm_add_ps(c0z, _mm_mul_ps(fk, ezz));
      const __m128 px = _mm_add_ps(c0x, _mm_mul_ps(fk, ezx));
      const __m128 py = _mm_add_ps(c0y, _mm_mul_ps(fk, ezy));
      const __m128 inv_z = _mm_div_ps(one, _mm_max_ps(pz, min_z));
      const __m128 u = _mm_add_ps(_mm_mul_ps(_mm_mul_ps(vfx, px), inv_z), vcx);
      const __m128 v = _mm_add_ps(_mm_mul_ps(_mm_mul_ps(vfy, py), inv_z), vcy);
      __m128 inside = _mm_cmpgt_ps(pz, min_z);
      inside = _mm_and_ps(inside, _mm_cmpge_ps(u, zero));
      inside = _mm_and_ps(inside, _mm_cmpge_ps(v, zero));
      inside = _mm_and_ps(inside, _mm_cmplt_ps(u, vfw));
      inside = _mm_and_ps(inside, _mm_cmplt_ps(v, vfh));
      const __m128 uf = _mm_cvtepi32_ps(_mm_cvttps_epi32(_mm_min_ps(_mm_max_ps(u, zero), vfw1)));
      const __m128 vf = _mm_cvtepi32_ps(_mm_cvttps_epi32(_mm_min_ps(_mm_max_ps(v, zero), vfh1)));
      const __m128 idx = _mm_and_ps(inside, _mm_add_ps(_mm_mul_ps(vf, vwidth), uf));  // 0 outside
      _mm_storeu_si128(reinterpret_cast<__m128i*>(pix + k), _mm_cvttps_epi32(idx));
      _mm_storeu_ps(zk + k, _mm_or_ps(_mm_and_ps(inside, pz), _mm_andnot_ps(inside, inf)));
    }
    for (int q = k; q < n; ++q) project_scalar(col, q, pix, zk);
    for (int q = 0; q < n; ++q) dk[q] = dimg[pix[q]];
    const __m128 vmax_d = _mm_set1_ps(max_d), vneg_trunc = _mm_set1_ps(-trunc),
                 vinv_trunc = _mm_set1_ps(inv_trunc);
    k = 0;
    for (; k + 4 <= n; k += 4) {
      const __m128 d = _mm_loadu_ps(dk + k);
      const __m128 sdf = _mm_sub_ps(d, _mm_loadu_ps(zk + k));
      __m128 update = _mm_cmpgt_ps(d, zero);
      update = _mm_and_ps(update, _mm_cmple_ps(d, vmax_d));
      update = _mm_and_ps(update, _mm_cmpge_ps(sdf, vneg_trunc));
      const __m128 tsdf = _mm_min_ps(_mm_mul_ps(sdf, vinv_trunc), one);
      const __m128 w = _mm_loadu_ps(wts + k);
      const __m128 old = _mm_loadu_ps(vals + k);
      const __m128 w1 = _mm_add_ps(w, one);
      const __m128 avg = _mm_div_ps(_mm_add_ps(_mm_mul_ps(old, w), tsdf), w1);
      _mm_storeu_ps(vals + k, _mm_or_ps(_mm_and_ps(update, avg), _mm_andnot_ps(update, old)));
      _mm_storeu_ps(wts + k, _mm_or_ps(_mm_and_ps(update, w1), _mm_andnot_ps(update, w)));
    }
    for (int q = k; q < n; ++q) update_scalar(q, dk, zk, vals, wts);
#else
    for (int q = 0; q < n; ++q) project_scalar(col, q, pix, zk);
    for (int q = 0; q < n; ++q) dk[q] = dimg[pix[q]];
    for (int q = 0; q < n; ++q) update_scalar(q, dk, zk, vals, wts);
#endif
  }

  static constexpr float kMinZ = 1e-6f;
};

}  // namespace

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

  ColumnKernel kernel;
  kernel.fx = fx;
  kernel.fy = fy;
  kernel.cxh = cxh;
  kernel.cyh = cyh;
  kernel.fw = fw;
  kernel.fh = fh;
  kernel.width = static_cast<float>(width);
  kernel.trunc = trunc;
  kernel.inv_trunc = inv_trunc;
  kernel.max_d = max_d;
  kernel.ez = ez;
  std::vector<int> pixel(n + 4);
  std::vector<float> zs(n + 4), ds(n + 4);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const Eigen::Vector3f col = base + static_cast<float>(i) * ex + static_cast<float>(j) * ey;
      const std::size_t offset = (static_cast<std::size_t>(i) * n + j) * n;
      kernel.run(col, n, dimg, pixel.data(), zs.data(), ds.data(), values_.data() + offset,
                 weights_.data() + offset);
    }
  }
}

namespace {

// The sampler's cell of p when all 8 surrounding centres exist (no clamping) and are observed.
bool observed_cell(const GridSpec& grid, const std::vector<float>& weights,
                   const TrilinearSampler& sampler, const Eigen::Vector3d& p, int* base,
                   double* f) {
  if (grid.resolution() < 2 || !p.allFinite()) return false;
  bool clamped = false;
  if (!sampler.cell(p, base, f, &clamped) || clamped) return false;
  for (int c = 0; c < 8; ++c)
    if (!(weights[sampler.lin(base[0] + (c & 1), base[1] + ((c >> 1) & 1),
                              base[2] + ((c >> 2) & 1))] > 0.0f))
      return false;
  return true;
}

}  // namespace

std::optional<double> TsdfVolume::interpolate(const Eigen::Vector3d& p_world) const {
  const TrilinearSampler sampler(grid_);
  int base[3];
  double f[3];
  if (!observed_cell(grid_, weights_, sampler, p_world, base, f)) return std::nullopt;
  return sampler.interpolate(values_.data(), base, f);
}

std::optional<Eigen::Vector3d> TsdfVolume::gradient(const Eigen::Vector3d& p_world) const {
  const TrilinearSampler sampler(grid_);
  int base[3];
  double f[3];
  if (!observed_cell(grid_, weights_, sampler, p_world, base, f)) return std::nullopt;
  return sampler.central_gradient(values_.data(), weights_.data(), base, f);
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
