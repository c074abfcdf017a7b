#pragma once

#include <cstdint>
#include <random>
#include <string_view>

namespace nbvgrasp {

/// The one generator type used everywhere. Never seeded from time: every random choice in nbvgrasp
/// takes an Rng& derived from the trial seed, so the same seed gives the same bytes out.
using Rng = std::mt19937_64;

/// SplitMix64 finaliser: a well-mixed 64-bit hash of x.
std::uint64_t mix64(std::uint64_t x);

/// Seed of an independent stream: the same (seed, stream name) always gives the same value,
/// different names give decorrelated streams (e.g. "scene", "detector", "noise").
std::uint64_t derive_seed(std::uint64_t seed, std::string_view stream);

/// A generator for stream `stream` of `seed`.
Rng make_rng(std::uint64_t seed, std::string_view stream);

/// Uniform double in [lo, hi). Implemented here (not std::uniform_real_distribution) so that the
/// sequence does not depend on the standard library's distribution algorithms.
double uniform(Rng& rng, double lo = 0.0, double hi = 1.0);

/// Uniform integer in [0, n); n > 0. Unbiased (rejection sampling).
std::uint64_t uniform_index(Rng& rng, std::uint64_t n);

/// Standard normal sample (Box-Muller, library independent), scaled: mean + stddev * N(0, 1).
double normal(Rng& rng, double mean = 0.0, double stddev = 1.0);

/// Gamma(shape k, scale theta) sample (Marsaglia-Tsang), library independent. k > 0, theta > 0.
double gamma(Rng& rng, double shape, double scale);

}  // namespace nbvgrasp
