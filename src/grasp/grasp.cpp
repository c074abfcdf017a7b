#include "nbvgrasp/grasp/grasp.hpp"

#include <algorithm>
#include <cassert>

namespace nbvgrasp::grasp {

void sort_by_quality(std::vector<Grasp>* grasps) {
  std::stable_sort(grasps->begin(), grasps->end(),
                   [](const Grasp& a, const Grasp& b) { return a.quality > b.quality; });
}

Pose grasp_pose(const Eigen::Vector3d& position, const Eigen::Vector3d& approach,
                const Eigen::Vector3d& closing) {
  const Eigen::Vector3d z = approach.normalized();
  Eigen::Vector3d y = closing - closing.dot(z) * z;
  assert(y.norm() > 1e-9 && "closing direction parallel to the approach");
  y.normalize();
  Pose pose = Pose::Identity();
  pose.linear().col(0) = y.cross(z);
  pose.linear().col(1) = y;
  pose.linear().col(2) = z;
  pose.translation() = position;
  return pose;
}

Aabb HandModel::finger(double opening, int side) const {
  const double inner = 0.5 * opening;
  const double outer = inner + finger_thickness;
  if (side < 0)
    return Aabb(Eigen::Vector3d(-finger_half_x, -outer, finger_base_z),
                Eigen::Vector3d(finger_half_x, -inner, finger_tip_z));
  return Aabb(Eigen::Vector3d(-finger_half_x, inner, finger_base_z),
              Eigen::Vector3d(finger_half_x, outer, finger_tip_z));
}

std::vector<Aabb> HandModel::parts(double opening) const {
  std::vector<Aabb> out{palm};
  if (include_camera) out.push_back(camera);
  out.push_back(finger(opening, -1));
  out.push_back(finger(opening, +1));
  return out;
}

}  // namespace nbvgrasp::grasp
