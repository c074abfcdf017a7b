#include "nbvgrasp/records/trial_record.hpp"

namespace nbvgrasp::records {

const char* to_string(TrialOutcome outcome) {
  switch (outcome) {
    case TrialOutcome::kSuccess:
      return "success";
    case TrialOutcome::kAbort:
      return "abort";
    case TrialOutcome::kGraspFailure:
      return "grasp-failure";
    case TrialOutcome::kPhysicsError:
      return "physics-error";
  }
  return "unknown";
}

nlohmann::json pose_json(const Pose& T) {
  const Eigen::Vector4d q = quat_xyzw(T);
  const Eigen::Vector3d p = T.translation();
  return {{"position", {p.x(), p.y(), p.z()}}, {"quaternion", {q[0], q[1], q[2], q[3]}}};
}

nlohmann::json box_json(const VoxelBox& b) {
  if (b.empty()) return nullptr;
  return {{"lo", {b.lo.x(), b.lo.y(), b.lo.z()}},
          {"hi", {b.hi.x(), b.hi.y(), b.hi.z()}},
          {"voxels", b.count()}};
}

nlohmann::ordered_json trial_result_json(const TrialResult& r) {
  nlohmann::ordered_json j;
  j["scene"] = r.scene;
  j["target"] = {{"class", r.target_class}, {"id", r.target_id}};
  j["seed"] = r.seed;
  j["backend"] = r.backend;
  j["policy"] = r.policy;
  j["outcome"] = to_string(r.outcome);
  j["outcome_type"] = r.outcome_type;
  j["message"] = r.message;
  j["views"] = r.views;
  j["robot_time"] = r.robot_time;
  j["path_length"] = r.path_length;
  j["stability_rule"] = r.stability_rule;
  j["occlusion"] = r.occlusion;
  j["target_settled"] = pose_json(r.T_world_target_settled);
  j["given_box"] = r.given_box ? box_json(*r.given_box) : nlohmann::json(nullptr);
  if (r.grasp_executed) {
    j["grasp"] = {
        {"pose", pose_json(r.grasp_pose)}, {"width", r.grasp_width}, {"quality", r.grasp_quality}};
    if (r.grasp_outcome)
      // A nlohmann::json (sorted keys) inside the ordered record, as the schema has it.
      j["grasp_outcome"] = nlohmann::json(grasp_outcome_json(*r.grasp_outcome));
  } else {
    j["grasp"] = nullptr;
  }
  nlohmann::ordered_json views = nlohmann::ordered_json::array();
  for (const auto& v : r.view_records) {
    nlohmann::ordered_json jv;
    jv["view"] = v.view;
    jv["time"] = v.time;
    jv["camera"] = pose_json(v.T_world_camera);
    jv["camera_true"] = pose_json(v.T_world_camera_true);
    jv["path_length"] = v.path_length;
    jv["frames"] = v.frames_integrated;
    jv["motion_time"] = v.motion_time;
    jv["motion_mode"] = v.motion_mode;
    jv["detections"] = v.detections;
    jv["semantic_voxels"] = v.semantic_voxels;
    jv["b_t"] = box_json(v.b_t);
    jv["grasp_candidates"] = v.grasp_candidates;
    jv["valid_grasps"] = v.valid_grasps;
    jv["unreachable_grasps"] = v.unreachable_grasps;
    jv["off_target_grasps"] = v.off_target_grasps;
    if (!v.grasp_rejections.empty()) {
      nlohmann::ordered_json rj;
      for (const auto& [why, n] : v.grasp_rejections) rj[why] = n;
      jv["grasp_rejections"] = rj;
    }
    if (!v.metrics_json.empty()) jv["metrics"] = nlohmann::ordered_json::parse(v.metrics_json);
    jv["best_quality"] = v.best_quality;
    jv["stability_support"] = v.stability_support;
    if (v.target >= 0) {
      jv["x_d"] = {{"candidate", v.target},
                   {"index", v.target_index},
                   {"pose", pose_json(v.T_world_target)},
                   {"replanned", v.replanned}};
    } else {
      jv["x_d"] = nullptr;
    }
    jv["gains"] = v.gains;
    jv["decision"] = v.decision;
    views.push_back(jv);
  }
  j["view_records"] = views;
  j["config"] = r.config_yaml;
  // Wall-clock measurements: the only part of the record that differs between identical runs.
  nlohmann::ordered_json timing;
  timing["compute_time"] = r.compute_time;
  timing["search_time"] = r.search_time();
  timing["wall_time"] = r.wall_time;
  nlohmann::ordered_json per_view = nlohmann::ordered_json::array();
  for (const auto& v : r.view_records)
    per_view.push_back({{"render_ms", v.render_ms},
                        {"integrate_ms", v.integrate_ms},
                        {"detect_ms", v.detect_ms},
                        {"tsdf_ms", v.tsdf_ms},
                        {"semantic_ms", v.semantic_ms},
                        {"grasp_ms", v.grasp_ms},
                        {"policy_ms", v.policy_ms},
                        {"planner_ms", v.integrate_ms + v.grasp_ms + v.policy_ms}});
  timing["views"] = per_view;
  j["timing"] = timing;
  return j;
}

std::string trial_result_to_json(const TrialResult& r) { return dump_record(trial_result_json(r)); }

std::string dump_record(const nlohmann::ordered_json& record) {
  return record.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

namespace {

nlohmann::ordered_json record_head(const std::string& experiment, const std::string& key,
                                   const std::vector<std::pair<std::string, std::string>>& sweep) {
  nlohmann::ordered_json rec;
  rec["experiment"] = experiment;
  rec["key"] = key;
  nlohmann::ordered_json sweep_json = nlohmann::ordered_json::object();
  for (const auto& [k, v] : sweep) sweep_json[k] = v;
  rec["sweep"] = sweep_json;
  return rec;
}

}  // namespace

nlohmann::ordered_json experiment_record(
    const std::string& experiment, const std::string& key,
    const std::vector<std::pair<std::string, std::string>>& sweep,
    const nlohmann::ordered_json& trial) {
  nlohmann::ordered_json rec = record_head(experiment, key, sweep);
  for (auto it = trial.begin(); it != trial.end(); ++it) rec[it.key()] = it.value();
  return rec;
}

std::optional<std::string> experiment_record_key(const std::string& line,
                                                 const std::string& experiment) {
  const auto j = nlohmann::json::parse(line);
  const auto it = j.find("key");
  if (it == j.end() || !it->is_string() || !j.contains("experiment") ||
      !j["experiment"].is_string() || j["experiment"].get<std::string>() != experiment)
    return std::nullopt;
  return it->get<std::string>();
}

nlohmann::ordered_json error_record(const std::string& experiment, const std::string& key,
                                    const std::vector<std::pair<std::string, std::string>>& sweep,
                                    const ErrorRecord& error) {
  nlohmann::ordered_json rec = record_head(experiment, key, sweep);
  rec["scene"] = error.scene;
  rec["seed"] = error.seed;
  rec["backend"] = error.backend;
  rec["policy"] = error.policy;
  rec["outcome"] = "error";
  rec["outcome_type"] = "error";
  rec["message"] = error.message;
  rec["views"] = 0;
  rec["config"] = error.config_yaml;
  rec["timing"] = nlohmann::ordered_json::object();
  return rec;
}

}  // namespace nbvgrasp::records
