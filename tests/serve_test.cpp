// `serve`: a scripted session of JSON lines (inline base64 PNGs and file paths), one error line per
// bad message (malformed JSON, wrong image size, non-unit quaternion, unknown class, unknown type)
// with the map unchanged, status / reset / quit, and the executable on stdin.

#include <gtest/gtest.h>

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/replay/image_codec.hpp"
#include "nbvgrasp/replay/serve.hpp"
#include "replay_test_util.hpp"

namespace nbvgrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const test::RenderedSequence& sequence() {
  static const test::RenderedSequence seq = test::render_sequence(3);
  return seq;
}

json pose_json(const Pose& T) {
  const Eigen::Vector4d q = quat_xyzw(T);
  return {{"position", {T.translation().x(), T.translation().y(), T.translation().z()}},
          {"quaternion", {q[0], q[1], q[2], q[3]}}};
}

// A frame message with everything inline.
json frame_message(const replay::LoadedFrame& f, const std::string& id, bool tick = true) {
  json m;
  m["type"] = "frame";
  m["id"] = id;
  m["tick"] = tick;
  m["depth"] = {
      {"png_base64", replay::encode_base64(replay::encode_depth_png(f.observation.depth, 1000.0))}};
  m["T_base_camera"] = pose_json(f.observation.T_world_camera);
  json dets = json::array();
  for (const auto& d : f.detections)
    if (d.class_name != "table")
      dets.push_back(
          {{"class", d.class_name},
           {"confidence", d.confidence},
           {"mask", {{"png_base64", replay::encode_base64(replay::encode_mask_png(d.mask))}}}});
  m["detections"] = dets;
  return m;
}

replay::ServeOptions options() {
  replay::ServeOptions o;
  o.setup.config = test::small_config();
  o.setup.target_class = sequence().target_class;
  o.setup.candidates = replay::sample_candidates(o.setup.config, false, NBVGRASP_TEST_DATA_DIR);
  o.intrinsics = sequence().intrinsics;
  return o;
}

TEST(Serve, AnswersAScriptedSessionAndSurvivesBadMessages) {
  replay::ServeSession serve(options());
  std::vector<json> replies;
  const auto send = [&](const std::string& line) {
    const std::string reply = serve.handle_line(line);
    EXPECT_EQ(reply.find('\n'), std::string::npos);
    replies.push_back(json::parse(reply));
    return replies.back();
  };
  const json first = send(frame_message(sequence().frames[0], "f0").dump());
  ASSERT_EQ(first["type"], "result") << first.dump();
  EXPECT_EQ(first["id"], "f0");
  EXPECT_EQ(first["frame"], 0);
  ASSERT_TRUE(first.contains("policy"));
  EXPECT_EQ(first["policy"]["view"], 1);
  EXPECT_GT(first["map"]["target_voxels"].get<int>(), 0);
  const std::string decision = first["policy"]["decision"];
  EXPECT_EQ(decision.rfind("move", 0), 0u)
      << decision;  // one view cannot meet a stability window of 2
  EXPECT_FALSE(first["policy"]["next_view"].is_null());
  const json status = send(R"({"type": "status", "id": 1})");
  EXPECT_EQ(status["type"], "status");
  EXPECT_EQ(status["frames"], 1);
  const std::string hash = first["map"]["tsdf_hash"];

  // Bad messages: one error line each, the map untouched.
  const json malformed = send("{\"type\": \"frame\", oops");
  EXPECT_EQ(malformed["type"], "error");
  EXPECT_NE(malformed["message"].get<std::string>().find("not valid JSON"), std::string::npos);
  EXPECT_EQ(malformed["line"], 3);

  json wrong_size = frame_message(sequence().frames[1], "small");
  wrong_size["depth"] = {{"png_base64", replay::encode_base64(replay::encode_depth_png(
                                            DepthImage(320, 240, 0.5f), 1000))}};
  json e = send(wrong_size.dump());
  EXPECT_EQ(e["type"], "error");
  EXPECT_EQ(e["id"], "small");
  EXPECT_NE(e["message"].get<std::string>().find("320 x 240"), std::string::npos) << e.dump();

  json wrong_mask = frame_message(sequence().frames[1], "mask");
  wrong_mask["detections"][0]["mask"] = {
      {"png_base64", replay::encode_base64(replay::encode_mask_png(Mask(64, 48, 1)))}};
  e = send(wrong_mask.dump());
  EXPECT_EQ(e["type"], "error");
  EXPECT_NE(e["message"].get<std::string>().find("mask is 64 x 48"), std::string::npos) << e.dump();

  json bad_quat = frame_message(sequence().frames[1], "quat");
  bad_quat["T_base_camera"]["quaternion"] = {0.0, 0.0, 0.5, 0.5};
  e = send(bad_quat.dump());
  EXPECT_EQ(e["type"], "error");
  EXPECT_NE(e["message"].get<std::string>().find("unit quaternion"), std::string::npos) << e.dump();

  json unknown_class = frame_message(sequence().frames[1], "class");
  unknown_class["detections"][0]["class"] = "tomato sup can";
  e = send(unknown_class.dump());
  EXPECT_EQ(e["type"], "error");
  EXPECT_NE(e["message"].get<std::string>().find("unknown class 'tomato sup can'"),
            std::string::npos)
      << e.dump();

  e = send(R"({"type": "teleport"})");
  EXPECT_EQ(e["type"], "error");
  e = send(R"([1, 2, 3])");
  EXPECT_EQ(e["type"], "error");
  e = send(
      R"({"type": "frame", "depth": {"png_base64": "!!!!"}, "T_base_camera": {"matrix": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}})");
  EXPECT_EQ(e["type"], "error");
  e = send(
      R"({"type": "frame", "depth": "/nonexistent/depth.png", "T_base_camera": {"matrix": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}})");
  EXPECT_EQ(e["type"], "error");
  EXPECT_NE(e["message"].get<std::string>().find("/nonexistent/depth.png"), std::string::npos);
  EXPECT_EQ(serve.handle_line("   "), "");  // blank lines get no reply
  EXPECT_EQ(serve.errors(), 9);

  const json after = send(R"({"type": "status"})");
  EXPECT_EQ(after["frames"], 1);
  EXPECT_EQ(after["errors"], 9);

  // The session goes on: the next good frame is fused onto the same map (frame 1, view 2), and by
  // a path instead of inline data.
  const std::string dir = (fs::temp_directory_path() / "replay-serve-test").string();
  fs::create_directories(dir);
  const auto png = replay::encode_depth_png(sequence().frames[1].observation.depth, 1000.0);
  std::ofstream(dir + "/d1.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  json by_path = frame_message(sequence().frames[1], "f1");
  by_path["depth"] = dir + "/d1.png";
  const json second = send(by_path.dump());
  ASSERT_EQ(second["type"], "result") << second.dump();
  EXPECT_EQ(second["frame"], 1);
  EXPECT_EQ(second["policy"]["view"], 2);
  EXPECT_NE(second["map"]["tsdf_hash"], hash);

  // Same two frames in a fresh session without the errors in between: the same map.
  replay::ServeSession clean(options());
  clean.handle_line(frame_message(sequence().frames[0], "f0").dump());
  const json clean_second = json::parse(clean.handle_line(by_path.dump()));
  EXPECT_EQ(clean_second["map"], second["map"]);
  EXPECT_EQ(clean_second["policy"], second["policy"]);

  const json in_between = send(frame_message(sequence().frames[2], "f2", false).dump());
  EXPECT_FALSE(in_between.contains("policy"));
  const json reset = send(R"({"type": "reset"})");
  EXPECT_EQ(reset["frames"], 0);
  EXPECT_EQ(reset["observed_voxels"], 0);
  const json bye = send(R"({"type": "quit"})");
  EXPECT_EQ(bye["type"], "bye");
  EXPECT_TRUE(serve.done());
}

TEST(Serve, FlangePosesNeedTheHandEyeCalibration) {
  replay::ServeOptions o = options();
  replay::ServeSession without(o);
  json m = frame_message(sequence().frames[0], "f");
  const Pose T_flange_camera(Eigen::Translation3d(0.0, 0.0, 0.1));
  m["T_base_flange"] =
      pose_json(sequence().frames[0].observation.T_world_camera * T_flange_camera.inverse());
  m.erase("T_base_camera");
  const json e = json::parse(without.handle_line(m.dump()));
  EXPECT_EQ(e["type"], "error");
  EXPECT_NE(e["message"].get<std::string>().find("--camera-calibration"), std::string::npos);
  o.T_flange_camera = T_flange_camera;
  replay::ServeSession with(o);
  const json r = json::parse(with.handle_line(m.dump()));
  ASSERT_EQ(r["type"], "result") << r.dump();
  replay::ServeSession camera(options());
  const json c = json::parse(camera.handle_line(frame_message(sequence().frames[0], "f").dump()));
  EXPECT_EQ(r["map"]["target_voxels"], c["map"]["target_voxels"]);
}

// Two clients one after the other on the UNIX socket: the map survives the first disconnect.
TEST(Serve, UnixSocketServesClientsInTurn) {
  const std::string path =
      (fs::temp_directory_path() / ("replay-serve-" + std::to_string(getpid()) + ".sock")).string();
  replay::ServeSession serve(options());
  std::thread server([&] { replay::serve_unix_socket(serve, path, nullptr); });
  const auto connect_and_send = [&](const std::vector<std::string>& lines) {
    int fd = -1;
    for (int attempt = 0; attempt < 200 && fd < 0; ++attempt) {
      fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
      sockaddr_un addr{};
      addr.sun_family = AF_UNIX;
      std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
      if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
        ::close(fd);
        fd = -1;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    EXPECT_GE(fd, 0) << "cannot connect to " << path;
    std::vector<json> replies;
    if (fd < 0) return replies;
    std::string pending;
    for (const auto& l : lines) {
      const std::string msg = l + "\n";
      EXPECT_EQ(::send(fd, msg.data(), msg.size(), 0), static_cast<ssize_t>(msg.size()));
      // One reply line per message.
      while (pending.find('\n') == std::string::npos) {
        char buf[65536];
        const ssize_t n = ::read(fd, buf, sizeof(buf));
        if (n <= 0) break;
        pending.append(buf, static_cast<std::size_t>(n));
      }
      const std::size_t nl = pending.find('\n');
      if (nl == std::string::npos) break;
      replies.push_back(json::parse(pending.substr(0, nl)));
      pending.erase(0, nl + 1);
    }
    ::close(fd);
    return replies;
  };
  const auto first = connect_and_send({frame_message(sequence().frames[0], "a").dump(), "{bad"});
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0]["type"], "result");
  EXPECT_EQ(first[1]["type"], "error");
  const auto second = connect_and_send({R"({"type": "status"})", R"({"type": "quit"})"});
  ASSERT_EQ(second.size(), 2u);
  EXPECT_EQ(second[0]["frames"], 1);
  EXPECT_EQ(second[1]["type"], "bye");
  server.join();
  EXPECT_FALSE(fs::exists(path));
}

TEST(Serve, ExecutableReadsStdinAndWritesOneLinePerMessage) {
  const std::string dir = (fs::temp_directory_path() / "replay-serve-cli").string();
  fs::create_directories(dir);
  calib::CameraModel cam;
  cam.intrinsics = sequence().intrinsics;
  calib::write_camera_yaml(cam, dir + "/camera_info.yaml");
  {
    std::ofstream in(dir + "/session.jsonl");
    in << frame_message(sequence().frames[0], "a").dump() << "\n";
    in << "not json\n";
    in << frame_message(sequence().frames[1], "b").dump() << "\n";
    in << R"({"type": "quit"})"
       << "\n";
    in << frame_message(sequence().frames[2], "after quit").dump() << "\n";
  }
  const auto r = test::run_cli("--json serve --camera-info " + dir +
                               "/camera_info.yaml --target '" + sequence().target_class +
                               "' --candidates sample-all --set planner.num_candidates=16 --out " +
                               dir + "/out < " + dir + "/session.jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<json> lines;
  std::istringstream is(r.output);
  for (std::string l; std::getline(is, l);) lines.push_back(json::parse(l));
  ASSERT_EQ(lines.size(), 4u) << r.output;
  EXPECT_EQ(lines[0]["type"], "result");
  EXPECT_EQ(lines[1]["type"], "error");
  EXPECT_EQ(lines[1]["line"], 2);
  EXPECT_EQ(lines[2]["type"], "result");
  EXPECT_EQ(lines[3]["type"], "bye");
  EXPECT_TRUE(fs::exists(dir + "/out/map_surface.ply"));
  const auto bad = test::run_cli("serve --target x");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("--camera-info"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace nbvgrasp
