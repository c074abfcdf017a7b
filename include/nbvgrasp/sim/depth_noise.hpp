#pragma once

#include <string>
#include <vector>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/image.hpp"
#include "nbvgrasp/core/rng.hpp"

namespace nbvgrasp::sim {

/// Names accepted by apply_depth_noise: "none", "dex", "stereo".
std::vector<std::string> depth_noise_models();

/// Throws InputError listing the models when `model` is not one of depth_noise_models().
void check_depth_noise_model(const std::string& model);

/// Parameters of the noise models (defaults: VGN's dex model and a D435-like stereo model).
struct DepthNoiseParams {
  double dex_gamma_shape = 1000.0;  ///< k of the per-image multiplicative Gamma(k, theta) factor
  double dex_gamma_scale = 0.001;   ///< theta
  double dex_sigma = 0.005;         ///< std (m) of the additive field
  int dex_downsample = 4;  ///< the field is drawn at (h / 4) x (w / 4) and upsampled bilinearly
  double stereo_disparity_sigma = 0.08;  ///< px
  double stereo_baseline = 0.05;         ///< m
  double stereo_quantisation = 0.001;    ///< m
  double stereo_min_range = 0.2;         ///< m; true depth below this is no return
};

/// Adds noise to a rendered depth image in place. Pixels without return (0) stay 0 in every model.
///  - none:   unchanged (bit-identical).
///  - dex:    d' = g d + n(u, v), one g ~ Gamma(1000, 0.001) per image (mean 1, std 0.032), n drawn
///            N(0, 5 mm) on an (h/4) x (w/4) grid and bilinearly upsampled (cv::resize INTER_LINEAR
///            pixel mapping: src = (dst + 0.5) / 4 - 0.5, clamped at the border).
///  - stereo: d' = q(d + N(0, sigma_z)), sigma_z = d^2 * 0.08 px / (fx * 0.05 m), q rounds to 1 mm;
///            pixels whose true depth is below 0.2 m become 0.
/// Throws InputError for an unknown model (listing the models) or an image/intrinsics size
/// mismatch.
void apply_depth_noise(DepthImage& depth, const std::string& model, const PinholeIntrinsics& K,
                       Rng& rng, const DepthNoiseParams& params = {});

}  // namespace nbvgrasp::sim
