// libFuzzer target: a recording's meta.json and frames.jsonl lines (docs/REPLAY.md). The input is
// the meta.json text, optionally followed by a line "--frames--" and frames.jsonl lines; each part
// is parsed on its own (parse_meta, parse_frame_line) and then loaded as a folder (load_recording).

#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/replay/recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  static const char kSeparator[] = "\n--frames--\n";
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::size_t sep = input.find(kSeparator);
  const std::string meta = input.substr(0, sep);
  const std::string frames =
      sep == std::string::npos ? "" : input.substr(sep + std::strlen(kSeparator));
  const std::string dir = fuzz::scratch_dir();
  try {
    const replay::RecordingMeta m = replay::parse_meta(meta, "meta.json", dir);
    fuzz::require(!m.camera.has_distortion(), "distortion is rejected");
    fuzz::require(m.camera.intrinsics.width > 0 && m.camera.intrinsics.height > 0,
                  "positive image size");
    fuzz::require(m.depth_scale > 0, "positive depth scale");
    for (const auto& c : m.candidates)
      fuzz::require(is_valid_pose(c.T_world_camera, 1e-6), "candidate pose");
    fuzz::require(m.candidate_source == replay::CandidateSource::kList || m.candidates.empty(),
                  "candidates only with a list");
    if (m.given_box) fuzz::require(!m.given_box->empty(), "given box is not empty");
  } catch (const Error&) {
  }
  std::istringstream lines(frames);
  for (std::string line; std::getline(lines, line);) {
    try {
      const replay::RecordedFrame f = replay::parse_frame_line(line, "frames.jsonl:1", dir);
      fuzz::require(!f.id.empty() && f.id.find('/') == std::string::npos && f.id != "..",
                    "safe frame id");
      fuzz::require(is_valid_pose(f.pose, 1e-6), "frame pose is a rigid transform");
      fuzz::require(!f.depth_path.empty(), "depth path");
    } catch (const Error&) {
    }
  }
  fuzz::write_input("meta.json", reinterpret_cast<const std::uint8_t*>(meta.data()), meta.size());
  fuzz::write_input("frames.jsonl", reinterpret_cast<const std::uint8_t*>(frames.data()),
                    frames.size());
  try {
    const replay::Sequence s = replay::load_recording(dir);
    fuzz::require(!s.frames.empty(), "a loaded recording has frames");
  } catch (const Error&) {
  }
  return 0;
}
