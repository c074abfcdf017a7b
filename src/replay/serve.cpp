#include "nbvgrasp/replay/serve.hpp"

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <istream>
#include <ostream>

#include <nlohmann/json.hpp>

#include "json_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/replay/image_codec.hpp"

namespace nbvgrasp::replay {
namespace {

using nlohmann::json;
using ordered_json = nlohmann::ordered_json;

// A line longer than this is refused before parsing: a VGA depth PNG in base64 is ~0.3-0.8 MB, and
// a runaway client must not make the planner allocate without bound.
constexpr std::size_t kMaxLineBytes = 64u << 20;

std::string resolve(const std::string& base, const std::string& path) {
  if (base.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (std::filesystem::path(base) / path).string();
}

std::vector<std::uint8_t> read_file_bytes(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(path + ": cannot open (" + std::strerror(errno) + ")");
  std::vector<std::uint8_t> out;
  std::uint8_t buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) out.insert(out.end(), buf, buf + n);
  std::fclose(f);
  return out;
}

// An image field: "path" string, {"path": ...} or {"png_base64": ...}. Returns the bytes and sets
// *path for file sources (so that .npy depth can be told apart).
std::vector<std::uint8_t> image_bytes(const json& v, const std::string& where,
                                      const std::string& base, std::string* path) {
  if (v.is_string()) {
    *path = resolve(base, v.get<std::string>());
    return read_file_bytes(*path);
  }
  if (!v.is_object())
    throw InputError(where + ": expected a path string, {\"path\": ...} or {\"png_base64\": ...}");
  detail::check_keys(v, where, {"path", "png_base64"});
  if (v.contains("path") == v.contains("png_base64"))
    throw InputError(where + ": give exactly one of 'path' and 'png_base64'");
  if (v.contains("path")) {
    *path = resolve(base, detail::get_string(v, "path", where));
    return read_file_bytes(*path);
  }
  path->clear();
  return decode_base64(detail::get_string(v, "png_base64", where), where + ".png_base64");
}

ordered_json error_reply(int line, const json& id, const std::string& message) {
  ordered_json j;
  j["type"] = "error";
  j["line"] = line;
  j["id"] = id;
  j["message"] = message;
  return j;
}

}  // namespace

ServeSession::ServeSession(ServeOptions options)
    : options_(std::move(options)), session_(options_.setup) {
  options_.intrinsics.validate();
  classes_.insert(options_.setup.target_class);
  for (const auto& c : options_.extra_classes) classes_.insert(c);
}

LoadedFrame ServeSession::parse_frame(const void* message) const {
  const json& m = *static_cast<const json*>(message);
  const std::string where = "frame";
  detail::check_keys(m, where,
                     {"type", "id", "timestamp", "tick", "depth", "depth_scale", "rgb",
                      "detections", "T_base_camera", "T_base_flange"});
  LoadedFrame f;
  perception::Observation& obs = f.observation;
  obs.intrinsics = options_.intrinsics;
  double scale = options_.depth_scale;
  if (m.contains("depth_scale")) {
    scale = detail::get_number(m, "depth_scale", where);
    if (!(scale > 0))
      throw InputError("frame: field 'depth_scale' must be positive (units per metre, 1000 = mm)");
  }
  if (!m.contains("depth"))
    throw InputError("frame: missing field 'depth' (path or {\"png_base64\": ...})");
  std::string depth_path;
  const std::vector<std::uint8_t> depth_bytes =
      image_bytes(m["depth"], "frame: depth", options_.base_dir, &depth_path);
  if (!depth_path.empty() && std::filesystem::path(depth_path).extension() == ".npy")
    obs.depth = read_depth_image(depth_path, scale);
  else
    obs.depth = decode_depth_png(depth_bytes, scale, "frame: depth");
  if (obs.depth.width != obs.intrinsics.width || obs.depth.height != obs.intrinsics.height)
    throw InputError("frame: depth image is " + std::to_string(obs.depth.width) + " x " +
                     std::to_string(obs.depth.height) + ", the camera is " +
                     std::to_string(obs.intrinsics.width) + " x " +
                     std::to_string(obs.intrinsics.height));
  if (m.contains("rgb")) {
    std::string p;
    obs.rgb =
        decode_rgb_image(image_bytes(m["rgb"], "frame: rgb", options_.base_dir, &p), "frame: rgb");
    if (obs.rgb.width != obs.depth.width || obs.rgb.height != obs.depth.height)
      throw InputError("frame: rgb image is " + std::to_string(obs.rgb.width) + " x " +
                       std::to_string(obs.rgb.height) +
                       ", expected the depth image's size (register colour to depth)");
  }
  if (m.contains("detections")) {
    const json& ds = m["detections"];
    if (!ds.is_array())
      throw InputError("frame: field 'detections' must be an array of {class, confidence, mask}");
    for (std::size_t i = 0; i < ds.size(); ++i) {
      const std::string dw = "frame: detection " + std::to_string(i);
      const json& d = ds[i];
      if (!d.is_object()) throw InputError(dw + ": expected an object");
      detail::check_keys(d, dw, {"class", "confidence", "mask"});
      perception::Detection det;
      det.class_name = detail::get_string(d, "class", dw);
      if (!classes_.count(det.class_name)) {
        std::string known;
        for (const auto& c : classes_) known += (known.empty() ? "" : ", ") + c;
        throw InputError(dw + ": unknown class '" + det.class_name + "' (this session knows " +
                         known + "; start serve with --classes to add more)");
      }
      det.confidence = detail::get_number(d, "confidence", dw);
      if (!(det.confidence >= 0.0 && det.confidence <= 1.0))
        throw InputError(dw + ": field 'confidence' = " + d["confidence"].dump() +
                         ", expected a number in [0, 1]");
      if (!d.contains("mask")) throw InputError(dw + ": missing field 'mask'");
      std::string p;
      det.mask = decode_mask_png(image_bytes(d["mask"], dw + ": mask", options_.base_dir, &p),
                                 dw + ": mask");
      if (det.mask.width != obs.depth.width || det.mask.height != obs.depth.height)
        throw InputError(dw + ": mask is " + std::to_string(det.mask.width) + " x " +
                         std::to_string(det.mask.height) + ", the depth image " +
                         std::to_string(obs.depth.width) + " x " +
                         std::to_string(obs.depth.height));
      f.detections.push_back(std::move(det));
    }
  }
  const bool camera = m.contains("T_base_camera"), flange = m.contains("T_base_flange");
  if (camera == flange)
    throw InputError(
        "frame: exactly one of 'T_base_camera' (camera pose) or 'T_base_flange' (flange pose) is "
        "needed");
  if (camera) {
    obs.T_world_camera = detail::pose_from_json(m["T_base_camera"], "frame: T_base_camera");
  } else {
    if (!options_.T_flange_camera)
      throw InputError(
          "frame: a flange pose needs the hand-eye calibration (start serve with "
          "--camera-calibration calib.yaml)");
    obs.T_world_camera = detail::pose_from_json(m["T_base_flange"], "frame: T_base_flange") *
                         *options_.T_flange_camera;
  }
  return f;
}

std::string ServeSession::handle_message(const std::string& line) {
  json m;
  json id = nullptr;
  try {
    if (line.size() > kMaxLineBytes) throw InputError("message longer than 64 MiB");
    try {
      m = json::parse(line);
    } catch (const json::exception& e) {
      throw InputError(std::string("not valid JSON: ") + e.what());
    }
    if (!m.is_object())
      throw InputError("expected a JSON object with a 'type' (frame, status, reset, quit)");
    if (m.contains("id")) id = m["id"];
    const std::string type = detail::get_string(m, "type", "message");
    if (type == "frame") {
      const LoadedFrame frame = parse_frame(&m);
      bool tick = true;
      if (m.contains("tick")) {
        if (!m["tick"].is_boolean()) throw InputError("frame: field 'tick' must be true or false");
        tick = m["tick"].get<bool>();
      }
      const double timestamp = m.contains("timestamp") ? detail::get_number(m, "timestamp", "frame")
                                                       : static_cast<double>(session_.frames());
      const StepResult step = session_.process(frame, tick);
      ordered_json reply = ordered_json::parse(session_.to_json(step, "", timestamp, "result"));
      reply["id"] = id;
      return reply.dump(-1, ' ', false, json::error_handler_t::replace);
    }
    if (type == "status" || type == "reset" || type == "quit") {
      detail::check_keys(m, type, {"type", "id"});
      if (type == "reset") session_.reset();
      if (type == "quit") {
        done_ = true;
        finish();
      }
      const FrameReport r = session_.pipeline().report();
      ordered_json reply;
      reply["type"] = type == "quit" ? "bye" : type;
      reply["id"] = id;
      reply["frames"] = session_.frames();
      reply["views"] = session_.pipeline().views();
      reply["observed_voxels"] = r.observed_voxels;
      reply["target_voxels"] = r.target_voxels;
      reply["b_t"] = ordered_json(detail::box_to_json(r.b_t));
      reply["last_decision"] = session_.last_decision();
      reply["errors"] = errors_;
      return reply.dump();
    }
    throw InputError("unknown message type '" + type + "' (expected frame, status, reset or quit)");
  } catch (const std::exception& e) {
    // Any failure (bad input, a file that vanished, an allocation) answers this message only; the
    // map is changed only after a frame has been read and validated in full.
    ++errors_;
    return error_reply(lines_, id, e.what()).dump(-1, ' ', false, json::error_handler_t::replace);
  }
}

std::string ServeSession::handle_line(const std::string& raw) {
  ++lines_;
  std::string line = raw;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.find_first_not_of(" \t") == std::string::npos) return "";
  return handle_message(line);
}

void ServeSession::finish() {
  if (finished_) return;
  finished_ = true;
  if (!options_.out_dir.empty()) session_.write_pictures(options_.out_dir);
}

int serve_stream(ServeSession& session, std::istream& in, std::ostream& out) {
  std::string line;
  while (!session.done() && std::getline(in, line)) {
    const std::string reply = session.handle_line(line);
    if (!reply.empty()) out << reply << "\n" << std::flush;
  }
  session.finish();
  return session.errors();
}

void serve_unix_socket(ServeSession& session, const std::string& path, std::ostream* log) {
  sockaddr_un addr{};
  if (path.empty() || path.size() >= sizeof(addr.sun_path))
    throw InputError("--socket " + path + ": a UNIX socket path needs 1 to " +
                     std::to_string(sizeof(addr.sun_path) - 1) + " characters");
  struct stat st {};
  if (lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode))
      throw InputError(path + ": exists and is not a socket (refusing to replace it)");
    ::unlink(path.c_str());
  }
  const int server = ::socket(AF_UNIX, SOCK_STREAM, 0);
  if (server < 0)
    throw InputError(std::string("cannot create a UNIX socket: ") + std::strerror(errno));
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size());
  if (::bind(server, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(server, 1) != 0) {
    const std::string why = std::strerror(errno);
    ::close(server);
    throw InputError(path + ": cannot listen: " + why);
  }
  if (log) *log << "serve: listening on " << path << "\n" << std::flush;
  while (!session.done()) {
    const int client = ::accept(server, nullptr, nullptr);
    if (client < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (log) *log << "serve: client connected\n" << std::flush;
    std::string buffer;
    char chunk[65536];
    bool open = true;
    while (open && !session.done()) {
      const ssize_t n = ::read(client, chunk, sizeof(chunk));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      buffer.append(chunk, static_cast<std::size_t>(n));
      std::size_t start = 0, nl;
      while (!session.done() && (nl = buffer.find('\n', start)) != std::string::npos) {
        std::string reply = session.handle_line(buffer.substr(start, nl - start));
        start = nl + 1;
        if (reply.empty()) continue;
        reply += '\n';
        // MSG_NOSIGNAL: a client that hung up must not kill the planner with SIGPIPE.
        for (std::size_t sent = 0; sent < reply.size();) {
          const ssize_t w = ::send(client, reply.data() + sent, reply.size() - sent, MSG_NOSIGNAL);
          if (w < 0 && errno == EINTR) continue;
          if (w <= 0) {
            open = false;
            break;
          }
          sent += static_cast<std::size_t>(w);
        }
        if (!open) break;
      }
      buffer.erase(0, start);
      if (buffer.size() > kMaxLineBytes) {
        const std::string reply =
            error_reply(session.lines() + 1, nullptr,
                        "message longer than 64 MiB without a newline; connection closed")
                .dump() +
            "\n";
        (void)::send(client, reply.data(), reply.size(), MSG_NOSIGNAL);
        break;
      }
    }
    ::close(client);
    if (log) *log << "serve: client disconnected\n" << std::flush;
  }
  ::close(server);
  ::unlink(path.c_str());
  session.finish();
}

}  // namespace nbvgrasp::replay
