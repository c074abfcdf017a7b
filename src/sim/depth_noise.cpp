#include "nbvgrasp/sim/depth_noise.hpp"

#include <algorithm>
#include <cmath>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::sim {
namespace {

// Bilinear source coordinate of destination pixel `dst` when upsampling n_src -> n_dst samples,
// with the pixel-centre mapping of cv::resize(INTER_LINEAR): index i0 and the weight of i0 + 1.
void bilinear_source(int dst, int n_dst, int n_src, int* i0, float* frac) {
  double s = (dst + 0.5) * static_cast<double>(n_src) / n_dst - 0.5;
  if (s < 0) s = 0;
  int i = static_cast<int>(std::floor(s));
  double t = s - i;
  if (i >= n_src - 1) {
    i = n_src - 1;
    t = 0;
  }
  *i0 = i;
  *frac = static_cast<float>(t);
}

void apply_dex(DepthImage& depth, Rng& rng, const DepthNoiseParams& p) {
  const double factor = gamma(rng, p.dex_gamma_shape, p.dex_gamma_scale);
  const int gw = std::max(1, depth.width / p.dex_downsample);
  const int gh = std::max(1, depth.height / p.dex_downsample);
  std::vector<float> field(static_cast<std::size_t>(gw) * gh);
  for (auto& x : field) x = static_cast<float>(normal(rng, 0.0, p.dex_sigma));
  std::vector<int> col0(depth.width);
  std::vector<float> col_t(depth.width);
  for (int u = 0; u < depth.width; ++u) bilinear_source(u, depth.width, gw, &col0[u], &col_t[u]);
  for (int v = 0; v < depth.height; ++v) {
    int r0;
    float rt;
    bilinear_source(v, depth.height, gh, &r0, &rt);
    const int r1 = std::min(r0 + 1, gh - 1);
    const float* row0 = &field[static_cast<std::size_t>(r0) * gw];
    const float* row1 = &field[static_cast<std::size_t>(r1) * gw];
    for (int u = 0; u < depth.width; ++u) {
      float& d = depth.at(u, v);
      if (!(d > 0)) continue;
      const int c0 = col0[u], c1 = std::min(c0 + 1, gw - 1);
      const float t = col_t[u];
      const float top = row0[c0] + t * (row0[c1] - row0[c0]);
      const float bottom = row1[c0] + t * (row1[c1] - row1[c0]);
      d = static_cast<float>(d * factor) + top + rt * (bottom - top);
    }
  }
}

void apply_stereo(DepthImage& depth, const PinholeIntrinsics& K, Rng& rng,
                  const DepthNoiseParams& p) {
  const double k = p.stereo_disparity_sigma / (K.fx * p.stereo_baseline);
  for (float& d : depth.data) {
    if (!(d > 0)) continue;
    const double z = d;
    if (z < p.stereo_min_range) {
      d = 0.0f;
      continue;
    }
    const double noisy = normal(rng, z, k * z * z);
    const double q = std::round(noisy / p.stereo_quantisation) * p.stereo_quantisation;
    d = q > 0 ? static_cast<float>(q) : 0.0f;
  }
}

}  // namespace

std::vector<std::string> depth_noise_models() { return {"none", "dex", "stereo"}; }

void check_depth_noise_model(const std::string& model) {
  for (const auto& m : depth_noise_models())
    if (m == model) return;
  throw InputError("unknown depth noise model '" + model + "'; expected one of: none, dex, stereo");
}

void apply_depth_noise(DepthImage& depth, const std::string& model, const PinholeIntrinsics& K,
                       Rng& rng, const DepthNoiseParams& params) {
  check_depth_noise_model(model);
  if (model == "none") return;
  if (depth.width != K.width || depth.height != K.height)
    throw InputError("depth noise: image is " + std::to_string(depth.width) + "x" +
                     std::to_string(depth.height) + " but the intrinsics are " +
                     std::to_string(K.width) + "x" + std::to_string(K.height));
  if (model == "dex")
    apply_dex(depth, rng, params);
  else
    apply_stereo(depth, K, rng, params);
}

}  // namespace nbvgrasp::sim
