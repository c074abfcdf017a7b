#pragma once

// `nbvgrasp serve`: the replay pipeline as a long-running process for a robot. One JSON message per
// line in (a frame: depth, optional colour, pose, detections; or a command), one JSON reply per
// line out (docs/REPLAY.md, "serve protocol"). A bad message gets an error reply and changes
// nothing; the session goes on.

#include <iosfwd>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/replay/session.hpp"

namespace nbvgrasp::replay {

struct ServeOptions {
  SessionSetup setup;            ///< config, target class, seed, candidates
  PinholeIntrinsics intrinsics;  ///< of the depth images the client sends
  double depth_scale = 1000.0;   ///< default units per metre of 16-bit depth PNGs (per message too)
  std::optional<Pose> T_flange_camera;  ///< hand-eye calibration, for flange poses
  /// Detection classes the client may send besides the target class; any other class is an error
  /// (a misspelt prompt would otherwise silently label nothing).
  std::vector<std::string> extra_classes;
  std::string base_dir;  ///< relative paths in messages resolve against it ("" = cwd)
  std::string out_dir;   ///< non-empty: the pictures are written there at the end
};

class ServeSession {
 public:
  explicit ServeSession(ServeOptions options);

  /// One input line to one reply line (no newline). Never throws for bad input: malformed JSON,
  /// unknown fields or types, unreadable or wrongly sized images, non-unit quaternions and unknown
  /// classes give {"type": "error", "line": n, "id": ..., "message": ...} and leave the map as it
  /// was. Blank lines give "" (no reply).
  std::string handle_line(const std::string& line);
  /// True after a {"type": "quit"} message.
  bool done() const { return done_; }
  /// Writes the pictures to out_dir (when set); called at quit and at the end of the input.
  void finish();

  Session& session() { return session_; }
  int lines() const { return lines_; }
  int errors() const { return errors_; }

 private:
  std::string handle_message(const std::string& line);
  LoadedFrame parse_frame(const void* message) const;

  ServeOptions options_;
  Session session_;
  std::set<std::string> classes_;
  int lines_ = 0;
  int errors_ = 0;
  bool done_ = false;
  bool finished_ = false;
};

/// Reads lines from `in` until EOF or quit, writes each reply to `out` (flushed per line), then
/// finish(). Returns the number of error replies.
int serve_stream(ServeSession& session, std::istream& in, std::ostream& out);

/// Listens on a UNIX stream socket at `path` (an existing socket file there is replaced; any other
/// file is an error) and serves one client at a time, line by line as serve_stream; the map lives
/// across connections until a quit message. `log` (may be null) gets one line per connection.
void serve_unix_socket(ServeSession& session, const std::string& path, std::ostream* log);

}  // namespace nbvgrasp::replay
