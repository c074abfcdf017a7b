#include "nbvgrasp/replay/session.hpp"

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <ostream>

#include <nlohmann/json.hpp>

#include "json_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/loop/arm_reachability.hpp"
#include "nbvgrasp/loop/map_pictures.hpp"
#include "nbvgrasp/records/trial_record.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::replay {
namespace {

using Clock = std::chrono::steady_clock;
using ordered_json = nlohmann::ordered_json;

std::string hex(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016" PRIx64, v);
  return buf;
}

ordered_json grasp_json(const grasp::Grasp& g) {
  ordered_json j = records::pose_json(g.pose);
  j["width"] = g.width;
  j["quality"] = g.quality;
  return j;
}

ordered_json box_json(const VoxelBox& b) { return ordered_json(detail::box_to_json(b)); }

}  // namespace

Session::Session(const SessionSetup& setup)
    : setup_(setup), pipeline_(setup.config, setup.target_class, setup.seed) {
  pipeline_.set_candidates(setup.candidates);
  if (setup.given_box) pipeline_.set_given_box(*setup.given_box);
}

StepResult Session::process(const LoadedFrame& frame, bool tick) {
  StepResult step;
  const auto start = Clock::now();
  step.map = pipeline_.integrate(frame.observation, frame.detections);
  step.integrate_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  step.frame = frames_++;
  step.T_base_camera = frame.observation.T_world_camera;
  if (!tick) return step;
  GraspReachability reachable;
  if (setup_.reachability && frame.joints)
    reachable = setup_.reachability(*frame.joints, pipeline_.tsdf());
  step.tick = pipeline_.tick(frame.observation.T_world_camera, reachable);
  tick_poses_.push_back(frame.observation.T_world_camera);
  last_decision_ = step.tick->decision;
  if (step.tick->grasp && !decided_grasp_) decided_grasp_ = step.tick->grasp;
  const RgbImage& rgb = frame.observation.rgb;
  if (!rgb.empty()) {
    // Strip tile (paper Fig. 7, as the trial's): RGB at half size, fused target detections tinted.
    std::vector<perception::Detection> target;
    for (const auto& d : frame.detections)
      if (d.class_name == setup_.target_class) target.push_back(d);
    RgbImage tile = loop::strip_tile(rgb, target, setup_.config.detector.confidence_threshold);
    if (strip_tiles_.empty() ||
        (strip_tiles_.front().width == tile.width && strip_tiles_.front().height == tile.height))
      strip_tiles_.push_back(std::move(tile));
  }
  return step;
}

std::string Session::to_json(const StepResult& step, const std::string& id, double timestamp,
                             const std::string& type) const {
  ordered_json j;
  if (!type.empty()) j["type"] = type;
  j["frame"] = step.frame;
  j["id"] = id;
  j["timestamp"] = timestamp;
  j["tick"] = step.tick.has_value();
  j["camera"] = records::pose_json(step.T_base_camera);
  const FrameReport& m = step.map;
  j["detections"] = {
      {"given", m.detections}, {"target", m.target_detections}, {"fused", m.fused_detections}};
  j["map"] = {{"observed_voxels", m.observed_voxels}, {"semantic_voxels", m.semantic_voxels},
              {"target_voxels", m.target_voxels},     {"b_t", box_json(m.b_t)},
              {"tsdf_hash", hex(m.tsdf_hash)},        {"semantic_hash", hex(m.semantic_hash)}};
  if (step.tick) {
    const TickReport& t = *step.tick;
    ordered_json tj;
    tj["view"] = t.view;
    tj["grasp_candidates"] = t.grasp_candidates;
    ordered_json valid = ordered_json::array();
    for (const auto& g : t.valid) valid.push_back(grasp_json(g));
    tj["valid_grasps"] = valid;
    tj["stability"] = {{"support", t.stability_support},
                       {"window", t.stability_window},
                       {"stable", t.stable},
                       {"candidate", t.stability_candidate ? grasp_json(*t.stability_candidate)
                                                           : ordered_json(nullptr)}};
    ordered_json gains = ordered_json::array();
    const auto& cands = pipeline_.candidates();
    for (std::size_t i = 0; i < t.gains.size(); ++i)
      gains.push_back(std::isnan(t.gains[i]) ? ordered_json(nullptr) : ordered_json(t.gains[i]));
    tj["gains"] = gains;
    if (t.chosen >= 0) {
      const auto& c = cands[static_cast<std::size_t>(t.chosen)];
      ordered_json nv = records::pose_json(c.T_world_camera);
      nv["candidate"] = c.index;
      nv["q"] = std::vector<double>(c.q.data(), c.q.data() + 7);
      tj["next_view"] = nv;
    } else {
      tj["next_view"] = nullptr;
    }
    tj["decision"] = t.decision;
    tj["grasp"] = t.grasp ? grasp_json(*t.grasp) : ordered_json(nullptr);
    if (setup_.timing)
      tj["timing"] = {{"integrate_ms", step.integrate_ms},
                      {"grasp_ms", t.grasp_ms},
                      {"policy_ms", t.policy_ms}};
    j["policy"] = tj;
  } else if (setup_.timing) {
    j["timing"] = {{"integrate_ms", step.integrate_ms}};
  }
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void Session::write_pictures(const std::string& dir) const {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create the output folder: " + ec.message());
  loop::MapPictures pictures;
  pictures.tsdf = &pipeline_.tsdf();
  pictures.semantic = &pipeline_.semantic();
  for (const auto& c : pipeline_.candidates()) pictures.candidates.push_back(c.T_world_camera);
  pictures.views = tick_poses_;
  if (decided_grasp_)
    pictures.grasp = loop::PictureGrasp{decided_grasp_->pose, decided_grasp_->width};
  pictures.strip_tiles = strip_tiles_;
  loop::write_map_pictures(dir, pictures);
}

void Session::reset() {
  pipeline_.reset();
  frames_ = 0;
  tick_poses_.clear();
  strip_tiles_.clear();
  decided_grasp_.reset();
  last_decision_.clear();
}

SessionSetup setup_for(const Sequence& sequence, Config config, const std::string& target_class,
                       const std::optional<CandidateSource>& candidates,
                       const std::string& data_dir, const std::optional<std::uint64_t>& seed) {
  SessionSetup s;
  // The information gain casts rays through the real camera's pixels.
  config.camera.intrinsics = sequence.meta.camera.intrinsics;
  config.validate();
  s.target_class = target_class.empty() ? sequence.meta.target_class : target_class;
  if (s.target_class.empty())
    throw InputError(sequence.dir + ": the recording names no target class: pass --target CLASS");
  s.seed = seed ? *seed : sequence.meta.seed;
  const CandidateSource source = candidates ? *candidates : sequence.meta.candidate_source;
  if (source == CandidateSource::kList) {
    if (sequence.meta.candidate_source != CandidateSource::kList)
      throw InputError(sequence.dir +
                       ": the recording lists no candidate views (use sample-ik or sample-all)");
    s.candidates = sequence.meta.candidates;
  } else {
    s.candidates = sample_candidates(config, source == CandidateSource::kSampleIk, data_dir);
  }
  s.given_box = sequence.meta.given_box;
  // Frames that carry the arm's joints get the trial's grasp reachability check, so that a recorded
  // trial replays to the same valid grasps; the Panda is the robot of the data folder.
  const bool has_joints = std::any_of(sequence.frames.begin(), sequence.frames.end(),
                                      [](const RecordedFrame& f) { return f.joints.has_value(); });
  if (has_joints) {
    auto panda = std::make_shared<const robot::PandaModel>(
        robot::load_robot_description(data_dir + "/robots/panda.yaml"));
    auto check = std::make_shared<const loop::ArmGraspReachability>(*panda, config.execution);
    s.reachability = [panda, check](const planning::Joints& q,
                                    const perception::TsdfVolume& map) -> GraspReachability {
      return [panda, check, q, &map](const std::vector<grasp::Grasp>& valid) {
        return (*check)(q, valid, &map);
      };
    };
  }
  s.config = std::move(config);
  return s;
}

ReplaySummary run_replay(const Sequence& sequence, const SessionSetup& setup,
                         const ReplayOptions& options, std::ostream& out) {
  const auto start = Clock::now();
  Session session(setup);
  std::ofstream file;
  if (!options.out_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options.out_dir, ec);
    if (ec)
      throw InputError(options.out_dir + ": cannot create the output folder: " + ec.message());
    const std::string path = (std::filesystem::path(options.out_dir) / "replay.jsonl").string();
    file.open(path, std::ios::trunc);
    if (!file) throw InputError(path + ": cannot open for writing");
  }
  ReplaySummary summary;
  for (const RecordedFrame& f : sequence.frames) {
    const LoadedFrame loaded = load_frame(sequence, f, options.T_flange_camera);
    StepResult step;
    try {
      step = session.process(loaded, f.tick);
    } catch (const InputError& e) {
      throw InputError("frame " + f.id + ": " + e.what());
    }
    const std::string line = session.to_json(step, f.id, f.timestamp);
    out << line << "\n";
    if (file.is_open()) file << line << "\n";
    ++summary.frames;
    if (step.tick) {
      ++summary.ticks;
      summary.last_decision = step.tick->decision;
    }
  }
  out << std::flush;
  if (file.is_open()) {
    file.flush();
    if (!file) throw InputError(options.out_dir + "/replay.jsonl: write failed (disk full?)");
    session.write_pictures(options.out_dir);
  }
  summary.grasp = session.decided_grasp();
  summary.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return summary;
}

}  // namespace nbvgrasp::replay
