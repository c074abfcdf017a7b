#include "nbvgrasp/core/geometry.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <vector>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp {

Pose pose_from_xyz_quat(const Eigen::Vector3d& position, const Eigen::Vector4d& q,
                        const std::string& what) {
  if (!position.allFinite()) throw InputError(what + ": position is not finite");
  if (!q.allFinite()) throw InputError(what + ": quaternion is not finite");
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-6) {
    std::ostringstream os;
    os << what << ": quaternion (x, y, z, w) has norm " << norm << ", expected a unit quaternion";
    throw InputError(os.str());
  }
  Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  quat.normalize();
  Pose T = Pose::Identity();
  T.linear() = quat.toRotationMatrix();
  T.translation() = position;
  return T;
}

Pose parse_pose(const std::string& text, const std::string& what) {
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      values.push_back(std::stod(item, &used));
      if (item.find_first_not_of(" \t", used) != std::string::npos) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw InputError(what + ": '" + item + "' is not a number in '" + text + "'");
    }
  }
  if (values.size() != 7)
    throw InputError(what + ": expected 7 comma-separated numbers x,y,z,qx,qy,qz,qw, got " +
                     std::to_string(values.size()));
  return pose_from_xyz_quat(Eigen::Vector3d(values[0], values[1], values[2]),
                            Eigen::Vector4d(values[3], values[4], values[5], values[6]), what);
}

Eigen::Vector4d quat_xyzw(const Pose& pose) {
  Eigen::Quaterniond q(pose.rotation());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
}

std::string format_pose(const Pose& pose) {
  const Eigen::Vector4d q = quat_xyzw(pose);
  const Eigen::Vector3d p = pose.translation();
  std::ostringstream os;
  os << std::setprecision(17) << p.x() << "," << p.y() << "," << p.z() << "," << q[0] << "," << q[1]
     << "," << q[2] << "," << q[3];
  return os.str();
}

Pose look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  Eigen::Vector3d z = target - eye;
  if (z.norm() < 1e-12) throw InputError("look_at: eye and target coincide");
  z.normalize();
  // Image down (+y) should point along -up, i.e. x = y cross z with y = -up projected.
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitX());
  if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitY());
  // With the camera looking along z and up given, x = -(up cross z) = z cross up points right.
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Pose T = Pose::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

Pose interpolate(const Pose& a, const Pose& b, double t) {
  const Eigen::Quaterniond qa(a.rotation());
  const Eigen::Quaterniond qb(b.rotation());
  Pose T = Pose::Identity();
  T.linear() = qa.slerp(t, qb).toRotationMatrix();
  T.translation() = (1.0 - t) * a.translation() + t * b.translation();
  return T;
}

double rotation_distance(const Pose& a, const Pose& b) {
  const Eigen::AngleAxisd aa(a.rotation().transpose() * b.rotation());
  return std::abs(aa.angle());
}

double translation_distance(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm();
}

bool is_valid_pose(const Pose& pose, double tol) {
  if (!pose.matrix().allFinite()) return false;
  const Eigen::Matrix3d R = pose.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < tol &&
         std::abs(R.determinant() - 1.0) < tol;
}

}  // namespace nbvgrasp

namespace nbvgrasp {

Pose hemisphere_view(const Eigen::Vector3d& center, double radius, double azimuth_rad,
                     double elevation_rad) {
  const Eigen::Vector3d dir(std::cos(elevation_rad) * std::cos(azimuth_rad),
                            std::cos(elevation_rad) * std::sin(azimuth_rad),
                            std::sin(elevation_rad));
  const Eigen::Vector3d eye = center + radius * dir;
  // Near the pole, "up" is ill-defined: use the horizontal direction away from the azimuth's side.
  const Eigen::Vector3d up =
      std::abs(dir.z()) > 1.0 - 1e-9
          ? Eigen::Vector3d(-std::cos(azimuth_rad), -std::sin(azimuth_rad), 0.0)
          : Eigen::Vector3d::UnitZ();
  return look_at(eye, center, up);
}

}  // namespace nbvgrasp
