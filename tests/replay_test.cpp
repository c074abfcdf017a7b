// Replay of recorded RGB-D sequences: the project's recording layout (writer and reader round
// trip, replay from disk = the pipeline on the same frames in memory), the TUM RGB-D layout on a
// sequence generated with the renderer, trajectory interpolation, and the readers' errors.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/loop/active_grasp_planner.hpp"
#include "nbvgrasp/replay/image_codec.hpp"
#include "nbvgrasp/replay/recording.hpp"
#include "nbvgrasp/replay/session.hpp"
#include "replay_test_util.hpp"

namespace nbvgrasp {
namespace {

namespace fs = std::filesystem;
using replay::CandidateSource;

std::string temp_dir(const std::string& name) {
  std::string pattern = (fs::temp_directory_path() / ("replay-test-" + name + "-XXXXXX")).string();
  if (!mkdtemp(pattern.data())) std::abort();
  return pattern;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream is(text);
  for (std::string l; std::getline(is, l);)
    if (!l.empty()) out.push_back(l);
  return out;
}

const test::RenderedSequence& sequence() {
  static const test::RenderedSequence seq = test::render_sequence(5);
  return seq;
}

// Writes the rendered frames as a recording (every other frame a tick, the last one a tick).
std::string write_recording(const Config& config,
                            const std::vector<planning::ViewCandidate>& candidates) {
  const std::string dir = temp_dir("rec");
  replay::RecordingWriter writer(dir);
  replay::RecordingMeta meta;
  meta.target_class = sequence().target_class;
  meta.camera.intrinsics = sequence().intrinsics;
  meta.candidate_source = CandidateSource::kList;
  meta.candidates = candidates;
  meta.seed = 7;
  writer.write_meta(meta, config);
  for (std::size_t i = 0; i < sequence().frames.size(); ++i)
    writer.write_frame(static_cast<int>(i), sequence().frames[i].observation,
                       sequence().frames[i].detections,
                       i % 2 == 0 || i + 1 == sequence().frames.size());
  return dir;
}

TEST(ReplayRecording, WriterAndReaderRoundTripBitExact) {
  const Config config = test::small_config();
  const auto candidates = replay::sample_candidates(config, false, NBVGRASP_TEST_DATA_DIR);
  ASSERT_FALSE(candidates.empty());
  const std::string dir = write_recording(config, candidates);
  const replay::Sequence seq = replay::load_sequence(dir);
  EXPECT_EQ(seq.layout, "nbvgrasp");
  EXPECT_EQ(seq.meta.target_class, sequence().target_class);
  EXPECT_EQ(seq.meta.seed, 7u);
  ASSERT_EQ(seq.meta.candidates.size(), candidates.size());
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    EXPECT_EQ(seq.meta.candidates[i].index, candidates[i].index);
    EXPECT_TRUE(seq.meta.candidates[i].T_world_camera.matrix() ==
                candidates[i].T_world_camera.matrix());
  }
  EXPECT_EQ(to_yaml(load_config(seq.meta.config_path)), to_yaml(config));
  ASSERT_EQ(seq.frames.size(), sequence().frames.size());
  for (std::size_t i = 0; i < seq.frames.size(); ++i) {
    const replay::LoadedFrame f = replay::load_frame(seq, seq.frames[i]);
    const auto& original = sequence().frames[i];
    EXPECT_EQ(seq.frames[i].tick, i % 2 == 0 || i + 1 == seq.frames.size());
    EXPECT_TRUE(f.observation.depth.data == original.observation.depth.data) << "frame " << i;
    EXPECT_TRUE(f.observation.rgb.data == original.observation.rgb.data) << "frame " << i;
    EXPECT_TRUE(f.observation.T_world_camera.matrix() ==
                original.observation.T_world_camera.matrix());
    ASSERT_EQ(f.detections.size(), original.detections.size());
    for (std::size_t k = 0; k < f.detections.size(); ++k) {
      EXPECT_EQ(f.detections[k].class_name, original.detections[k].class_name);
      EXPECT_EQ(f.detections[k].confidence, original.detections[k].confidence);
      EXPECT_TRUE(f.detections[k].mask.data == original.detections[k].mask.data);
    }
  }
}

// The replay of a recording gives, line for line, what the pipeline gives on the same frames held
// in memory (maps, gains, chosen views, grasps), and the same bytes on a second run.
TEST(ReplayRecording, ReplayFromDiskEqualsPipelineInMemory) {
  const Config config = test::small_config();
  const auto candidates = replay::sample_candidates(config, false, NBVGRASP_TEST_DATA_DIR);
  const std::string dir = write_recording(config, candidates);
  const replay::Sequence seq = replay::load_sequence(dir);

  replay::SessionSetup setup = replay::setup_for(seq, load_config(seq.meta.config_path), "",
                                                 std::nullopt, NBVGRASP_TEST_DATA_DIR);
  EXPECT_EQ(setup.seed, 7u);
  replay::Session memory(setup);
  std::string expected;
  for (std::size_t i = 0; i < sequence().frames.size(); ++i) {
    const replay::StepResult step = memory.process(sequence().frames[i], seq.frames[i].tick);
    expected += memory.to_json(step, seq.frames[i].id, seq.frames[i].timestamp) + "\n";
  }
  std::ostringstream first, second;
  replay::ReplayOptions options;
  options.out_dir = temp_dir("out");
  const replay::ReplaySummary summary = replay::run_replay(seq, setup, options, first);
  replay::run_replay(seq, setup, replay::ReplayOptions(), second);
  EXPECT_EQ(first.str(), expected);
  EXPECT_EQ(second.str(), expected);
  EXPECT_EQ(summary.frames, 5);
  EXPECT_EQ(summary.ticks, 3);

  const auto lines = lines_of(expected);
  ASSERT_EQ(lines.size(), 5u);
  const auto last = nlohmann::json::parse(lines.back());
  EXPECT_GT(last["map"]["observed_voxels"].get<int>(), 1000);
  EXPECT_GT(last["map"]["target_voxels"].get<int>(), 0);
  EXPECT_TRUE(last["tick"].get<bool>());
  ASSERT_TRUE(last.contains("policy"));
  // The "table" detection of frame 0 is not the target class: recorded, not fused.
  const auto first_line = nlohmann::json::parse(lines.front());
  EXPECT_EQ(first_line["detections"]["given"].get<int>(),
            first_line["detections"]["target"].get<int>() + 1);
  const std::string decision = last["policy"]["decision"];
  EXPECT_TRUE(decision.rfind("move", 0) == 0 || decision.rfind("grasp", 0) == 0 ||
              decision.rfind("abort", 0) == 0)
      << decision;
  if (decision.rfind("move", 0) == 0) {
    EXPECT_FALSE(last["policy"]["next_view"].is_null());
    EXPECT_EQ(last["policy"]["gains"].size(), candidates.size());
  }
  // The first tick always plans (a window of 2 cannot be met by one view).
  const auto first_policy = first_line["policy"];
  EXPECT_EQ(first_policy["decision"].get<std::string>().rfind("move", 0), 0u);
  ASSERT_EQ(first_policy["gains"].size(), candidates.size());
  EXPECT_TRUE(first_policy["gains"][0].is_number());
  for (const char* f :
       {"replay.jsonl", "map_surface.ply", "map_points.ply", "map_tsdf.npy", "map_weight.npy",
        "semantic_voxels.ply", "semantic_labels.npy", "views.ply", "strip.png"})
    EXPECT_TRUE(fs::exists(fs::path(options.out_dir) / f)) << f;
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The simulated trial drives loop::ActiveGraspPlanner frame by frame; a recording of the same
// frames replays to the same maps (byte-identical .npy), the same decisions, targets x_d and gains.
TEST(ReplayRecording, ReplayEqualsTheLoopPlannerOnTheSameFrames) {
  const Config config = test::small_config();
  const auto candidates = replay::sample_candidates(config, false, NBVGRASP_TEST_DATA_DIR);
  const std::string dir = write_recording(config, candidates);
  const replay::Sequence seq = replay::load_sequence(dir);

  loop::ActiveGraspPlanner planner(config, sequence().target_class, 7);
  planner.set_candidates(candidates);
  std::vector<loop::TickResult> ticks;
  for (std::size_t i = 0; i < sequence().frames.size(); ++i) {
    const auto& f = sequence().frames[i];
    std::vector<perception::Detection> target;  // what the trial's prompted detector returns
    for (const auto& d : f.detections)
      if (d.class_name == sequence().target_class) target.push_back(d);
    planner.integrate(f.observation, target);
    if (seq.frames[i].tick) ticks.push_back(planner.tick(f.observation.T_world_camera));
  }
  const std::string expected_maps = temp_dir("planner");
  planner.tsdf().write_npy(expected_maps + "/map");
  planner.semantic().write_npy(expected_maps + "/semantic");

  const replay::SessionSetup setup = replay::setup_for(seq, load_config(seq.meta.config_path), "",
                                                       std::nullopt, NBVGRASP_TEST_DATA_DIR);
  replay::ReplayOptions options;
  options.out_dir = temp_dir("replayed");
  std::ostringstream out;
  replay::run_replay(seq, setup, options, out);
  for (const char* f :
       {"map_tsdf.npy", "map_weight.npy", "semantic_labels.npy", "semantic_confidence.npy"})
    EXPECT_EQ(file_bytes(options.out_dir + "/" + f), file_bytes(expected_maps + "/" + f)) << f;

  std::size_t k = 0;
  for (const std::string& line : lines_of(out.str())) {
    const auto j = nlohmann::json::parse(line);
    if (!j["tick"].get<bool>()) continue;
    ASSERT_LT(k, ticks.size());
    const loop::TickResult& r = ticks[k++];
    const auto& p = j["policy"];
    std::string decision = loop::to_string(r.decision);
    if (!r.reason.empty()) decision += ": " + r.reason;
    EXPECT_EQ(p["decision"], decision);
    EXPECT_EQ(p["view"], r.tick);
    EXPECT_EQ(p["grasp_candidates"], r.grasp_candidates);
    EXPECT_EQ(static_cast<int>(p["valid_grasps"].size()), r.valid_grasps);
    EXPECT_EQ(p["stability"]["support"], r.stability_support);
    if (r.decision == loop::TickResult::Decision::kMove) {
      EXPECT_EQ(p["next_view"]["candidate"], candidates[static_cast<std::size_t>(r.target)].index);
    }
    ASSERT_EQ(p["gains"].size(), r.gains.size());
    for (std::size_t c = 0; c < r.gains.size(); ++c) {
      if (std::isnan(r.gains[c])) {
        EXPECT_TRUE(p["gains"][c].is_null());
      } else {
        EXPECT_EQ(p["gains"][c].get<double>(), r.gains[c]);
      }
    }
  }
  EXPECT_EQ(k, ticks.size());
}

// Recorded joints reach the reachability hook; frames without joints keep every eq. 6 grasp.
TEST(ReplayRecording, RecordedJointsFeedTheReachabilityCheck) {
  const Config config = test::small_config();
  const std::string dir = temp_dir("joints");
  replay::RecordingWriter writer(dir);
  replay::RecordingMeta meta;
  meta.target_class = sequence().target_class;
  meta.camera.intrinsics = sequence().intrinsics;
  meta.candidate_source = CandidateSource::kSampleAll;
  writer.write_meta(meta, config);
  const planning::Joints q = (planning::Joints() << 0.1, -0.2, 0.3, -2.0, 0.0, 1.9, 0.7).finished();
  for (int i = 0; i < 2; ++i)
    writer.write_frame(i, sequence().frames[static_cast<std::size_t>(i)].observation,
                       sequence().frames[static_cast<std::size_t>(i)].detections, true,
                       i == 0 ? std::optional<planning::Joints>(q) : std::nullopt);
  const replay::Sequence seq = replay::load_sequence(dir);
  ASSERT_TRUE(seq.frames[0].joints);
  EXPECT_TRUE(*seq.frames[0].joints == q);
  EXPECT_FALSE(seq.frames[1].joints);
  replay::SessionSetup setup =
      replay::setup_for(seq, config, "", std::nullopt, NBVGRASP_TEST_DATA_DIR);
  std::vector<planning::Joints> seen;
  setup.reachability = [&seen](const planning::Joints& joints,
                               const perception::TsdfVolume&) -> replay::GraspReachability {
    seen.push_back(joints);
    return [](const std::vector<grasp::Grasp>&) { return std::vector<grasp::Grasp>(); };
  };
  std::ostringstream out;
  replay::run_replay(seq, setup, replay::ReplayOptions(), out);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_TRUE(seen[0] == q);
  const auto first = nlohmann::json::parse(lines_of(out.str())[0]);
  EXPECT_TRUE(first["policy"]["valid_grasps"].empty());
}

TEST(ReplayRecording, FlangePosesUseTheHandEyeCalibration) {
  const Config config = test::small_config();
  const std::string dir = temp_dir("flange");
  replay::RecordingWriter writer(dir);
  replay::RecordingMeta meta;
  meta.target_class = sequence().target_class;
  meta.camera.intrinsics = sequence().intrinsics;
  meta.candidate_source = CandidateSource::kSampleAll;
  writer.write_meta(meta, config);
  writer.write_frame(0, sequence().frames[0].observation, sequence().frames[0].detections, true);
  // Rewrite the pose as a flange pose: T_base_flange = T_base_camera * T_flange_camera^-1.
  Pose T_flange_camera = Pose::Identity();
  T_flange_camera.translation() << 0.05, -0.02, 0.04;
  T_flange_camera.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::ifstream in(fs::path(dir) / "frames.jsonl");
  nlohmann::json line = nlohmann::json::parse(in);
  in.close();
  line.erase("T_base_camera");
  const Pose T_base_flange =
      sequence().frames[0].observation.T_world_camera * T_flange_camera.inverse();
  line["T_base_flange"] = {{"matrix", replay::pose_matrix(T_base_flange)}};
  write_text((fs::path(dir) / "frames.jsonl").string(), line.dump() + "\n");
  const replay::Sequence seq = replay::load_sequence(dir);
  EXPECT_EQ(seq.frames[0].pose_frame, replay::PoseFrame::kFlange);
  EXPECT_THROW(replay::load_frame(seq, seq.frames[0]), InputError);
  const replay::LoadedFrame f = replay::load_frame(seq, seq.frames[0], T_flange_camera);
  EXPECT_TRUE(f.observation.T_world_camera.isApprox(sequence().frames[0].observation.T_world_camera,
                                                    1e-12));
}

TEST(ReplayRecording, ReaderErrorsNameTheFileAndField) {
  const std::string dir = temp_dir("bad");
  const std::string camera = R"("camera_info": {"image_width": 640, "image_height": 480,
      "camera_matrix": {"rows": 3, "cols": 3, "data": [384.2, 0, 319.5, 0, 384.2, 236.4, 0, 0, 1]},
      "distortion_model": "none", "distortion_coefficients": {"rows": 1, "cols": 5, "data": [0, 0, 0, 0, 0]}})";
  const auto expect_error = [&](const std::string& meta, const std::string& frames,
                                const std::string& needle) {
    write_text(dir + "/meta.json", meta);
    write_text(dir + "/frames.jsonl", frames);
    try {
      replay::load_sequence(dir);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string good_meta =
      R"({"format": "nbvgrasp-recording", "version": 1, "target_class": "mug", )" + camera + "}";
  const std::string good_frame =
      R"({"id": "a", "depth": "a.png", "T_base_camera": {"position": [0.5, 0, 0.5], "quaternion": [1, 0, 0, 0]}})";
  // The good pair loads.
  write_text(dir + "/meta.json", good_meta);
  write_text(dir + "/frames.jsonl", good_frame + "\n");
  EXPECT_EQ(replay::load_sequence(dir).frames.size(), 1u);
  expect_error(R"({"format": "nbvgrasp-recording", "version": 1, "colour": 1, )" + camera + "}",
               good_frame, "unknown field 'colour'");
  expect_error(R"({"format": "nbvgrasp-recording", "version": 2, )" + camera + "}", good_frame,
               "version");
  expect_error(R"({"format": "nbvgrasp-recording", "version": 1})", good_frame, "camera_info");
  expect_error(
      good_meta,
      R"({"id": "a", "depth": "a.png", "T_base_camera": {"position": [0.5, 0, 0.5], "quaternion": [1, 0, 0, 0.1]}})",
      "frames.jsonl:1: T_base_camera: quaternion");
  expect_error(
      good_meta,
      R"({"id": "../x", "depth": "a.png", "T_base_camera": {"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}})",
      "field 'id'");
  expect_error(
      good_meta,
      R"({"id": "a", "depth": "a.png", "T_base_camera": {"matrix": [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}})",
      "not a rigid transform");
  expect_error(good_meta, R"({"id": "a", "depth": "a.png"})", "exactly one of");
  expect_error(good_meta, good_frame + "\n" + good_frame, "duplicate frame id");
  expect_error(good_meta, "{oops", "frames.jsonl:1: not valid JSON");
  // A depth image of the wrong size is named with both sizes.
  write_text(dir + "/meta.json", good_meta);
  write_text(dir + "/frames.jsonl", good_frame + "\n");
  DepthImage small(320, 240, 0.5f);
  std::ofstream(dir + "/a.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(replay::encode_depth_png(small, 1000).data()),
             static_cast<std::streamsize>(replay::encode_depth_png(small, 1000).size()));
  const replay::Sequence seq = replay::load_sequence(dir);
  try {
    replay::load_frame(seq, seq.frames[0]);
    ADD_FAILURE() << "no size error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("320 x 240"), std::string::npos) << e.what();
  }
}

// A TUM RGB-D sequence generated from the renderer: depth PNGs at 5000 units per metre, a 30 Hz
// trajectory that the depth stamps fall between, rgb.txt / depth.txt, detections per frame.
TEST(ReplayTum, ReadsAGeneratedSequence) {
  const std::string dir = temp_dir("tum");
  fs::create_directories(dir + "/rgb");
  fs::create_directories(dir + "/depth");
  fs::create_directories(dir + "/detections");
  const auto& seq = sequence();
  calib::CameraModel cam;
  cam.intrinsics = seq.intrinsics;
  calib::write_camera_yaml(cam, dir + "/camera_info.yaml");
  std::ofstream depth_txt(dir + "/depth.txt"), rgb_txt(dir + "/rgb.txt"),
      gt(dir + "/groundtruth.txt");
  depth_txt << "# depth maps\n# file: 'generated'\n# timestamp filename\n";
  rgb_txt << "# color images\n# timestamp filename\n";
  gt << "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n";
  gt.precision(17);
  const double t0 = 1305031102.0;
  std::vector<double> stamps;
  for (std::size_t i = 0; i < seq.frames.size(); ++i) {
    const double t = t0 + 0.6 * static_cast<double>(i);  // 0.6 s apart: ticks at frames 0, 2, 4
    stamps.push_back(t);
    std::ostringstream name;
    name.precision(6);
    name << std::fixed << t;
    const auto& f = seq.frames[i];
    const auto depth_png = replay::encode_depth_png(f.observation.depth, 5000.0);
    std::ofstream(dir + "/depth/" + name.str() + ".png", std::ios::binary)
        .write(reinterpret_cast<const char*>(depth_png.data()),
               static_cast<std::streamsize>(depth_png.size()));
    const auto rgb_png = replay::encode_rgb_png(f.observation.rgb);
    std::ofstream(dir + "/rgb/" + name.str() + ".png", std::ios::binary)
        .write(reinterpret_cast<const char*>(rgb_png.data()),
               static_cast<std::streamsize>(rgb_png.size()));
    depth_txt << name.str() << " depth/" << name.str() << ".png\n";
    rgb_txt << std::fixed << (t + 0.004) << " rgb/" << name.str() << ".png\n";
    nlohmann::json dets = nlohmann::json::array();
    for (std::size_t k = 0; k < f.detections.size(); ++k) {
      const std::string mask = name.str() + ".mask" + std::to_string(k) + ".png";
      const auto png = replay::encode_mask_png(f.detections[k].mask);
      std::ofstream(dir + "/detections/" + mask, std::ios::binary)
          .write(reinterpret_cast<const char*>(png.data()),
                 static_cast<std::streamsize>(png.size()));
      dets.push_back({{"class", f.detections[k].class_name},
                      {"confidence", f.detections[k].confidence},
                      {"mask", mask}});
    }
    write_text(dir + "/detections/" + name.str() + ".detections.json", dets.dump());
    // Trajectory samples 10 ms before and after the depth stamp, so the reader interpolates.
    for (double dt : {-0.01, 0.01}) {
      const Pose& T = f.observation.T_world_camera;
      const Eigen::Vector4d q = quat_xyzw(T);
      gt << std::fixed << (t + dt) << " " << T.translation().x() << " " << T.translation().y()
         << " " << T.translation().z() << " " << q[0] << " " << q[1] << " " << q[2] << " " << q[3]
         << "\n";
    }
  }
  depth_txt.close();
  rgb_txt.close();
  gt.close();

  const replay::Sequence tum = replay::load_sequence(dir);
  EXPECT_EQ(tum.layout, "tum");
  EXPECT_EQ(tum.meta.depth_scale, 5000.0);
  EXPECT_TRUE(tum.meta.has_camera);
  ASSERT_EQ(tum.frames.size(), seq.frames.size());
  for (std::size_t i = 0; i < tum.frames.size(); ++i) {
    EXPECT_EQ(tum.frames[i].tick, i % 2 == 0) << i;
    EXPECT_FALSE(tum.frames[i].rgb_path.empty());
    const replay::LoadedFrame f = replay::load_frame(tum, tum.frames[i]);
    const auto& truth = seq.frames[i].observation;
    EXPECT_TRUE(f.observation.T_world_camera.isApprox(truth.T_world_camera, 1e-6));
    double worst = 0.0;
    for (std::size_t p = 0; p < truth.depth.data.size(); ++p)
      if (truth.depth.data[p] > 0 && truth.depth.data[p] < 13.0)
        worst =
            std::max(worst, std::abs(double(f.observation.depth.data[p]) - truth.depth.data[p]));
    EXPECT_LE(worst, 0.5 / 5000.0 + 1e-6);
    EXPECT_EQ(f.detections.size(), seq.frames[i].detections.size());
  }
  // Without the detections folder the frames have none; a scale file overrides 5000.
  fs::rename(dir + "/detections", dir + "/masks");
  write_text(dir + "/depth_scale.txt", "1000\n");
  const replay::Sequence plain = replay::load_sequence(dir);
  EXPECT_EQ(plain.meta.depth_scale, 1000.0);
  EXPECT_TRUE(plain.frames[0].detections_path.empty());
  fs::remove(dir + "/depth_scale.txt");
  fs::rename(dir + "/masks", dir + "/detections");

  // Replayed: the map grows, the target is labelled, every tick plans.
  Config config = test::small_config();
  const replay::SessionSetup setup =
      replay::setup_for(tum, config, seq.target_class, std::nullopt, NBVGRASP_TEST_DATA_DIR);
  EXPECT_EQ(setup.candidates.size(), 16u);  // sample-all: TUM cameras are on no known arm
  std::ostringstream out;
  const replay::ReplaySummary summary =
      replay::run_replay(tum, setup, replay::ReplayOptions(), out);
  EXPECT_EQ(summary.frames, 5);
  EXPECT_EQ(summary.ticks, 3);
  const auto lines = lines_of(out.str());
  ASSERT_EQ(lines.size(), 5u);
  const auto last = nlohmann::json::parse(lines.back());
  EXPECT_GT(last["map"]["observed_voxels"].get<int>(), 1000);
  EXPECT_GT(last["map"]["target_voxels"].get<int>(), 0);

  // A frame whose stamp lies outside the trajectory is skipped and noted.
  std::ofstream(dir + "/depth.txt", std::ios::app)
      << std::fixed << (t0 + 100.0) << " depth/missing.png\n";
  const replay::Sequence longer = replay::load_sequence(dir);
  EXPECT_EQ(longer.frames.size(), seq.frames.size());
  ASSERT_FALSE(longer.notes.empty());
  EXPECT_NE(longer.notes.back().find("missing"), std::string::npos);
}

TEST(ReplayTum, TrajectoryInterpolationAndErrors) {
  const std::string dir = temp_dir("traj");
  write_text(dir + "/gt.txt", "# comment\n1.0 0 0 0 0 0 0 1\n2.0 1 2 3 0 0 0.7071 0.7071\n");
  const auto traj = replay::read_tum_trajectory(dir + "/gt.txt");
  ASSERT_EQ(traj.size(), 2u);
  const auto mid = replay::interpolate_trajectory(traj, 1.5, 2.0);
  ASSERT_TRUE(mid);
  EXPECT_TRUE(mid->translation().isApprox(Eigen::Vector3d(0.5, 1.0, 1.5)));
  EXPECT_NEAR(Eigen::AngleAxisd(mid->rotation()).angle(), M_PI / 4, 1e-3);
  EXPECT_FALSE(replay::interpolate_trajectory(traj, 0.5, 2.0));
  EXPECT_FALSE(replay::interpolate_trajectory(traj, 1.5, 0.5));  // gap of 1 s > 0.5 s
  EXPECT_TRUE(replay::interpolate_trajectory(traj, 2.0, 0.5));   // exact sample
  const auto bad = [&](const std::string& text, const std::string& needle) {
    write_text(dir + "/bad.txt", text);
    try {
      replay::read_tum_trajectory(dir + "/bad.txt");
      ADD_FAILURE() << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  bad("1.0 0 0 0 0 0 0\n", "bad.txt:1: expected 'timestamp tx ty tz qx qy qz qw'");
  bad("1.0 0 0 0 0 0 0 2\n", "norm");
  bad("1.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n", "bad.txt:2: timestamps must increase");
  bad("1.0 0 nan 0 0 0 0 1\n", "not a finite number");
  write_text(dir + "/assoc.txt",
             "1.0 rgb/a.png 1.01 depth/a.png\n2.0 depth/b.png 2.01 rgb/b.png\n");
  const auto assoc = replay::read_tum_associations(dir + "/assoc.txt");
  ASSERT_EQ(assoc.size(), 2u);
  EXPECT_EQ(assoc[1].second.path, "depth/b.png");
  EXPECT_EQ(assoc[1].first.path, "rgb/b.png");
}

TEST(ReplayCli, ReplaysARecordingAndFailsWithOneLine) {
  const Config config = test::small_config();
  const auto candidates = replay::sample_candidates(config, false, NBVGRASP_TEST_DATA_DIR);
  const std::string dir = write_recording(config, candidates);
  const std::string out = temp_dir("cli");
  const auto r = test::run_cli("--json replay " + dir + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(lines_of(r.output).size(), 5u);
  EXPECT_TRUE(fs::exists(out + "/replay.jsonl"));
  EXPECT_TRUE(fs::exists(out + "/semantic_voxels.ply"));
  const auto bad = test::run_cli("replay " + out);  // a folder that is no recording
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_EQ(lines_of(bad.output).size(), 1u) << bad.output;
  EXPECT_NE(bad.output.find("neither a recording"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace nbvgrasp
