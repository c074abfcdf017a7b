#pragma once

// Engine-agnostic physics interface (DESIGN.md section 6). A backend is built once from a
// declarative description (scene + catalog + robot), which suits engines with a fixed topology such
// as Simbody; afterwards only states and commands change. Bodies are addressed by small integer
// handles and an engine reports what it can do through Capabilities (gz-physics "features" in small
// form).

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/robot/robot_description.hpp"

namespace nbvgrasp {
class ObjectCatalog;
namespace robot {
class PandaModel;
}
}  // namespace nbvgrasp

namespace nbvgrasp::sim {

struct Scene;

/// Arm joint vector of the Panda (7 revolute joints).
using ArmJoints = robot::Joints;

/// Opaque body handle: an index into PhysicsBackend::bodies().
using BodyHandle = int;
inline constexpr BodyHandle kNoBody = -1;

enum class BodyKind { kTable, kObject, kLink, kHand, kFinger };

const char* to_string(BodyKind kind);

struct BodyInfo {
  BodyHandle handle = kNoBody;
  BodyKind kind = BodyKind::kTable;
  std::string
      name;  ///< "table", the object's catalog id, "panda_link3", "panda_hand", "panda_leftfinger"
  int index =
      -1;  ///< object: index in the scene; link: 1..7; finger: 0 = left (+y of the hand), 1 = right
};

/// One contact point of the last internal step.
struct Contact {
  BodyHandle a = kNoBody;  ///< a < b
  BodyHandle b = kNoBody;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< world (m)
  Eigen::Vector3d normal =
      Eigen::Vector3d::UnitZ();  ///< unit, world; the force on b is +normal_force * normal
  double depth = 0.0;            ///< penetration (m), >= 0
  double normal_force = 0.0;     ///< N; 0 if !Capabilities::contact_forces
};

/// What an engine supports; callers (and the shared test suite) check these instead of engine
/// names.
struct Capabilities {
  bool contact_forces = false;     ///< Contact::normal_force is measured
  bool rolling_friction = false;   ///< physics.rolling_friction has an effect
  bool mesh_mesh_contact = false;  ///< object-object contact between triangle meshes
  bool sleeping = false;           ///< resting objects sleep (physics.sleep_*); see contacts()
  std::string integrator;          ///< e.g. "ODE QuickStep, 50 iterations"
};

/// Parallel-jaw gripper command (Franka Hand "grasp"/"move" in one): the fingers move symmetrically
/// toward `width` at up to `speed` (m/s, per finger) and push with at most `max_force` (N, per
/// finger).
struct GripperCommand {
  double width = 0.08;
  double speed = 0.05;
  double max_force = 20.0;
};

/// Everything a backend is built from. The pointers must stay valid while the backend is being
/// built.
struct BackendSetup {
  const Scene* scene = nullptr;              ///< required; objects are built in scene order
  const ObjectCatalog* catalog = nullptr;    ///< required; collision meshes, mass, inertia
  const robot::PandaModel* robot = nullptr;  ///< nullptr: no robot (objects and table only)
  PhysicsConfig physics;                     ///< time step and contact parameters
  ArmJoints initial_joints =
      ArmJoints::Zero();  ///< arm start configuration (must be within limits)
  double initial_gripper_width = 0.08;
  /// Simulated time bounds the blow-up check uses: any body beyond `max_distance` from the world
  /// origin (m), faster than `max_speed` (m/s) or spinning faster than `max_angular_speed` (rad/s)
  /// is a blow-up.
  double max_distance = 5.0;
  double max_speed = 20.0;
  double max_angular_speed = 300.0;
};

/// External wrenches on objects for the next PhysicsBackend::step() call (apply_object_wrench),
/// summed per object. Shared by the engines so that checking and summing are the same in both.
class ObjectWrenches {
 public:
  /// Adds (force, torque) on object i; InputError naming the object unless both are finite.
  void add(int i, const Eigen::Vector3d& force, const Eigen::Vector3d& torque);
  bool empty() const { return by_object_.empty(); }
  void clear() { by_object_.clear(); }
  /// (force, torque) per object index, in index order.
  const std::map<int, std::pair<Eigen::Vector3d, Eigen::Vector3d>>& by_object() const {
    return by_object_;
  }

 private:
  std::map<int, std::pair<Eigen::Vector3d, Eigen::Vector3d>> by_object_;
};

/// A physics engine with a table (plane z = 0), the scene's objects and optionally a Panda with a
/// Franka Hand. Thread safety: one instance must be used by one thread at a time.
class PhysicsBackend {
 public:
  virtual ~PhysicsBackend() = default;

  virtual std::string name() const = 0;
  virtual Capabilities capabilities() const = 0;

  /// Advances by `duration` seconds in whole internal steps of physics.time_step (rounded to the
  /// nearest count, at least one when duration > 0). Throws PhysicsError on a blow-up (non-finite
  /// state, a body beyond the distance/speed bounds); the backend is then unhealthy and every later
  /// step throws.
  virtual void step(double duration) = 0;
  virtual double time() const = 0;
  virtual double time_step() const = 0;
  virtual bool healthy() const = 0;
  /// Why the backend is unhealthy (empty while healthy).
  virtual std::string health_message() const = 0;

  // ---- bodies ----
  virtual const std::vector<BodyInfo>& bodies() const = 0;
  virtual int num_objects() const = 0;
  virtual BodyHandle table_body() const = 0;
  virtual BodyHandle object_body(int object_index) const = 0;
  /// Frame of a body: the object frame for objects (catalog meshes are centred on the COM), the DH
  /// link frame for links, the hand frame (panda_hand) for the hand, the finger frame for fingers.
  virtual Pose body_pose(BodyHandle body) const = 0;
  /// Linear velocity of the body frame's origin and angular velocity, both in world coordinates.
  virtual Eigen::Vector3d body_linear_velocity(BodyHandle body) const = 0;
  virtual Eigen::Vector3d body_angular_velocity(BodyHandle body) const = 0;

  Pose object_pose(int object_index) const { return body_pose(object_body(object_index)); }
  /// Teleports an object (velocity set to zero); for tests and scene construction.
  virtual void set_object_pose(int object_index, const Pose& T_world_object) = 0;

  // ---- robot (all throw InputError when !has_robot()) ----
  virtual bool has_robot() const = 0;
  virtual BodyHandle link_body(int link) const = 0;  ///< link 1..7
  virtual BodyHandle hand_body() const = 0;
  virtual BodyHandle finger_body(int finger) const = 0;  ///< 0 = left, 1 = right
  virtual ArmJoints joint_positions() const = 0;
  virtual ArmJoints joint_velocities() const = 0;
  /// Position targets: each joint is driven at v = Kp (q_d - q), capped at the joint's velocity
  /// limit, with at most the joint's torque limit, until the next command. Targets beyond the joint
  /// limits are clamped to them.
  virtual void command_joint_positions(const ArmJoints& q_target) = 0;
  /// Velocity targets (rad/s), capped at the velocity limits and zeroed when they would drive a
  /// joint past its limit; torque limited. Held until the next command.
  virtual void command_joint_velocities(const ArmJoints& dq_target) = 0;
  /// Teleports the arm (zero velocity) and holds it there; for tests and trial starts.
  virtual void set_joint_positions(const ArmJoints& q) = 0;
  /// Frame of the engine's hand body (measured, not planned).
  Pose hand_pose() const { return body_pose(hand_body()); }
  virtual void command_gripper(const GripperCommand& command) = 0;
  /// Measured opening between the finger pads (m).
  virtual double gripper_width() const = 0;

  // ---- disturbances and fault injection ----
  /// Adds an external force (N, world, through the object's centre of mass) and torque (N m, world)
  /// on object `object_index` for the duration of the next step() call only (calls before it add
  /// up). For disturbance tests and fault injection: an absurd force makes that step a blow-up,
  /// reported as PhysicsError. Non-finite values or a bad index throw InputError.
  virtual void apply_object_wrench(int object_index, const Eigen::Vector3d& force,
                                   const Eigen::Vector3d& torque) = 0;
  /// Fault injection: overwrites the object's linear and angular velocity with NaN, as a diverged
  /// solver would leave them. The backend must detect it: the next step() throws PhysicsError and
  /// the backend stays unhealthy.
  virtual void inject_nan_velocity(int object_index) = 0;

  // ---- contacts ----
  /// Contact points of the last internal step (empty before the first step). With
  /// Capabilities::sleeping, a pair with no awake body in it (two sleeping objects, a sleeping
  /// object and the table) is neither simulated nor listed; call wake_objects() and step once to
  /// list every contact.
  virtual const std::vector<Contact>& contacts() const = 0;
  /// Wakes every sleeping object (no effect on an engine without Capabilities::sleeping). Moving an
  /// object (set_object_pose) or pushing it (apply_object_wrench) wakes it too.
  virtual void wake_objects() = 0;
};

/// Sum of the normal forces between two bodies in the last step (order does not matter).
double contact_force(const std::vector<Contact>& contacts, BodyHandle a, BodyHandle b);
/// True when the two bodies have at least one contact point in the last step.
bool in_contact(const std::vector<Contact>& contacts, BodyHandle a, BodyHandle b);
/// Bodies touching `body` in the last step, sorted, without duplicates.
std::vector<BodyHandle> touching(const std::vector<Contact>& contacts, BodyHandle body);

using BackendFactory = std::function<std::unique_ptr<PhysicsBackend>(const BackendSetup&)>;

/// Registers (or replaces) a backend by name. Thread-safe.
void register_backend(const std::string& name, BackendFactory factory);
/// Registered names, sorted.
std::vector<std::string> backend_names();
/// Validates the setup (sim::validate_scene: known ids, valid poses, nothing inside the table;
/// initial joints within limits; a valid physics configuration) and builds the named backend. An
/// unknown name throws NotFoundError listing the registered names (call register_builtin_backends()
/// from nbvgrasp/backends/register_backends.hpp first).
std::unique_ptr<PhysicsBackend> make_backend(const std::string& name, const BackendSetup& setup);

}  // namespace nbvgrasp::sim
