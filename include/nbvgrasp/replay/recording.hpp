#pragma once

// Recorded RGB-D sequences on disk (docs/REPLAY.md): the project's recording layout, which
// `trial --record` writes and any robot can produce, and the TUM RGB-D layout. Readers turn a
// folder into a Sequence (meta data + frame list); load_frame() reads one frame's images and
// detections into the Observation the perception pipeline fuses.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/perception/observation.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"

namespace nbvgrasp::replay {

/// Which frame a recorded pose belongs to: the camera's optical frame (T_base_camera) or the
/// robot flange (T_base_flange, combined with the hand-eye calibration T_flange_camera).
enum class PoseFrame { kCamera, kFlange };

const char* to_string(PoseFrame frame);

/// Where the candidate views of a replay come from.
enum class CandidateSource {
  kList,       ///< listed in the meta file (what `trial --record` writes: bit-identical replay)
  kSampleIk,   ///< ViewSampler on the hemisphere, kept where the Panda model's IK reaches them
  kSampleAll,  ///< ViewSampler without the reachability filter (a camera without a known arm)
};

/// Everything about a recording that is not per frame.
struct RecordingMeta {
  std::string target_class;     ///< the text prompt; "" = must be given on the command line
  calib::CameraModel camera;    ///< intrinsics (ROS camera_info style); distortion must be zero
  bool has_camera = false;      ///< false: the reader found no intrinsics (TUM without a file)
  double depth_scale = 1000.0;  ///< 16-bit depth PNG units per metre (1000 = mm, TUM 5000)
  std::string config_path;      ///< absolute path of the config YAML, "" = none recorded
  CandidateSource candidate_source = CandidateSource::kSampleIk;
  std::vector<planning::ViewCandidate> candidates;  ///< kList only
  std::optional<Pose> T_flange_camera;              ///< hand-eye calibration recorded with the data
  std::optional<VoxelBox> given_box;                ///< geometric-bbox's ground-truth target box
  std::uint64_t seed = 0;                           ///< the planner seed (random policy)
  /// Maps recorded poses into the robot base frame (identity when they already are): a motion
  /// capture world, for example, is not the Panda base.
  Pose T_base_recording = Pose::Identity();
};

/// One recorded frame; paths are absolute (resolved against the recording folder).
struct RecordedFrame {
  std::string id;               ///< file-name-safe frame id
  double timestamp = 0.0;       ///< s (TUM), or the frame index
  std::string depth_path;       ///< .png (uint16, meta.depth_scale units per m) or .npy (float32 m)
  std::string rgb_path;         ///< optional ("" = none)
  std::string detections_path;  ///< `files` detector JSON; "" = no detections for this frame
  Pose pose = Pose::Identity();  ///< as recorded, in the recording's frame
  PoseFrame pose_frame = PoseFrame::kCamera;
  bool tick = true;  ///< a policy update follows this frame (else fused only)
  /// Arm joint positions when the frame was taken (optional; lets a replay check grasp
  /// reachability as the robot would have).
  std::optional<planning::Joints> joints;
};

struct Sequence {
  std::string dir;
  std::string layout;  ///< "nbvgrasp" or "tum"
  RecordingMeta meta;
  std::vector<RecordedFrame> frames;
  std::vector<std::string> notes;  ///< frames skipped and defaults applied, for a person
};

/// Reader options that a recording cannot carry itself (command-line flags).
struct ReadOptions {
  /// TUM: pose frame of the trajectory file (TUM's own sequences: kCamera).
  PoseFrame tum_pose_frame = PoseFrame::kCamera;
  /// TUM: a policy tick on the first frame and then on the first frame at least this many seconds
  /// after the previous tick (1 s = planner rate 1 Hz); 0 = every frame is a tick.
  double tum_tick_period = 1.0;
  /// TUM: largest gap (s) between a depth stamp and the trajectory samples it is interpolated
  /// between; frames outside the trajectory or in a larger gap are skipped (listed in notes).
  double tum_max_pose_gap = 0.05;
};

/// Loads DIR in whichever layout it holds: meta.json -> the project layout, rgb.txt / depth.txt /
/// an associations file -> TUM. Throws InputError naming the folder when it is neither.
Sequence load_sequence(const std::string& dir, const ReadOptions& options = {});

/// The project layout: DIR/meta.json and DIR/frames.jsonl (docs/REPLAY.md).
Sequence load_recording(const std::string& dir);
/// The TUM RGB-D layout: depth.txt (or associations.txt / assoc.txt / associate.txt), optional
/// rgb.txt, groundtruth.txt (or trajectory.txt), optional camera_info.yaml, depth_scale.txt,
/// detections/<depth stem>.detections.json.
Sequence load_tum_sequence(const std::string& dir, const ReadOptions& options = {});

/// Parses meta.json text; relative paths resolve against `dir`. Throws InputError naming
/// `source` and the field.
RecordingMeta parse_meta(const std::string& json_text, const std::string& source,
                         const std::string& dir);
/// Parses one line of frames.jsonl; relative paths resolve against `dir`.
RecordedFrame parse_frame_line(const std::string& json_line, const std::string& source,
                               const std::string& dir);

/// One "timestamp path" line of a TUM rgb.txt / depth.txt.
struct TumImageEntry {
  double timestamp = 0.0;
  std::string path;  ///< as written (relative to the sequence folder)
};
/// One "timestamp tx ty tz qx qy qz qw" line of a TUM trajectory.
struct TumPose {
  double timestamp = 0.0;
  Pose pose = Pose::Identity();
};
/// rgb.txt / depth.txt: '#' comments, then "timestamp path" lines (strictly increasing stamps).
std::vector<TumImageEntry> read_tum_image_list(const std::string& path);
/// groundtruth.txt: '#' comments, "timestamp tx ty tz qx qy qz qw" (strictly increasing stamps,
/// unit quaternions within 1e-3, as TUM files are written with 4 decimals; then normalised).
std::vector<TumPose> read_tum_trajectory(const std::string& path);
/// associate.py output "t_rgb rgb/x.png t_depth depth/x.png" (either order of rgb and depth is
/// told apart by the folder name; "depth" must appear in the depth path).
std::vector<std::pair<TumImageEntry, TumImageEntry>> read_tum_associations(const std::string& path);
/// The pose at `t`: linear in translation, slerp in rotation between the neighbouring samples;
/// nullopt outside the trajectory or across a gap longer than max_gap.
std::optional<Pose> interpolate_trajectory(const std::vector<TumPose>& trajectory, double t,
                                           double max_gap);

/// A frame ready for the pipeline.
struct LoadedFrame {
  perception::Observation observation;  ///< depth (m), rgb if recorded, intrinsics, T_world_camera
  std::vector<perception::Detection> detections;  ///< every recorded detection (any class)
  std::optional<planning::Joints> joints;         ///< the arm's joints, when recorded
};

/// Reads a frame's depth (and RGB), its detections and resolves its camera pose in the base frame:
/// T_base_recording * pose (camera poses) or T_base_recording * pose * T_flange_camera (flange
/// poses; `T_flange_camera` overrides the recording's). Throws InputError naming the file and what
/// is wrong (wrong image size, flange pose without a hand-eye calibration, ...).
LoadedFrame load_frame(const Sequence& sequence, const RecordedFrame& frame,
                       const std::optional<Pose>& T_flange_camera = std::nullopt);

/// Depth PNG (16-bit, `depth_scale` units per metre, 0 = no return) or float32 .npy (metres,
/// shape (height, width)) into metres.
DepthImage read_depth_image(const std::string& path, double depth_scale);

/// Writes a sequence in the project layout. `trial --record` uses it for its frames, so that the
/// folder replays to the same map and decisions; a robot driver can use it to record as well.
/// Depth is written as float32 .npy (exact); masks as PNG; poses as full 4x4 matrices (exact).
class RecordingWriter {
 public:
  /// Creates DIR (and DIR/frames). Throws InputError when it cannot.
  explicit RecordingWriter(std::string dir);
  /// meta.json (+ camera_info.yaml and config.yaml next to it). `config` is written in full.
  void write_meta(const RecordingMeta& meta, const Config& config);
  /// Appends frame `index` to frames.jsonl: depth, RGB (when present), the detections (masks as
  /// PNG, in the `files` format) and the camera pose obs.T_world_camera, flagged as a tick or an
  /// in-between frame; `joints` = the arm's joint positions at the frame, when known.
  void write_frame(int index, const perception::Observation& obs,
                   const std::vector<perception::Detection>& detections, bool is_tick,
                   const std::optional<planning::Joints>& joints = std::nullopt);
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
};

/// Row-major 4x4 matrix of a pose and back (exact round trip through JSON numbers).
std::vector<double> pose_matrix(const Pose& pose);
/// Throws InputError naming `what` unless the 16 numbers are a rigid transform (last row 0 0 0 1,
/// orthonormal rotation within 1e-6).
Pose pose_from_matrix(const std::vector<double>& m, const std::string& what);

}  // namespace nbvgrasp::replay
