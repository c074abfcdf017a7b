#pragma once

// One grasping episode on recorded or streamed frames: the Pipeline plus what the outputs need
// (per-frame JSON lines, the tick poses and strip tiles for the final pictures). `replay` feeds it
// a Sequence; `serve` feeds it messages.

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/replay/pipeline.hpp"
#include "nbvgrasp/replay/recording.hpp"

namespace nbvgrasp::replay {

/// Where a session gets its parameters from (replay: the recording + flags; serve: flags).
struct SessionSetup {
  Config config;  ///< camera.intrinsics is set to the recording's camera
  std::string target_class;
  std::uint64_t seed = 0;
  std::vector<planning::ViewCandidate> candidates;
  std::optional<VoxelBox> given_box;
  bool timing = false;  ///< add wall-clock ms to every line (then not deterministic)
  /// The arm's grasp reachability check at recorded joints (frames with `q`); null = every eq.
  /// 6-valid grasp counts (frames without joints too).
  std::function<GraspReachability(const planning::Joints& q, const perception::TsdfVolume& map)>
      reachability;
};

/// What one processed frame gave.
struct StepResult {
  int frame = 0;                          ///< 0-based count of fused frames
  Pose T_base_camera = Pose::Identity();  ///< where the frame was taken
  FrameReport map;
  std::optional<TickReport> tick;  ///< at policy ticks
  double integrate_ms = 0.0;
};

class Session {
 public:
  explicit Session(const SessionSetup& setup);

  /// Fuses the frame; at a tick also runs the policy update. Throws InputError (frame rejected,
  /// map unchanged).
  StepResult process(const LoadedFrame& frame, bool tick);
  /// The JSON line of a step (no trailing newline): frame index, id, timestamp, camera pose, map
  /// statistics and, at ticks, grasps, stability, gains, next-best view and decision. Poses are in
  /// the robot base frame.
  std::string to_json(const StepResult& step, const std::string& id, double timestamp,
                      const std::string& type = "") const;
  /// map_surface.ply, map_points.ply, map_tsdf.npy, map_weight.npy, semantic_voxels.ply,
  /// semantic_labels.npy, semantic_confidence.npy, views.ply, grasp.ply (when a grasp was decided),
  /// strip.png (RGB tiles of the tick frames, when recorded), as `trial --record` writes them.
  void write_pictures(const std::string& dir) const;
  /// Forgets the map and the episode (candidates stay).
  void reset();

  Pipeline& pipeline() { return pipeline_; }
  const Pipeline& pipeline() const { return pipeline_; }
  int frames() const { return frames_; }
  /// The first grasp decision of the episode, if any.
  const std::optional<grasp::Grasp>& decided_grasp() const { return decided_grasp_; }
  const std::string& last_decision() const { return last_decision_; }

 private:
  SessionSetup setup_;
  Pipeline pipeline_;
  int frames_ = 0;
  std::vector<Pose> tick_poses_;
  std::vector<RgbImage> strip_tiles_;
  std::optional<grasp::Grasp> decided_grasp_;
  std::string last_decision_;
};

/// Session parameters for a sequence: `config` with camera.intrinsics set to the recording's
/// camera, the target class (`target_class` when non-empty, else the recording's; InputError when
/// neither names one), the candidates (the recording's list, or sampled per `candidates`, which
/// overrides the recording's source when set; `data_dir` holds robots/panda.yaml), the given box
/// and the seed (`seed` overrides the recording's when set).
SessionSetup setup_for(const Sequence& sequence, Config config, const std::string& target_class,
                       const std::optional<CandidateSource>& candidates,
                       const std::string& data_dir,
                       const std::optional<std::uint64_t>& seed = std::nullopt);

/// Replay options beyond the recording.
struct ReplayOptions {
  std::string target_class;             ///< overrides meta.target_class when non-empty
  std::optional<Pose> T_flange_camera;  ///< overrides the recording's hand-eye calibration
  std::string out_dir;                  ///< non-empty: replay.jsonl and the pictures there
  bool timing = false;
};

struct ReplaySummary {
  int frames = 0;
  int ticks = 0;
  std::string last_decision;  ///< of the last tick
  std::optional<grasp::Grasp> grasp;
  double seconds = 0.0;  ///< wall clock of the whole replay
};

/// Replays every frame of `sequence` through a Session built from `setup`, writing one JSON line
/// per frame to `out` (and to out_dir/replay.jsonl), then the pictures. Deterministic unless
/// timing. Throws InputError naming the frame that cannot be read.
ReplaySummary run_replay(const Sequence& sequence, const SessionSetup& setup,
                         const ReplayOptions& options, std::ostream& out);

}  // namespace nbvgrasp::replay
