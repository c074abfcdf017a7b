#pragma once

#include <optional>
#include <string>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/replay/recording.hpp"

namespace nbvgrasp::cli {

/// --candidates list|sample-ik|sample-all of replay and serve ("" = the recording's own source).
inline std::optional<replay::CandidateSource> parse_candidate_source(const std::string& text) {
  if (text.empty()) return std::nullopt;
  if (text == "list") return replay::CandidateSource::kList;
  if (text == "sample-ik") return replay::CandidateSource::kSampleIk;
  if (text == "sample-all") return replay::CandidateSource::kSampleAll;
  throw InputError("--candidates " + text + ": expected list, sample-ik or sample-all");
}

}  // namespace nbvgrasp::cli
