// libFuzzer target: lines of the serve protocol (docs/REPLAY.md). Every line must get exactly one
// reply that is a JSON object of a known type, and no error reply may change the map.

#include <cstdint>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "fuzz_util.hpp"
#include "nbvgrasp/replay/pipeline.hpp"
#include "nbvgrasp/replay/serve.hpp"

namespace {

nbvgrasp::replay::ServeSession& session() {
  using namespace nbvgrasp;
  static replay::ServeSession* s = [] {
    replay::ServeOptions o;
    o.setup.config.tsdf.resolution = 16;  // small map: valid frames stay cheap
    o.setup.config.planner.num_candidates = 4;
    o.setup.target_class = "mug";
    o.setup.candidates = replay::sample_candidates(o.setup.config, false, "");
    o.intrinsics = PinholeIntrinsics{8, 6, 6.0, 6.0, 3.5, 2.5};
    o.base_dir = fuzz::scratch_dir();
    return new replay::ServeSession(o);
  }();
  return *s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  replay::ServeSession& s = session();
  std::istringstream lines(std::string(reinterpret_cast<const char*>(data), size));
  for (std::string line; std::getline(lines, line);) {
    const replay::FrameReport before = s.session().pipeline().report();
    const int errors = s.errors();
    const std::string reply = s.handle_line(line);
    if (reply.empty()) continue;
    const nlohmann::json j = nlohmann::json::parse(reply);  // throws (a finding) if not JSON
    fuzz::require(j.is_object() && j.contains("type"), "reply is an object with a type");
    const std::string type = j["type"];
    fuzz::require(
        type == "result" || type == "error" || type == "status" || type == "reset" || type == "bye",
        "known reply type");
    if (type == "error") {
      fuzz::require(s.errors() == errors + 1, "one error per bad line");
      const replay::FrameReport after = s.session().pipeline().report();
      fuzz::require(
          after.tsdf_hash == before.tsdf_hash && after.semantic_hash == before.semantic_hash,
          "an error leaves the map unchanged");
    }
    if (s.done()) {
      // A quit ends the stream; start a fresh state for the next input.
      s.session().reset();
      break;
    }
  }
  return 0;
}
