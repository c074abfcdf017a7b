// Simbody implementation of sim::PhysicsBackend: the only translation unit that includes
// <Simbody.h>.
//
// Model (docs/ENGINES.md): the table is a HalfSpace on Ground (rotated so that its outward normal
// is +z); objects are Free bodies whose frame is the object (COM) frame, with refined catalog
// collision meshes as ContactGeometry::TriangleMesh surfaces (elastic-foundation contact); the
// Panda is a chain of Pin mobilizers whose F frames are the DH frames at q = 0, so that each Pin
// angle is the joint angle and each body frame the DH link frame; the hand is welded to link 7 and
// carries two Slider fingers with box-mesh pads. Simbody silently ignores unsupported shape pairs
// (brick-mesh, cylinder-anything), so every robot surface is a closed mesh too: capsule meshes on
// links 2-7, box meshes for the palm and fingers. Every robot surface is in one contact clique (no
// self-contact). Gravity is excluded on every robot body (a gravity-compensated arm). Joint drives
// are a Force::Custom: a velocity servo (v_d = Kp (q_d - q) or the commanded velocity, capped at
// the velocity limit and braked before the joint limits) whose torque saturates smoothly at the
// torque limit; MobilityLinearStops are the hard stops. Integration: CPodes (BDF, Newton) at
// accuracy 1e-3, stopping exactly at every step() end.

#include "nbvgrasp/backends/simbody_backend.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <Simbody.h>
#include <Eigen/Eigenvalues>

#include "contact_models.hpp"
#include "nbvgrasp/backends/backend_bodies.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::backends {

namespace {

using sim::BodyHandle;
using sim::BodyInfo;
using sim::BodyKind;
using sim::kNoBody;

// ---- engine constants (docs/ENGINES.md) ----
constexpr double kGravity = 9.81;
constexpr double kArmPositionGain = 20.0;        // 1/s: v_d = gain * (q_d - q), as the ODE backend
constexpr double kArmVelocityBandwidth = 200.0;  // rad/s: servo damping = bandwidth * M_ii(q0)
constexpr double kArmMinInertia = 0.01;          // kg m^2: floor of M_ii for the damping
constexpr double kLimitGain = 50.0;              // 1/s: v_d <= gain * (distance to the limit)
constexpr double kLimitBrake = 20.0;             // rad/s^2: v_d <= sqrt(2 a d) before a limit
constexpr double kStopStiffness = 1e4;           // N m/rad: hard joint stops beyond the limits
constexpr double kStopDissipation = 1.0;         // s/rad
// Fingers follow a reference that moves at the commanded speed toward the commanded width; the PD
// force toward it saturates smoothly at max_force, so a blocked finger pushes with max_force.
constexpr double kFingerStiffness = 1e4;        // N/m (saturates 5 mm behind the reference at 20 N)
constexpr double kFingerStopStiffness = 1e5;    // N/m
constexpr double kFingerStopDissipation = 1.0;  // s/m
// Integrator work bounds: internal steps per CPodes call, and per step() call before the
// integration counts as stalled (a PhysicsError: at the 5 ms maximum step a step() of 10 s needs
// 2000; a million means steps of a microsecond or less over a whole second).
constexpr int kInternalStepLimit = 20000;
constexpr long kMaxInternalSteps = 1000000;

SimTK::Vec3 to_vec3(const Eigen::Vector3d& v) { return SimTK::Vec3(v.x(), v.y(), v.z()); }
Eigen::Vector3d from_vec3(const SimTK::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

SimTK::Transform to_transform(const Pose& T) {
  SimTK::Mat33 R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = T.linear()(r, c);
  return SimTK::Transform(SimTK::Rotation(R), to_vec3(T.translation()));
}

Pose from_transform(const SimTK::Transform& X) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = X.R().asMat33()(r, c);
  T.translation() = from_vec3(X.p());
  return T;
}

Pose translation(const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.translation() = t;
  return T;
}

Pose rot_z(double angle) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

// Mass properties with the inertia about the body origin (Simbody's convention), from an inertia
// about the COM; throws InputError when the tensor is not physical.
SimTK::MassProperties mass_properties(double mass, const Eigen::Vector3d& com,
                                      const Eigen::Matrix3d& I, const std::string& what) {
  const Eigen::Matrix3d S = 0.5 * (I + I.transpose());
  const Eigen::Vector3d d = S.diagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(S);
  const Eigen::Vector3d p = eig.eigenvalues();
  const bool ok = mass > 0.0 && std::isfinite(mass) && S.allFinite() && p.minCoeff() > 0.0 &&
                  p[0] + p[1] >= p[2] * (1 - 1e-9) && p[0] + p[2] >= p[1] * (1 - 1e-9) &&
                  p[1] + p[2] >= p[0] * (1 - 1e-9) && d.minCoeff() > 0.0;
  if (!ok)
    throw InputError(
        what + ": mass " + std::to_string(mass) +
        " kg with this inertia tensor is not physical (positive definite, triangle inequality)");
  const SimTK::Inertia central(S(0, 0), S(1, 1), S(2, 2), S(0, 1), S(0, 2), S(1, 2));
  return SimTK::MassProperties(mass, to_vec3(com), central.shiftFromMassCenter(to_vec3(com), mass));
}

SimTK::ContactGeometry::TriangleMesh to_contact_mesh(const TriangleMesh& mesh,
                                                     const std::string& what) {
  const MeshTopology topo = analyze_topology(mesh);
  if (!topo.valid())
    throw InputError(what +
                     ": the contact mesh must be a closed, consistently oriented 2-manifold (" +
                     topo.describe() + ")");
  SimTK::Array_<SimTK::Vec3> vertices;
  SimTK::Array_<int> faces;
  vertices.reserve(static_cast<unsigned>(mesh.vertices.size()));
  for (const auto& v : mesh.vertices) vertices.push_back(to_vec3(v));
  faces.reserve(static_cast<unsigned>(3 * mesh.faces.size()));
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) faces.push_back(f[k]);
  try {
    return SimTK::ContactGeometry::TriangleMesh(vertices, faces);
  } catch (const std::exception& e) {
    throw InputError(what + ": Simbody rejected the contact mesh: " + e.what());
  }
}

struct Body {
  BodyInfo info;
  SimTK::MobilizedBody mobod;
};

enum class ArmMode { kPosition, kVelocity };

class SimbodyBackend;

// The joint and finger drives, evaluated by Simbody inside every force realization.
class DriveForce : public SimTK::Force::Custom::Implementation {
 public:
  explicit DriveForce(const SimbodyBackend* owner) : owner_(owner) {}
  void calcForce(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                 SimTK::Vector_<SimTK::Vec3>& particle_forces,
                 SimTK::Vector& mobility_forces) const override;
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0.0; }

 private:
  const SimbodyBackend* owner_;
};

class SimbodyBackend final : public BackendBodies {
 public:
  SimbodyBackend(const sim::BackendSetup& setup, const SimbodyOptions& options);
  SimbodyBackend(const SimbodyBackend&) = delete;
  SimbodyBackend& operator=(const SimbodyBackend&) = delete;

  std::string name() const override { return "simbody"; }
  sim::Capabilities capabilities() const override {
    sim::Capabilities c;
    c.contact_forces = true;
    c.rolling_friction = options_.linear_friction && cfg_.rolling_friction > 0.0;
    c.mesh_mesh_contact = true;
    std::ostringstream s;
    s << "Simbody CPodes (BDF, Newton), accuracy " << options_.accuracy
      << ", variable step <= " << options_.max_step << " s";
    c.integrator = s.str();
    return c;
  }

  void step(double duration) override;
  double time() const override { return static_cast<double>(steps_) * dt_; }
  double time_step() const override { return dt_; }

  Pose body_pose(BodyHandle h) const override {
    return from_transform(body(h).mobod.getBodyTransform(state()));
  }
  Eigen::Vector3d body_linear_velocity(BodyHandle h) const override {
    return from_vec3(body(h).mobod.getBodyOriginVelocity(state()));
  }
  Eigen::Vector3d body_angular_velocity(BodyHandle h) const override {
    return from_vec3(body(h).mobod.getBodyAngularVelocity(state()));
  }
  void set_object_pose(int i, const Pose& T) override;

  sim::ArmJoints joint_positions() const override;
  sim::ArmJoints joint_velocities() const override;
  void command_joint_positions(const sim::ArmJoints& q) override;
  void command_joint_velocities(const sim::ArmJoints& dq) override;
  void set_joint_positions(const sim::ArmJoints& q) override;
  void command_gripper(const sim::GripperCommand& c) override;
  double gripper_width() const override {
    require_robot();
    return sliders_[0].getOneQ(state(), 0) + sliders_[1].getOneQ(state(), 0);
  }
  void apply_object_wrench(int i, const Eigen::Vector3d& force,
                           const Eigen::Vector3d& torque) override;
  void inject_nan_velocity(int i) override;
  const std::vector<sim::Contact>& contacts() const override;
  // Simbody has no sleeping bodies: every object is always integrated.
  void wake_objects() override {}

  SimbodyStatistics statistics() const {
    SimbodyStatistics st = raw_statistics();
    st.steps_taken += stats_base_.steps_taken;
    st.steps_attempted += stats_base_.steps_attempted;
    st.realizations += stats_base_.realizations;
    st.error_test_failures += stats_base_.error_test_failures;
    st.convergence_failures += stats_base_.convergence_failures;
    st.newton_iterations += stats_base_.newton_iterations;
    return st;
  }

  /// Drive forces for the state (called by DriveForce).
  void compute_drives(const SimTK::State& s, SimTK::Vector& mobility_forces) const;
  /// External object wrenches of this step() call (called by DriveForce).
  void apply_wrenches(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces) const;

 private:
  BodyHandle add_body(BodyKind kind, const std::string& name, int index,
                      const SimTK::MobilizedBody& mobod);
  void build_objects(const sim::Scene& scene, const ObjectCatalog& catalog);
  void build_robot();
  void place_robot(SimTK::State& s, const sim::ArmJoints& q, double finger_opening);
  const Body& body(BodyHandle h) const {
    if (h < 0 || h >= static_cast<int>(bodies_.size()))
      throw InputError("body handle " + std::to_string(h) + " out of range");
    return bodies_[h];
  }
  const SimTK::State& state() const { return integ_->getState(); }
  void restart(const SimTK::State& s);
  void fail(const std::string& why);
  void check_health();
  SimTK::ContactMaterial material(double friction) const {
    return SimTK::ContactMaterial(options_.stiffness, options_.dissipation, friction, friction,
                                  0.0);
  }

  sim::BackendSetup setup_;
  SimbodyOptions options_;
  PhysicsConfig cfg_;
  double dt_ = 0.001;
  long steps_ = 0;
  double object_friction_ =
      1.0;  // per-material coefficients whose harmonic means give the pair values
  double table_friction_ = 1.0;

  SimTK::MultibodySystem system_;
  SimTK::SimbodyMatterSubsystem matter_;
  SimTK::GeneralForceSubsystem forces_;
  SimTK::ContactTrackerSubsystem tracker_;
  SimTK::CompliantContactSubsystem contact_;
  SimTK::Force::Gravity gravity_;
  SimTK::ContactCliqueId robot_clique_;
  std::unique_ptr<SimTK::CPodesIntegrator> integ_;

  std::vector<Body> bodies_;
  std::map<int, BodyHandle> handle_of_mobod_;  // MobilizedBodyIndex -> handle
  std::vector<SimTK::MobilizedBody::Free> objects_;

  // Robot.
  std::array<SimTK::MobilizedBody::Pin, 7> pins_;
  std::array<SimTK::MobilizedBody::Slider, 2> sliders_;
  sim::ArmJoints damping_ = sim::ArmJoints::Zero();  // servo damping (N m s/rad)
  ArmMode arm_mode_ = ArmMode::kPosition;
  sim::ArmJoints q_target_ = sim::ArmJoints::Zero();
  sim::ArmJoints dq_target_ = sim::ArmJoints::Zero();
  sim::GripperCommand gripper_;
  double finger_damping_ = 0.0;  // N s/m, critical for kFingerStiffness and the finger mass
  std::array<double, 2> finger_start_{};  // finger positions when the gripper command was given
  double gripper_time_ = 0.0;             // time of the gripper command
  // External wrenches (force, torque; world) per object for the current step() call.
  sim::ObjectWrenches wrenches_;

  // The integrator's own counters (reset by some of its initialize() calls).
  SimbodyStatistics raw_statistics() const {
    SimbodyStatistics st;
    if (!integ_initialized_) return st;  // the counters assert before the first initialize()
    st.steps_taken = integ_->getNumStepsTaken();
    st.steps_attempted = integ_->getNumStepsAttempted();
    st.realizations = integ_->getNumRealizations();
    st.error_test_failures = integ_->getNumErrorTestFailures();
    st.convergence_failures = integ_->getNumConvergenceTestFailures();
    st.newton_iterations = integ_->getNumIterations();
    return st;
  }
  bool integ_initialized_ = false;
  SimbodyStatistics stats_base_;  // statistics() = stats_base_ + raw_statistics()

  mutable std::vector<sim::Contact> contacts_;
  mutable bool contacts_valid_ = true;  // empty before the first step
};

void DriveForce::calcForce(const SimTK::State& state,
                           SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                           SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector& mobility_forces) const {
  owner_->compute_drives(state, mobility_forces);
  owner_->apply_wrenches(state, body_forces);
}

SimbodyBackend::SimbodyBackend(const sim::BackendSetup& setup, const SimbodyOptions& options)
    : BackendBodies(setup.robot),
      setup_(setup),
      options_(options),
      cfg_(setup.physics),
      matter_(system_),
      forces_(system_),
      tracker_(system_),
      contact_(system_, tracker_),
      gravity_(forces_, matter_, -SimTK::ZAxis, kGravity) {
  if (!setup.scene || !setup.catalog)
    throw InputError("physics backend: setup needs a scene and a catalog");
  dt_ = cfg_.time_step;
  if (!(dt_ > 0.0) || !std::isfinite(dt_))
    throw ConfigError("physics.time_step: must be positive, got " + std::to_string(dt_));
  if (!(options_.accuracy > 0.0) || !(options_.stiffness > 0.0) || !(options_.dissipation >= 0.0) ||
      !(options_.transition_velocity > 0.0) || !(options_.thickness > 0.0) ||
      !(options_.max_step > 0.0) || !(options_.object_max_edge > 0.0) ||
      !(options_.pad_max_edge > 0.0))
    throw ConfigError(
        "simbody options: accuracy, stiffness, transition velocity, thickness, max step and "
        "mesh edge lengths must be positive, dissipation >= 0");
  // Simbody combines the friction of two materials as their harmonic mean 2 a b / (a + b); objects
  // and robot get physics.friction, the table the value whose mean with it is
  // physics.table_friction.
  object_friction_ = cfg_.friction;
  const double tf = cfg_.table_friction;
  if (tf == 0.0) {
    table_friction_ = 0.0;
  } else if (2.0 * object_friction_ > tf) {
    table_friction_ = tf * object_friction_ / (2.0 * object_friction_ - tf);
  } else {
    throw ConfigError(
        "physics.table_friction = " + std::to_string(tf) +
        ": the Simbody backend combines friction coefficients as harmonic means and needs "
        "table_friction < 2 * physics.friction (" +
        std::to_string(2.0 * object_friction_) + ")");
  }
  contact_.setTransitionVelocity(options_.transition_velocity);
  if (options_.local_mesh_tracker)
    tracker_.adoptContactTracker(
        simbody_detail::new_local_mesh_mesh_tracker(options_.flat_mesh_trees));
  if (options_.flat_half_space_tracker)
    tracker_.adoptContactTracker(simbody_detail::new_flat_half_space_mesh_tracker());
  if (options_.linear_friction)
    contact_.adoptForceGenerator(
        simbody_detail::new_foundation_contact_force(cfg_.rolling_friction));

  // Table: Ground's half-space x > 0 rotated by +pi/2 about y occupies z < 0, outward normal +z.
  table_ = add_body(BodyKind::kTable, "table", -1, matter_.Ground());
  matter_.Ground().updBody().addContactSurface(
      SimTK::Transform(SimTK::Rotation(SimTK::Pi / 2, SimTK::YAxis), SimTK::Vec3(0)),
      SimTK::ContactSurface(SimTK::ContactGeometry::HalfSpace(), material(table_friction_),
                            options_.thickness));

  build_objects(*setup.scene, *setup.catalog);
  if (model_) build_robot();
  // Joint and finger drives (with a robot) and external object wrenches.
  SimTK::Force::Custom(forces_, new DriveForce(this));

  SimTK::State s = system_.realizeTopology();
  for (std::size_t k = 0; k < bodies_.size(); ++k)
    handle_of_mobod_[static_cast<int>(bodies_[k].mobod.getMobilizedBodyIndex())] =
        static_cast<BodyHandle>(k);
  system_.realizeModel(s);
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    objects_[i].setQToFitTransform(s, to_transform(setup.scene->objects[i].T_world_object));
    objects_[i].setUToFitVelocity(s, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
  }
  if (model_) {
    const robot::HandGeometry& hg = model_->description().hand;
    gripper_.width = std::clamp(setup.initial_gripper_width, 0.0, 2.0 * hg.finger_travel);
    gripper_.speed = 0.05;
    gripper_.max_force = 20.0;
    place_robot(s, setup.initial_joints, 0.5 * gripper_.width);
    finger_damping_ =
        2.0 * std::sqrt(kFingerStiffness * model_->description().inertial("finger").mass);
    // Servo damping from the joint-space inertia at the start configuration.
    system_.realize(s, SimTK::Stage::Position);
    SimTK::Matrix M;
    matter_.calcM(s, M);
    for (int i = 0; i < 7; ++i) {
      const int u = static_cast<int>(pins_[i].getFirstUIndex(s));
      damping_[i] = kArmVelocityBandwidth * std::max(kArmMinInertia, M(u, u));
    }
  }

  integ_ =
      std::make_unique<SimTK::CPodesIntegrator>(system_, SimTK::CPodes::BDF, SimTK::CPodes::Newton);
  integ_->setAccuracy(options_.accuracy);
  integ_->setMaximumStepSize(options_.max_step);
  // Stop exactly at every step() end: commands change there, and the next interval must start from
  // a state integrated with the previous commands only.
  integ_->setAllowInterpolation(false);
  // CPodes returns (and prints "mxstep steps taken before reaching tout") after 500 internal steps
  // by default; step() resumes after such a return, so the limit only sets how often it may
  // return. kInternalStepLimit keeps long step() calls quiet; kMaxInternalSteps bounds one call.
  integ_->setInternalStepLimit(kInternalStepLimit);
  restart(s);
}

BodyHandle SimbodyBackend::add_body(BodyKind kind, const std::string& name, int index,
                                    const SimTK::MobilizedBody& mobod) {
  Body b;
  b.info.handle = static_cast<BodyHandle>(bodies_.size());
  b.info.kind = kind;
  b.info.name = name;
  b.info.index = index;
  b.mobod = mobod;
  bodies_.push_back(b);
  infos_.push_back(b.info);
  return b.info.handle;
}

void SimbodyBackend::build_objects(const sim::Scene& scene, const ObjectCatalog& catalog) {
  std::map<std::string, SimTK::ContactGeometry::TriangleMesh> geometry;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& so = scene.objects[i];
    const ObjectInfo& info = catalog.get(so.id);
    const std::string what = "object " + std::to_string(i) + " (" + so.id + ")";
    auto it = geometry.find(so.id);
    if (it == geometry.end()) {
      const TriangleMesh refined =
          refine_mesh(catalog.collision_mesh(so.id), options_.object_max_edge, options_.max_faces);
      it = geometry.emplace(so.id, to_contact_mesh(refined, what + " collision mesh")).first;
    }
    SimTK::Body::Rigid rigid(mass_properties(info.mass, info.com, info.inertia, what));
    rigid.addContactSurface(
        SimTK::Transform(),
        SimTK::ContactSurface(it->second, material(object_friction_), options_.thickness));
    SimTK::MobilizedBody::Free free(matter_.Ground(), SimTK::Transform(), rigid,
                                    SimTK::Transform());
    objects_.push_back(free);
    object_bodies_.push_back(add_body(BodyKind::kObject, so.id, static_cast<int>(i), free));
  }
}

void SimbodyBackend::build_robot() {
  const robot::PandaModel& model = *model_;
  const robot::RobotDescription& d = model.description();
  const robot::JointLimits& lim = model.limits();
  const robot::HandGeometry& hg = d.hand;
  robot_clique_ = SimTK::ContactSurface::createNewContactClique();
  const SimTK::ContactMaterial robot_material = material(object_friction_);
  auto surface = [&](const TriangleMesh& mesh, const std::string& what) {
    SimTK::ContactSurface s(to_contact_mesh(mesh, what), robot_material, options_.thickness);
    s.joinClique(robot_clique_);
    return s;
  };

  // Link frames at q = 0: with F = T_{i-1,i}(0) and M = the link frame, each Pin angle is q_i.
  const std::array<Pose, 8> frames0 = model.link_poses(sim::ArmJoints::Zero());
  static const char* kLinkNames[7] = {"link1", "link2", "link3", "link4",
                                      "link5", "link6", "link7"};
  // Collision capsules from a link's joint origin to the next joint origin (as the ODE backend);
  // link 1 (the base column) gets none.
  // Radii from the robot description (largest capsule per link); link 1 has none here.
  std::array<double, 7> link_radius{};
  for (int i = 1; i < 7; ++i) link_radius[i] = d.link_radius(kLinkNames[i]);
  SimTK::MobilizedBody parent = matter_.Ground();
  for (int i = 0; i < 7; ++i) {
    const robot::LinkInertial& li = d.inertial(kLinkNames[i]);
    SimTK::Body::Rigid rigid(
        mass_properties(li.mass, li.com, li.inertia, std::string("robot ") + kLinkNames[i]));
    if (link_radius[i] > 0.0) {
      const Eigen::Vector3d end = (frames0[i].inverse() * frames0[i + 1]).translation();
      const double len = end.norm();
      Pose T_link_geom = Pose::Identity();
      if (len > 1e-9)
        T_link_geom.linear() =
            Eigen::Quaternion<double>::FromTwoVectors(Eigen::Vector3d::UnitZ(), end / len)
                .toRotationMatrix();
      rigid.addContactSurface(
          to_transform(T_link_geom),
          surface(capsule_mesh(link_radius[i], len), std::string("robot ") + kLinkNames[i]));
    }
    const Pose X_PF = i == 0 ? frames0[0] : Pose(frames0[i - 1].inverse() * frames0[i]);
    pins_[i] = SimTK::MobilizedBody::Pin(parent, to_transform(X_PF), rigid, SimTK::Transform());
    gravity_.setDefaultBodyIsExcluded(pins_[i].getMobilizedBodyIndex(), true);
    SimTK::Force::MobilityLinearStop(forces_, pins_[i], SimTK::MobilizerQIndex(0), kStopStiffness,
                                     kStopDissipation, lim.lower[i], lim.upper[i]);
    link_bodies_[i] =
        add_body(BodyKind::kLink, std::string("panda_") + kLinkNames[i], i + 1, pins_[i]);
    parent = pins_[i];
  }

  // Hand: welded to link 7. The palm block spans the hand frame from the flange (z = 0) to
  // z = palm_size.z; the D435 on its bracket is a box on the +x face (the boxes of the ODE backend
  // and of grasp::HandModel).
  const Pose T_link7_hand = frames0[6].inverse() * frames0[7] * d.T_flange_hand;
  {
    const robot::LinkInertial& hi = d.inertial("hand");
    SimTK::Body::Rigid rigid(mass_properties(hi.mass, hi.com, hi.inertia, "robot hand"));
    rigid.addContactSurface(
        SimTK::Transform(),
        surface(refine_mesh(box_mesh(hg.palm_size, Eigen::Vector3d(0, 0, 0.5 * hg.palm_size.z())),
                            options_.object_max_edge, options_.max_faces),
                "robot palm"));
    const Eigen::Vector3d camera = d.T_hand_camera.translation() + Eigen::Vector3d(0, 0, -0.013);
    rigid.addContactSurface(
        SimTK::Transform(),
        surface(refine_mesh(box_mesh(Eigen::Vector3d(0.025, 0.09, 0.03), camera),
                            options_.object_max_edge, options_.max_faces),
                "robot camera"));
    SimTK::MobilizedBody::Weld hand(pins_[6], to_transform(T_link7_hand), rigid,
                                    SimTK::Transform());
    gravity_.setDefaultBodyIsExcluded(hand.getMobilizedBodyIndex(), true);
    hand_ = add_body(BodyKind::kHand, "panda_hand", -1, hand);
  }

  // Fingers: slider F frames on the hand with x along the finger's opening direction (+y of the
  // finger frame); M = the finger frame turned so that its +y is the slider axis. Slider q =
  // opening per finger.
  const robot::LinkInertial& fi = d.inertial("finger");
  const Pose R_x_to_y = rot_z(M_PI / 2);
  const double pad_bottom = hg.pad_center_z - 0.5 * hg.pad_size.z();
  const TriangleMesh pad =
      refine_mesh(box_mesh(hg.pad_size, Eigen::Vector3d(0, 0.5 * hg.pad_size.y(), hg.pad_center_z)),
                  options_.pad_max_edge, options_.max_faces);
  // Finger body above the pad, its inner face 2 mm behind the pad's so that only the pads grip.
  const TriangleMesh finger_block =
      refine_mesh(box_mesh(Eigen::Vector3d(hg.pad_size.x() + 0.003, hg.pad_size.y(), pad_bottom),
                           Eigen::Vector3d(0, 0.002 + 0.5 * hg.pad_size.y(), 0.5 * pad_bottom)),
                  options_.object_max_edge, options_.max_faces);
  SimTK::MobilizedBody hand_mobod = bodies_[hand_].mobod;  // a handle to the same body
  for (int f = 0; f < 2; ++f) {
    SimTK::Body::Rigid rigid(mass_properties(fi.mass, fi.com, fi.inertia, "robot finger"));
    rigid.addContactSurface(SimTK::Transform(), surface(pad, "robot finger pad"));
    rigid.addContactSurface(SimTK::Transform(), surface(finger_block, "robot finger"));
    const Pose X_hand_F = translation(Eigen::Vector3d(0, 0, hg.finger_origin_z)) *
                          rot_z(f == 0 ? 0.0 : M_PI) * R_x_to_y;
    sliders_[f] = SimTK::MobilizedBody::Slider(hand_mobod, to_transform(X_hand_F), rigid,
                                               to_transform(R_x_to_y));
    gravity_.setDefaultBodyIsExcluded(sliders_[f].getMobilizedBodyIndex(), true);
    SimTK::Force::MobilityLinearStop(forces_, sliders_[f], SimTK::MobilizerQIndex(0),
                                     kFingerStopStiffness, kFingerStopDissipation, 0.0,
                                     hg.finger_travel);
    fingers_[f] = add_body(BodyKind::kFinger, f == 0 ? "panda_leftfinger" : "panda_rightfinger", f,
                           sliders_[f]);
  }
}

void SimbodyBackend::place_robot(SimTK::State& s, const sim::ArmJoints& q, double finger_opening) {
  for (int i = 0; i < 7; ++i) {
    pins_[i].setOneQ(s, 0, q[i]);
    pins_[i].setOneU(s, 0, 0.0);
  }
  const double p = std::clamp(finger_opening, 0.0, model_->description().hand.finger_travel);
  for (int f = 0; f < 2; ++f) {
    sliders_[f].setOneQ(s, 0, p);
    sliders_[f].setOneU(s, 0, 0.0);
  }
  arm_mode_ = ArmMode::kPosition;
  q_target_ = model_->clamp_to_limits(q);
  dq_target_.setZero();
  finger_start_ = {p, p};
  gripper_time_ = s.getTime();
}

void SimbodyBackend::restart(const SimTK::State& s) {
  const SimbodyStatistics before = statistics();
  try {
    integ_->initialize(s);
    integ_initialized_ = true;
    const SimbodyStatistics raw = raw_statistics();
    stats_base_.steps_taken = before.steps_taken - raw.steps_taken;
    stats_base_.steps_attempted = before.steps_attempted - raw.steps_attempted;
    stats_base_.realizations = before.realizations - raw.realizations;
    stats_base_.error_test_failures = before.error_test_failures - raw.error_test_failures;
    stats_base_.convergence_failures = before.convergence_failures - raw.convergence_failures;
    stats_base_.newton_iterations = before.newton_iterations - raw.newton_iterations;
    system_.realize(integ_->getState(), SimTK::Stage::Acceleration);
  } catch (const std::exception& e) {
    fail(std::string("simbody: cannot initialize the integrator: ") + e.what());
  }
}

void SimbodyBackend::set_object_pose(int i, const Pose& T) {
  if (!is_valid_pose(T))
    throw InputError("set_object_pose: object " + std::to_string(i) + ": invalid pose");
  object_body(i);  // range check
  SimTK::State s = integ_->getState();
  objects_[i].setQToFitTransform(s, to_transform(T));
  objects_[i].setUToFitVelocity(s, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
  restart(s);
}

void SimbodyBackend::apply_object_wrench(int i, const Eigen::Vector3d& force,
                                         const Eigen::Vector3d& torque) {
  object_body(i);  // range check
  wrenches_.add(i, force, torque);
  // The force is a discontinuity: CPodes' multistep history must not reach across it.
  restart(integ_->getState());
}

void SimbodyBackend::apply_wrenches(const SimTK::State& s,
                                    SimTK::Vector_<SimTK::SpatialVec>& body_forces) const {
  for (const auto& [i, w] : wrenches_.by_object()) {
    // The object frame is its COM frame: the force acts at the body origin.
    objects_[i].applyForceToBodyPoint(s, SimTK::Vec3(0), to_vec3(w.first), body_forces);
    objects_[i].applyBodyTorque(s, to_vec3(w.second), body_forces);
  }
}

void SimbodyBackend::inject_nan_velocity(int i) {
  object_body(i);  // range check
  SimTK::State s = integ_->getState();
  const SimTK::Vec3 nan(std::numeric_limits<double>::quiet_NaN());
  try {
    objects_[i].setUToFitVelocity(s, SimTK::SpatialVec(nan, nan));
    restart(s);  // Simbody may already refuse the state here
  } catch (const PhysicsError&) {
    // restart() marked the backend unhealthy; the next step() throws.
  } catch (const std::exception& e) {
    health_ = std::string("simbody: non-finite state injected: ") + e.what();
  }
}

sim::ArmJoints SimbodyBackend::joint_positions() const {
  require_robot();
  sim::ArmJoints q;
  for (int i = 0; i < 7; ++i) q[i] = pins_[i].getOneQ(state(), 0);
  return q;
}

sim::ArmJoints SimbodyBackend::joint_velocities() const {
  require_robot();
  sim::ArmJoints dq;
  for (int i = 0; i < 7; ++i) dq[i] = pins_[i].getOneU(state(), 0);
  return dq;
}

void SimbodyBackend::command_joint_positions(const sim::ArmJoints& q) {
  require_robot();
  if (!q.allFinite()) throw InputError("command_joint_positions: non-finite joint target");
  arm_mode_ = ArmMode::kPosition;
  q_target_ = model_->clamp_to_limits(q);
}

void SimbodyBackend::command_joint_velocities(const sim::ArmJoints& dq) {
  require_robot();
  if (!dq.allFinite()) throw InputError("command_joint_velocities: non-finite joint velocity");
  arm_mode_ = ArmMode::kVelocity;
  dq_target_ = dq;
}

void SimbodyBackend::set_joint_positions(const sim::ArmJoints& q) {
  require_robot();
  if (!q.allFinite() || !model_->within_limits(q, 1e-9))
    throw InputError("set_joint_positions: configuration outside the joint limits");
  SimTK::State s = integ_->getState();
  place_robot(s, q, 0.5 * gripper_width());
  restart(s);
}

void SimbodyBackend::command_gripper(const sim::GripperCommand& c) {
  require_robot();
  if (!std::isfinite(c.width) || !std::isfinite(c.speed) || !std::isfinite(c.max_force) ||
      c.speed <= 0 || c.max_force < 0)
    throw InputError("command_gripper: width, speed (> 0) and max_force (>= 0) must be finite");
  gripper_ = c;
  for (int f = 0; f < 2; ++f) finger_start_[f] = sliders_[f].getOneQ(state(), 0);
  gripper_time_ = integ_->getTime();
}

// Largest speed toward a limit `d` away (negative d: beyond it, drive back).
double toward_limit(double d, double gain, double brake) {
  if (d <= 0.0) return gain * d;
  return std::min(gain * d, std::sqrt(2.0 * brake * d));
}

void SimbodyBackend::compute_drives(const SimTK::State& s, SimTK::Vector& mobility_forces) const {
  if (!model_) return;
  const robot::JointLimits& lim = model_->limits();
  for (int i = 0; i < 7; ++i) {
    const double q = pins_[i].getOneQ(s, 0);
    const double v = pins_[i].getOneU(s, 0);
    double vd =
        arm_mode_ == ArmMode::kPosition ? kArmPositionGain * (q_target_[i] - q) : dq_target_[i];
    vd = std::clamp(vd, -lim.velocity[i], lim.velocity[i]);
    vd = std::min(vd, toward_limit(lim.upper[i] - q, kLimitGain, kLimitBrake));
    vd = std::max(vd, -toward_limit(q - lim.lower[i], kLimitGain, kLimitBrake));
    const double tmax = lim.torque[i];
    const double tau = tmax * std::tanh(damping_[i] * (vd - v) / tmax);
    pins_[i].applyOneMobilityForce(s, 0, tau, mobility_forces);
  }
  const robot::HandGeometry& hg = model_->description().hand;
  const double target = 0.5 * std::clamp(gripper_.width, 0.0, 2.0 * hg.finger_travel);
  const double speed = std::min(gripper_.speed, hg.finger_velocity);
  const double fmax = gripper_.max_force;
  if (fmax <= 0.0) return;
  const double elapsed = std::max(0.0, s.getTime() - gripper_time_);
  for (int f = 0; f < 2; ++f) {
    const double dist = target - finger_start_[f];
    double p_ref = target, v_ref = 0.0;
    if (speed * elapsed < std::abs(dist)) {
      v_ref = dist > 0 ? speed : -speed;
      p_ref = finger_start_[f] + v_ref * elapsed;
    }
    const double p = sliders_[f].getOneQ(s, 0);
    const double v = sliders_[f].getOneU(s, 0);
    const double pd = kFingerStiffness * (p_ref - p) + finger_damping_ * (v_ref - v);
    sliders_[f].applyOneMobilityForce(s, 0, fmax * std::tanh(pd / fmax), mobility_forces);
  }
}

void SimbodyBackend::fail(const std::string& why) {
  health_ = why;
  wrenches_.clear();
  throw PhysicsError(health_);
}

void SimbodyBackend::check_health() {
  const SimTK::State& s = state();
  for (const Body& b : bodies_) {
    if (b.info.kind == BodyKind::kTable) continue;
    const SimTK::Transform X = b.mobod.getBodyTransform(s);
    const Eigen::Vector3d p = from_vec3(X.p());
    const Eigen::Vector3d v = from_vec3(b.mobod.getBodyOriginVelocity(s));
    const Eigen::Vector3d w = from_vec3(b.mobod.getBodyAngularVelocity(s));
    bool finite_r = true;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) finite_r = finite_r && std::isfinite(X.R().asMat33()(r, c));
    std::ostringstream why;
    if (!p.allFinite() || !v.allFinite() || !w.allFinite() || !finite_r)
      why << "non-finite state";
    else if (p.norm() > setup_.max_distance)
      why << "position " << p.norm() << " m from the origin, beyond " << setup_.max_distance
          << " m";
    else if (v.norm() > setup_.max_speed)
      why << "speed " << v.norm() << " m/s beyond " << setup_.max_speed << " m/s";
    else if (w.norm() > setup_.max_angular_speed)
      why << "angular speed " << w.norm() << " rad/s beyond " << setup_.max_angular_speed
          << " rad/s";
    else
      continue;
    std::ostringstream msg;
    msg << "simbody: blow-up at t = " << time() << " s: body '" << b.info.name
        << "': " << why.str();
    fail(msg.str());
  }
}

void SimbodyBackend::step(double duration) {
  if (!health_.empty()) throw PhysicsError(health_ + " (the simulation cannot continue)");
  if (!std::isfinite(duration) || duration < 0.0)
    throw InputError("step: duration must be finite and >= 0");
  long n = std::lround(duration / dt_);
  if (n == 0 && duration > 0.0) n = 1;
  if (n == 0) return;
  const long target = steps_ + n;
  const double t_end = static_cast<double>(target) * dt_;
  try {
    const long steps0 = integ_->getNumStepsAttempted();
    while (true) {
      const SimTK::Integrator::SuccessfulStepStatus status = integ_->stepTo(t_end);
      if (integ_->isSimulationOver()) {
        fail(
            "simbody: the integrator stopped at t = " + std::to_string(integ_->getTime()) +
            " s: " + SimTK::Integrator::getTerminationReasonString(integ_->getTerminationReason()));
      }
      if (status == SimTK::Integrator::ReachedReportTime || integ_->getTime() >= t_end) break;
      const long taken = integ_->getNumStepsAttempted() - steps0;
      if (taken > kMaxInternalSteps) {
        std::ostringstream msg;
        msg << "simbody: the integration stalled at t = " << integ_->getTime() << " s: " << taken
            << " internal steps in this step() call (last step "
            << integ_->getPreviousStepSizeTaken() << " s)";
        fail(msg.str());
      }
    }
  } catch (const PhysicsError&) {
    throw;
  } catch (const std::exception& e) {
    fail("simbody: integration failed at t = " + std::to_string(integ_->getTime()) +
         " s: " + e.what());
  }
  steps_ = target;
  contacts_valid_ = false;
  const bool had_wrenches = !wrenches_.empty();
  wrenches_.clear();
  check_health();
  if (had_wrenches) restart(integ_->getState());  // the wrenches end here: a discontinuity
}

const std::vector<sim::Contact>& SimbodyBackend::contacts() const {
  if (contacts_valid_) return contacts_;
  contacts_.clear();
  const SimTK::State& s = state();
  system_.realize(s, SimTK::Stage::Velocity);
  const SimTK::ContactSnapshot& snapshot = tracker_.getActiveContacts(s);
  const int n = contact_.getNumContactForces(s);
  for (int k = 0; k < n; ++k) {
    const SimTK::ContactForce& cf = contact_.getContactForce(s, k);
    const SimTK::Contact& c = snapshot.getContactById(cf.getContactId());
    const SimTK::ContactSurfaceIndex s1 = c.getSurface1(), s2 = c.getSurface2();
    const SimTK::MobilizedBody& m1 = tracker_.getMobilizedBody(s1);
    const SimTK::MobilizedBody& m2 = tracker_.getMobilizedBody(s2);
    const BodyHandle h1 = handle_of_mobod_.at(static_cast<int>(m1.getMobilizedBodyIndex()));
    const BodyHandle h2 = handle_of_mobod_.at(static_cast<int>(m2.getMobilizedBodyIndex()));
    if (h1 == h2) continue;
    const SimTK::Transform X_G1 = m1.getBodyTransform(s) * tracker_.getContactSurfaceTransform(s1);
    const SimTK::Transform X_G2 = m2.getBodyTransform(s) * tracker_.getContactSurfaceTransform(s2);
    const SimTK::ContactGeometry& g1 = tracker_.getContactSurface(s1).getShape();
    const SimTK::ContactGeometry& g2 = tracker_.getContactSurface(s2).getShape();
    // Normal from surface 1 toward surface 2: a half-space's outward normal, else the area-weighted
    // outward normals of the faces inside the other surface (surface 1's minus surface 2's).
    Eigen::Vector3d n12 = Eigen::Vector3d::Zero();
    double depth = 0.0;
    using HalfSpace = SimTK::ContactGeometry::HalfSpace;
    using Mesh = SimTK::ContactGeometry::TriangleMesh;
    if (HalfSpace::isInstance(g1)) n12 = from_vec3(X_G1.R() * HalfSpace::getAs(g1).getNormal());
    if (HalfSpace::isInstance(g2)) n12 = -from_vec3(X_G2.R() * HalfSpace::getAs(g2).getNormal());
    if (SimTK::TriangleMeshContact::isInstance(c)) {
      const SimTK::TriangleMeshContact& tc = SimTK::TriangleMeshContact::getAs(c);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      auto accumulate = [&](const SimTK::ContactGeometry& g, const std::set<int>& faces,
                            const SimTK::Transform& X_G, const SimTK::ContactGeometry& other,
                            const SimTK::Transform& X_Go, double sign) {
        if (!Mesh::isInstance(g)) return;
        const Mesh& mesh = Mesh::getAs(g);
        const SimTK::Transform X_oG = ~X_Go;
        const std::size_t stride = std::max<std::size_t>(1, faces.size() / 64);
        std::size_t idx = 0;
        for (int f : faces) {
          sum += sign * mesh.getFaceArea(f) * from_vec3(X_G.R() * mesh.getFaceNormal(f));
          if (idx++ % stride != 0) continue;
          const SimTK::Vec3 p_G = X_G * mesh.findCentroid(f);
          bool inside = false;
          SimTK::UnitVec3 normal;
          const SimTK::Vec3 nearest = other.findNearestPoint(X_oG * p_G, inside, normal);
          if (inside) depth = std::max(depth, (X_Go * nearest - p_G).norm());
        }
      };
      accumulate(g1, tc.getSurface1Faces(), X_G1, g2, X_G2, 1.0);
      accumulate(g2, tc.getSurface2Faces(), X_G2, g1, X_G1, -1.0);
      if (n12.isZero() && sum.norm() > 0.0) n12 = sum.normalized();
    }
    if (n12.isZero()) n12 = from_vec3(cf.getForceOnSurface2()[1]).normalized();
    if (!n12.allFinite()) continue;
    sim::Contact out;
    out.a = std::min(h1, h2);
    out.b = std::max(h1, h2);
    out.position = from_vec3(cf.getContactPoint());
    out.normal = out.b == h2 ? n12 : Eigen::Vector3d(-n12);
    out.depth = depth;
    out.normal_force = std::max(0.0, from_vec3(cf.getForceOnSurface2()[1]).dot(n12));
    contacts_.push_back(out);
  }
  contacts_valid_ = true;
  return contacts_;
}

}  // namespace

SimbodyStatistics simbody_statistics(const sim::PhysicsBackend& backend) {
  const auto* b = dynamic_cast<const SimbodyBackend*>(&backend);
  if (!b)
    throw InputError("simbody_statistics: backend '" + backend.name() +
                     "' is not the Simbody backend");
  return b->statistics();
}

std::unique_ptr<sim::PhysicsBackend> make_simbody_backend(const sim::BackendSetup& setup,
                                                          const SimbodyOptions& options) {
  return std::make_unique<SimbodyBackend>(setup, options);
}

}  // namespace nbvgrasp::backends
