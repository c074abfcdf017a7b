// ODE implementation of sim::PhysicsBackend: the only translation unit that includes <ode/ode.h>.
//
// Model (docs/PHYSICS.md): table = plane z = 0; objects = trimesh geoms of the catalog collision
// meshes on bodies with the catalog mass and inertia (meshes are centred on the COM, so body frame
// = object frame); Panda = 7 link bodies at their COM with the reference inertials, hinge joints on
// the DH z axes with limit stops and velocity motors whose FMax is the joint's torque limit,
// gravity switched off on every robot body (a gravity-compensated arm); the hand is merged into
// link 7 (rigidly attached), two finger bodies on slider joints with velocity motors carry box
// pads.

#include "nbvgrasp/backends/ode_backend.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include <ode/ode.h>

#include "nbvgrasp/backends/backend_bodies.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"
#include "pad_contacts.hpp"
#include "table_contacts.hpp"

namespace nbvgrasp::backends {
namespace {

using sim::BodyHandle;
using sim::BodyInfo;
using sim::BodyKind;
using sim::kNoBody;

// ---- engine constants (docs/PHYSICS.md: measured settings that hold a grasp) ----
constexpr double kWorldErp = 0.2;
constexpr double kWorldCfm = 1e-6;
constexpr double kSurfaceLayer = 1e-4;          // m of allowed penetration before correction
constexpr double kMaxCorrectingVelocity = 0.1;  // m/s
constexpr int kQuickStepIterations = 50;
constexpr int kMaxContactsPerPair = 8;
constexpr double kGravity = 9.81;
// Joint limit stops: stiffer than the world's constraint defaults, so that the stops hold the
// limits within a milliradian even while other joints swing at full speed.
constexpr double kStopErp = 0.8;
constexpr double kStopCfm = 1e-8;
constexpr double kArmPositionGain = 20.0;     // 1/s: joint velocity = gain * position error
constexpr double kJointAcceleration = 10.0;   // rad/s^2 motor acceleration limit (Panda: 7.5-20)
constexpr double kFingerPositionGain = 20.0;  // 1/s
constexpr double kFingerInertiaScale = 100.0;
// The fingers' lateral mode (both moving the same way, the closing mode unchanged) is held by a
// spring-damper between them: the stiffness of the Franka Hand's mechanical coupling, explicit in
// ODE (stable for the 2 x 15 g fingers at 2 ms: omega h = 0.5), so that a held object cannot
// drift along the closing direction while each finger still pushes with exactly max_force.
constexpr double kFingerLateralStiffness = 2000.0;  // N/m: 1 N of lateral load shifts 0.5 mm
constexpr double kFingerLateralDamping = 8.0;       // N s/m: about half of critical
// Collision categories: robot bodies never collide with each other.
constexpr unsigned long kTableBit = 1u;
constexpr unsigned long kObjectBit = 2u;
constexpr unsigned long kRobotBit = 4u;

// ODE is built without per-thread collision caches (no ODE_EXT_mt_collisions in
// dGetConfiguration()), so collision detection and geom construction are serialised across all
// instances of this process.
std::mutex& ode_global_mutex() {
  static std::mutex m;
  return m;
}

void init_ode_for_this_thread() {
  static std::once_flag once;
  std::call_once(once, [] { dInitODE2(0); });
  dAllocateODEDataForThread(dAllocateMaskAll);
}

void to_ode_rotation(const Eigen::Matrix3d& R, dMatrix3 out) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out[4 * r + c] = R(r, c);
    out[4 * r + 3] = 0.0;
  }
}

Eigen::Matrix3d from_ode_rotation(const dReal* m) {
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = m[4 * r + c];
  return R;
}

void set_ode_body_pose(dBodyID b, const Pose& T) {
  dMatrix3 R;
  to_ode_rotation(T.linear(), R);
  dBodySetPosition(b, T.translation().x(), T.translation().y(), T.translation().z());
  dBodySetRotation(b, R);
}

Pose get_ode_body_pose(dBodyID b) {
  Pose T = Pose::Identity();
  const dReal* p = dBodyGetPosition(b);
  T.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  T.linear() = from_ode_rotation(dBodyGetRotation(b));
  return T;
}

Eigen::Vector3d vec(const dReal* v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

void set_geom_offset(dGeomID g, const Pose& T_body_geom) {
  dGeomSetOffsetPosition(g, T_body_geom.translation().x(), T_body_geom.translation().y(),
                         T_body_geom.translation().z());
  dMatrix3 R;
  to_ode_rotation(T_body_geom.linear(), R);
  dGeomSetOffsetRotation(g, R);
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

// Rigid-body inertial in some frame F: mass, COM in F, inertia about the COM in F axes.
struct Inertial {
  double mass = 0.0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
};

// Adds `b` (given in frame B, with T_a_b the pose of B in A) to `a` (frame A).
Inertial combine(const Inertial& a, const Inertial& b, const Pose& T_a_b) {
  Inertial out;
  out.mass = a.mass + b.mass;
  const Eigen::Vector3d cb = T_a_b * b.com;
  out.com = (a.mass * a.com + b.mass * cb) / out.mass;
  const Eigen::Matrix3d Ib = T_a_b.linear() * b.inertia * T_a_b.linear().transpose();
  auto shift = [](double m, const Eigen::Vector3d& d) {
    return Eigen::Matrix3d(m * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose()));
  };
  out.inertia = a.inertia + shift(a.mass, a.com - out.com) + Ib + shift(b.mass, cb - out.com);
  return out;
}

void set_ode_mass(dBodyID body, const Inertial& in, const std::string& what) {
  dMass m;
  dMassSetZero(&m);
  const Eigen::Matrix3d& I = in.inertia;
  dMassSetParameters(&m, in.mass, 0, 0, 0, I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2));
  if (!dMassCheck(&m))
    throw InputError(what + ": mass " + std::to_string(in.mass) +
                     " kg with this inertia tensor is not physical (ODE dMassCheck failed)");
  dBodySetMass(body, &m);
}

Inertial to_inertial(const robot::LinkInertial& li) {
  return Inertial{li.mass, li.com, li.inertia};
}

// Triangle data of one catalog mesh. ODE does not copy the buffers: they live as long as the
// data. Read-only once built (ODE keeps per-geom collision state in the geom, not here), so every
// backend of the process shares it: the trimesh build (OPCODE's AABB tree, edge flags) and the
// contact meshes were most of a grasp-data backend's construction. The contact meshes' scratch
// state is used only inside collide(), which holds ode_global_mutex().
struct MeshData {
  std::vector<double> vertices;
  std::vector<dTriIndex> indices;
  dTriMeshDataID data = nullptr;
  std::unique_ptr<ode_internal::TableContactMesh> table;  // its contacts with the table plane
  std::unique_ptr<ode_internal::PadContactMesh> pad;      // its contacts with the finger pads
};

// The process's meshes by object id (a list: the same id may name different meshes, e.g. two
// catalogs); an entry is reused only when its vertex and index arrays are equal to the request's.
// Never freed (a few hundred kB per mesh); past kMaxCachedMeshes a mesh is built for its backend
// only. Guarded by ode_global_mutex().
constexpr std::size_t kMaxCachedMeshes = 256;

struct MeshCache {
  std::map<std::string, std::vector<std::shared_ptr<const MeshData>>> by_id;
  std::size_t size = 0;
};

MeshCache& mesh_cache() {
  static MeshCache* cache = new MeshCache;  // leaked on purpose: no ODE calls at static teardown
  return *cache;
}

void destroy_mesh_data(MeshData* md) {
  if (md->data) dGeomTriMeshDataDestroy(md->data);
  delete md;
}

// The shared data of `mesh` (caller holds ode_global_mutex()).
std::shared_ptr<const MeshData> mesh_data(const std::string& id, const TriangleMesh& mesh) {
  std::vector<double> vertices;
  vertices.reserve(3 * mesh.vertices.size());
  for (const auto& v : mesh.vertices) vertices.insert(vertices.end(), {v.x(), v.y(), v.z()});
  std::vector<dTriIndex> indices;
  indices.reserve(3 * mesh.faces.size());
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) indices.push_back(static_cast<dTriIndex>(f[k]));
  MeshCache& cache = mesh_cache();
  auto& entries = cache.by_id[id];
  for (const auto& e : entries)
    if (e->vertices == vertices && e->indices == indices) return e;
  std::shared_ptr<MeshData> md(new MeshData, destroy_mesh_data);
  md->vertices = std::move(vertices);
  md->indices = std::move(indices);
  md->data = dGeomTriMeshDataCreate();
  dGeomTriMeshDataBuildDouble(md->data, md->vertices.data(), 3 * sizeof(double),
                              static_cast<int>(mesh.vertices.size()), md->indices.data(),
                              static_cast<int>(md->indices.size()), 3 * sizeof(dTriIndex));
  dGeomTriMeshDataPreprocess2(
      md->data,
      (1U << dTRIDATAPREPROCESS_BUILD_CONCAVE_EDGES) | (1U << dTRIDATAPREPROCESS_BUILD_FACE_ANGLES),
      nullptr);
  md->table = std::make_unique<ode_internal::TableContactMesh>(md->vertices, md->indices);
  md->pad = std::make_unique<ode_internal::PadContactMesh>(md->vertices, md->indices);
  if (cache.size < kMaxCachedMeshes) {
    entries.push_back(md);
    ++cache.size;
  }
  return md;
}

// One reported body. Several reported bodies may share an ODE body (link 7 and the hand).
struct Body {
  BodyInfo info;
  dBodyID ode = nullptr;                // nullptr: the static table
  Pose T_com_frame = Pose::Identity();  // the reported frame in the ODE body's (COM) frame
};

enum class ArmMode { kPosition, kVelocity };

class OdeBackend final : public BackendBodies {
 public:
  explicit OdeBackend(const sim::BackendSetup& setup);
  ~OdeBackend() override;
  OdeBackend(const OdeBackend&) = delete;
  OdeBackend& operator=(const OdeBackend&) = delete;

  std::string name() const override { return "ode"; }
  sim::Capabilities capabilities() const override {
    sim::Capabilities c;
    c.contact_forces = true;
    c.rolling_friction = true;
    c.mesh_mesh_contact = true;
    c.sleeping = cfg_.sleep_speed > 0.0;
    c.integrator =
        "ODE QuickStep, " + std::to_string(kQuickStepIterations) + " iterations, fixed step";
    return c;
  }

  void step(double duration) override;
  double time() const override { return time_; }
  double time_step() const override { return dt_; }

  Pose body_pose(BodyHandle h) const override;
  Eigen::Vector3d body_linear_velocity(BodyHandle h) const override;
  Eigen::Vector3d body_angular_velocity(BodyHandle h) const override;
  void set_object_pose(int i, const Pose& T) override;

  sim::ArmJoints joint_positions() const override;
  sim::ArmJoints joint_velocities() const override;
  void command_joint_positions(const sim::ArmJoints& q) override;
  void command_joint_velocities(const sim::ArmJoints& dq) override;
  void set_joint_positions(const sim::ArmJoints& q) override;
  void command_gripper(const sim::GripperCommand& c) override;
  double gripper_width() const override {
    require_robot();
    return finger_position(0) + finger_position(1);
  }
  void apply_object_wrench(int i, const Eigen::Vector3d& force,
                           const Eigen::Vector3d& torque) override;
  void inject_nan_velocity(int i) override;
  const std::vector<sim::Contact>& contacts() const override { return contacts_; }
  void wake_objects() override;

 private:
  BodyHandle add_body(BodyKind kind, const std::string& name, int index, dBodyID ode,
                      const Pose& T_com_frame);
  void add_geom(dGeomID g, BodyHandle h, unsigned long category, unsigned long collide);
  void build_objects(const sim::Scene& scene, const ObjectCatalog& catalog);
  void build_robot(const sim::BackendSetup& setup);
  void place_robot(const sim::ArmJoints& q, double finger_opening);
  double finger_position(int f) const {
    return finger_offset_ + dJointGetSliderPosition(sliders_[f]);
  }
  const Body& body(BodyHandle h) const {
    if (h < 0 || h >= static_cast<int>(bodies_.size()))
      throw InputError("body handle " + std::to_string(h) + " out of range");
    return bodies_[h];
  }
  void apply_controls();
  void collide();
  static void near_callback(void* data, dGeomID o1, dGeomID o2);
  void enable_sleeping(dBodyID b);
  void on_near(dGeomID o1, dGeomID o2);
  void harvest_contacts();
  void check_health();

  sim::BackendSetup setup_copy_;
  PhysicsConfig cfg_;
  double dt_ = 0.001;
  double time_ = 0.0;
  unsigned long rand_seed_ = 0;  // ODE's constraint-reordering generator state for this instance

  dWorldID world_ = nullptr;
  dSpaceID space_ = nullptr;
  dJointGroupID contact_group_ = nullptr;

  std::vector<Body> bodies_;
  // What the collision callback needs to know of a geom, reached through dGeomGetData (addresses
  // stay put in a deque).
  struct GeomInfo {
    BodyHandle owner = kNoBody;
    const ode_internal::TableContactMesh* table_mesh = nullptr;  // object meshes: table contacts
    const ode_internal::PadContactMesh* pad_mesh = nullptr;      // object meshes: pad contacts
    bool is_pad = false;                                         // a finger pad box
  };
  std::deque<GeomInfo> geom_infos_;
  std::vector<dGeomID> geoms_;
  std::vector<std::shared_ptr<const MeshData>> meshes_;  // shared with the process's cache

  // Robot.
  std::array<dJointID, 7> hinges_{};
  std::array<dJointID, 2> sliders_{};
  sim::ArmJoints q_reference_ =
      sim::ArmJoints::Zero();   // configuration at which hinge angles are 0
  double finger_offset_ = 0.0;  // finger position at slider position 0
  ArmMode arm_mode_ = ArmMode::kPosition;
  sim::ArmJoints q_target_ = sim::ArmJoints::Zero();
  sim::ArmJoints dq_target_ = sim::ArmJoints::Zero();
  sim::ArmJoints motor_velocity_ = sim::ArmJoints::Zero();  // last commanded motor velocities
  sim::GripperCommand gripper_;
  // External wrenches (force, torque; world) per object for the next step() call.
  sim::ObjectWrenches wrenches_;

  // Contacts of the current step: ODE writes forces into the feedback records during the step.
  struct PendingContact {
    BodyHandle a, b;
    dBodyID body1;  // the body feedback f1 refers to
    bool flip;      // the reported normal is -(ODE normal)
    dContactGeom geom;
    dJointFeedback* feedback;
  };
  std::vector<PendingContact> pending_;
  std::deque<dJointFeedback> feedback_;
  std::vector<sim::Contact> contacts_;
};

OdeBackend::OdeBackend(const sim::BackendSetup& setup)
    : BackendBodies(setup.robot), cfg_(setup.physics) {
  if (!setup.scene || !setup.catalog)
    throw InputError("physics backend: setup needs a scene and a catalog");
  dt_ = cfg_.time_step;
  if (!(dt_ > 0.0) || !std::isfinite(dt_))
    throw ConfigError("physics.time_step: must be positive, got " + std::to_string(dt_));
  setup_copy_ = setup;
  std::lock_guard<std::mutex> lock(ode_global_mutex());
  init_ode_for_this_thread();
  world_ = dWorldCreate();
  dWorldSetGravity(world_, 0, 0, -kGravity);
  dWorldSetERP(world_, kWorldErp);
  dWorldSetCFM(world_, kWorldCfm);
  dWorldSetContactSurfaceLayer(world_, kSurfaceLayer);
  dWorldSetContactMaxCorrectingVel(world_, kMaxCorrectingVelocity);
  dWorldSetQuickStepNumIterations(world_, kQuickStepIterations);
  dWorldSetAutoDisableFlag(world_, 0);
  space_ = dSimpleSpaceCreate(nullptr);
  contact_group_ = dJointGroupCreate(0);

  table_ = add_body(BodyKind::kTable, "table", -1, nullptr, Pose::Identity());
  add_geom(dCreatePlane(space_, 0, 0, 1, 0), table_, kTableBit, kObjectBit | kRobotBit);
  build_objects(*setup.scene, *setup.catalog);
  if (model_) build_robot(setup);
}

OdeBackend::~OdeBackend() {
  std::lock_guard<std::mutex> lock(ode_global_mutex());
  dJointGroupDestroy(contact_group_);
  for (dGeomID g : geoms_) dGeomDestroy(g);
  meshes_.clear();  // under the lock: an uncached mesh's data is destroyed here
  dSpaceDestroy(space_);
  dWorldDestroy(world_);
}

BodyHandle OdeBackend::add_body(BodyKind kind, const std::string& name, int index, dBodyID ode,
                                const Pose& T_com_frame) {
  Body b;
  b.info.handle = static_cast<BodyHandle>(bodies_.size());
  b.info.kind = kind;
  b.info.name = name;
  b.info.index = index;
  b.ode = ode;
  b.T_com_frame = T_com_frame;
  bodies_.push_back(b);
  infos_.push_back(b.info);
  return b.info.handle;
}

void OdeBackend::add_geom(dGeomID g, BodyHandle h, unsigned long category, unsigned long collide) {
  dGeomSetCategoryBits(g, category);
  dGeomSetCollideBits(g, collide);
  GeomInfo& info = geom_infos_.emplace_back();
  info.owner = h;
  dGeomSetData(g, &info);
  geoms_.push_back(g);
}

void OdeBackend::build_objects(const sim::Scene& scene, const ObjectCatalog& catalog) {
  std::map<std::string, const MeshData*> data_by_id;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& so = scene.objects[i];
    const ObjectInfo& info = catalog.get(so.id);
    auto it = data_by_id.find(so.id);
    if (it == data_by_id.end()) {
      meshes_.push_back(mesh_data(so.id, catalog.collision_mesh(so.id)));
      it = data_by_id.emplace(so.id, meshes_.back().get()).first;
    }
    dBodyID b = dBodyCreate(world_);
    // Catalog meshes are centred on the COM; a non-zero com field would need an offset geom.
    set_ode_mass(b, Inertial{info.mass, Eigen::Vector3d::Zero(), info.inertia},
                 "object " + std::to_string(i) + " (" + so.id + ")");
    set_ode_body_pose(b, so.T_world_object * translation(info.com));
    const BodyHandle h =
        add_body(BodyKind::kObject, so.id, static_cast<int>(i), b, translation(-info.com));
    dGeomID g = dCreateTriMesh(space_, it->second->data, nullptr, nullptr, nullptr);
    dGeomSetBody(g, b);
    if (!info.com.isZero()) set_geom_offset(g, translation(-info.com));
    add_geom(g, h, kObjectBit, kTableBit | kObjectBit | kRobotBit);
    geom_infos_.back().table_mesh = it->second->table.get();
    geom_infos_.back().pad_mesh = it->second->pad.get();
    object_bodies_.push_back(h);
    enable_sleeping(b);
  }
}

void OdeBackend::build_robot(const sim::BackendSetup& setup) {
  const robot::PandaModel& model = *model_;
  const robot::RobotDescription& d = model.description();
  const robot::JointLimits& lim = model.limits();
  // Hinge angles are measured from the configuration the joints are created at. Creating them at
  // the middle of the joint range keeps every reachable angle within ODE's (-pi, pi) stop range.
  q_reference_ = model.limits_center();
  const std::array<Pose, 8> frames = model.link_poses(q_reference_);
  const Pose T_link7_hand = frames[6].inverse() * frames[7] * d.T_flange_hand;
  const unsigned long robot_collide = kTableBit | kObjectBit;

  static const char* kLinkNames[7] = {"link1", "link2", "link3", "link4",
                                      "link5", "link6", "link7"};
  // Collision capsules run from a link's joint origin to the next joint origin (fixed in the link
  // frame); zero-length segments become spheres. Link 1 (the base column) gets no geometry.
  // Radii from the robot description (largest capsule per link); link 1 has none here.
  std::array<double, 7> link_radius{};
  for (int i = 1; i < 7; ++i) link_radius[i] = d.link_radius(kLinkNames[i]);
  std::array<dBodyID, 7> ode_links{};
  for (int i = 0; i < 7; ++i) {
    Inertial in = to_inertial(d.inertial(kLinkNames[i]));
    if (i == 6) in = combine(in, to_inertial(d.inertial("hand")), T_link7_hand);
    dBodyID b = dBodyCreate(world_);
    set_ode_mass(b, in, std::string("robot ") + kLinkNames[i]);
    set_ode_body_pose(b, frames[i] * translation(in.com));
    dBodySetGravityMode(b, 0);
    ode_links[i] = b;
    const Pose T_com_link = translation(-in.com);
    link_bodies_[i] =
        add_body(BodyKind::kLink, std::string("panda_") + kLinkNames[i], i + 1, b, T_com_link);
    if (link_radius[i] > 0.0) {
      const Eigen::Vector3d end = (frames[i].inverse() * frames[i + 1]).translation();
      const double len = end.norm();
      dGeomID g;
      Pose T_link_geom = Pose::Identity();
      if (len < 1e-6) {
        g = dCreateSphere(space_, link_radius[i]);
      } else {
        g = dCreateCapsule(space_, link_radius[i], len);
        T_link_geom.translation() = 0.5 * end;
        T_link_geom.linear() =
            Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), end / len)
                .toRotationMatrix();
      }
      dGeomSetBody(g, b);
      set_geom_offset(g, T_com_link * T_link_geom);
      add_geom(g, link_bodies_[i], kRobotBit, robot_collide);
    }
    hinges_[i] = dJointCreateHinge(world_, nullptr);
    dJointAttach(hinges_[i], b, i == 0 ? nullptr : ode_links[i - 1]);
    const Eigen::Vector3d p = frames[i].translation();
    const Eigen::Vector3d z = frames[i].linear().col(2);
    dJointSetHingeAnchor(hinges_[i], p.x(), p.y(), p.z());
    dJointSetHingeAxis(hinges_[i], z.x(), z.y(), z.z());
    dJointSetHingeParam(hinges_[i], dParamLoStop, lim.lower[i] - q_reference_[i]);
    dJointSetHingeParam(hinges_[i], dParamHiStop, lim.upper[i] - q_reference_[i]);
    dJointSetHingeParam(hinges_[i], dParamStopERP, kStopErp);
    dJointSetHingeParam(hinges_[i], dParamStopCFM, kStopCfm);
    dJointSetHingeParam(hinges_[i], dParamFMax, lim.torque[i]);
    dJointSetHingeParam(hinges_[i], dParamVel, 0.0);
  }

  // Hand: merged into link 7's body (it is rigidly attached). Its palm block spans the hand frame
  // from the flange (z = 0) to z = palm_size.z; the camera on its bracket is a box on the +x face
  // (grasp::HandModel uses the same boxes to reject candidates).
  const Body& l7 = bodies_[link_bodies_[6]];
  const Pose T_com_hand = l7.T_com_frame * T_link7_hand;
  hand_ = add_body(BodyKind::kHand, "panda_hand", -1, ode_links[6], T_com_hand);
  {
    const robot::HandGeometry& hg = d.hand;
    dGeomID g = dCreateBox(space_, hg.palm_size.x(), hg.palm_size.y(), hg.palm_size.z());
    dGeomSetBody(g, ode_links[6]);
    set_geom_offset(g, T_com_hand * translation(Eigen::Vector3d(0, 0, 0.5 * hg.palm_size.z())));
    add_geom(g, hand_, kRobotBit, robot_collide);
    // D435 body (90 x 25 x 25 mm plus bracket) centred 13 mm behind the optical centre.
    const Eigen::Vector3d cam = d.T_hand_camera.translation() + Eigen::Vector3d(0, 0, -0.013);
    dGeomID gc = dCreateBox(space_, 0.025, 0.09, 0.03);
    dGeomSetBody(gc, ode_links[6]);
    set_geom_offset(gc, T_com_hand * translation(cam));
    add_geom(gc, hand_, kRobotBit, robot_collide);
  }

  // Fingers: built closed (slider position 0 = finger position 0), then placed.
  const robot::HandGeometry& hg = d.hand;
  // The slider fixes a finger's orientation to the hand, so its rotational inertia only conditions
  // the solver: with the reference value (2e-6 kg m^2 on a 4 kg hand body) QuickStep lets the pads
  // tilt by ~2 degrees under a 10 N grip; scaled up they stay parallel (docs/PHYSICS.md).
  Inertial fin = to_inertial(d.inertial("finger"));
  fin.inertia *= kFingerInertiaScale;
  const Pose T_world_hand = frames[6] * T_link7_hand;
  finger_offset_ = 0.0;
  for (int f = 0; f < 2; ++f) {
    const Pose T_hand_finger =
        translation(Eigen::Vector3d(0, 0, hg.finger_origin_z)) * rot_z(f == 0 ? 0.0 : M_PI);
    const Pose T_world_finger = T_world_hand * T_hand_finger;
    dBodyID b = dBodyCreate(world_);
    set_ode_mass(b, fin, "robot finger");
    set_ode_body_pose(b, T_world_finger * translation(fin.com));
    dBodySetGravityMode(b, 0);
    const Pose T_com_finger = translation(-fin.com);
    fingers_[f] = add_body(BodyKind::kFinger, f == 0 ? "panda_leftfinger" : "panda_rightfinger", f,
                           b, T_com_finger);
    // Rubber pad: inner face at the finger frame's y = 0.
    dGeomID pad = dCreateBox(space_, hg.pad_size.x(), hg.pad_size.y(), hg.pad_size.z());
    dGeomSetBody(pad, b);
    set_geom_offset(pad, T_com_finger * translation(Eigen::Vector3d(0, 0.5 * hg.pad_size.y(),
                                                                    hg.pad_center_z)));
    add_geom(pad, fingers_[f], kRobotBit, robot_collide);
    geom_infos_.back().is_pad = true;
    // Finger body above the pad, its inner face 2 mm behind the pad's so that only pads grip.
    const double pad_bottom = hg.pad_center_z - 0.5 * hg.pad_size.z();
    const double fy = hg.pad_size.y();
    dGeomID fb = dCreateBox(space_, hg.pad_size.x() + 0.003, fy, pad_bottom);
    dGeomSetBody(fb, b);
    set_geom_offset(
        fb, T_com_finger * translation(Eigen::Vector3d(0, 0.002 + 0.5 * fy, 0.5 * pad_bottom)));
    add_geom(fb, fingers_[f], kRobotBit, robot_collide);

    sliders_[f] = dJointCreateSlider(world_, nullptr);
    dJointAttach(sliders_[f], b, ode_links[6]);
    const Eigen::Vector3d axis = T_world_finger.linear().col(1);  // opening direction
    dJointSetSliderAxis(sliders_[f], axis.x(), axis.y(), axis.z());
    dJointSetSliderParam(sliders_[f], dParamLoStop, 0.0);
    dJointSetSliderParam(sliders_[f], dParamHiStop, hg.finger_travel);
    dJointSetSliderParam(sliders_[f], dParamVel, 0.0);
    dJointSetSliderParam(sliders_[f], dParamFMax, 0.0);
    // ODE applies up to FMax for one step when a motor at a stop moves the joint away from it (its
    // manual: "jumping"); a finger resting on its stop was thrown 5 mm in one step.
    dJointSetSliderParam(sliders_[f], dParamFudgeFactor, 0.0);
  }

  gripper_.width = std::clamp(setup.initial_gripper_width, 0.0, 2.0 * hg.finger_travel);
  gripper_.speed = 0.05;
  gripper_.max_force = 20.0;
  place_robot(setup.initial_joints, 0.5 * gripper_.width);
}

// ODE's auto-disable, per object body: idle while slower than both thresholds for the given number
// of consecutive steps (instantaneous velocity, no averaging). A disabled body is woken by ODE
// itself when a contact joint ties it to an awake body's island.
void OdeBackend::enable_sleeping(dBodyID b) {
  if (!(cfg_.sleep_speed > 0.0)) return;
  dBodySetAutoDisableFlag(b, 1);
  dBodySetAutoDisableLinearThreshold(b, cfg_.sleep_speed);
  dBodySetAutoDisableAngularThreshold(b, cfg_.sleep_angular_speed);
  dBodySetAutoDisableSteps(b, std::max(1, static_cast<int>(std::lround(cfg_.sleep_time / dt_))));
  dBodySetAutoDisableTime(b, 0);
  dBodySetAutoDisableAverageSamplesCount(b, 1);
}

void OdeBackend::wake_objects() {
  for (BodyHandle h : object_bodies_) dBodyEnable(bodies_[h].ode);
}

void OdeBackend::place_robot(const sim::ArmJoints& q, double finger_opening) {
  const robot::RobotDescription& d = model_->description();
  const std::array<Pose, 8> frames = model_->link_poses(q);
  for (int i = 0; i < 7; ++i) {
    const Body& b = bodies_[link_bodies_[i]];
    set_ode_body_pose(b.ode, frames[i] * b.T_com_frame.inverse());
    dBodySetLinearVel(b.ode, 0, 0, 0);
    dBodySetAngularVel(b.ode, 0, 0, 0);
  }
  const Pose T_world_hand = frames[7] * d.T_flange_hand;
  const double p = std::clamp(finger_opening, 0.0, d.hand.finger_travel);
  for (int f = 0; f < 2; ++f) {
    const Pose T_hand_finger =
        translation(Eigen::Vector3d(0, f == 0 ? p : -p, d.hand.finger_origin_z)) *
        rot_z(f == 0 ? 0.0 : M_PI);
    const Body& b = bodies_[fingers_[f]];
    set_ode_body_pose(b.ode, T_world_hand * T_hand_finger * b.T_com_frame.inverse());
    dBodySetLinearVel(b.ode, 0, 0, 0);
    dBodySetAngularVel(b.ode, 0, 0, 0);
  }
  arm_mode_ = ArmMode::kPosition;
  q_target_ = model_->clamp_to_limits(q);
  dq_target_.setZero();
  motor_velocity_.setZero();
}

Pose OdeBackend::body_pose(BodyHandle h) const {
  const Body& b = body(h);
  if (!b.ode) return Pose::Identity();
  return get_ode_body_pose(b.ode) * b.T_com_frame;
}

Eigen::Vector3d OdeBackend::body_linear_velocity(BodyHandle h) const {
  const Body& b = body(h);
  if (!b.ode) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d p = body_pose(h).translation();
  dVector3 v;
  dBodyGetPointVel(b.ode, p.x(), p.y(), p.z(), v);
  return vec(v);
}

Eigen::Vector3d OdeBackend::body_angular_velocity(BodyHandle h) const {
  const Body& b = body(h);
  if (!b.ode) return Eigen::Vector3d::Zero();
  return vec(dBodyGetAngularVel(b.ode));
}

void OdeBackend::set_object_pose(int i, const Pose& T) {
  if (!is_valid_pose(T))
    throw InputError("set_object_pose: object " + std::to_string(i) + ": invalid pose");
  const Body& b = body(object_body(i));
  set_ode_body_pose(b.ode, T * b.T_com_frame.inverse());
  dBodySetLinearVel(b.ode, 0, 0, 0);
  dBodySetAngularVel(b.ode, 0, 0, 0);
  dBodyEnable(b.ode);
}

void OdeBackend::apply_object_wrench(int i, const Eigen::Vector3d& force,
                                     const Eigen::Vector3d& torque) {
  object_body(i);  // range check
  wrenches_.add(i, force, torque);
}

void OdeBackend::inject_nan_velocity(int i) {
  const Body& b = body(object_body(i));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  dBodySetLinearVel(b.ode, nan, nan, nan);
  dBodySetAngularVel(b.ode, nan, nan, nan);
}

sim::ArmJoints OdeBackend::joint_positions() const {
  require_robot();
  sim::ArmJoints q;
  for (int i = 0; i < 7; ++i) q[i] = q_reference_[i] + dJointGetHingeAngle(hinges_[i]);
  return q;
}

sim::ArmJoints OdeBackend::joint_velocities() const {
  require_robot();
  sim::ArmJoints dq;
  for (int i = 0; i < 7; ++i) dq[i] = dJointGetHingeAngleRate(hinges_[i]);
  return dq;
}

void OdeBackend::command_joint_positions(const sim::ArmJoints& q) {
  require_robot();
  if (!q.allFinite()) throw InputError("command_joint_positions: non-finite joint target");
  arm_mode_ = ArmMode::kPosition;
  q_target_ = model_->clamp_to_limits(q);
}

void OdeBackend::command_joint_velocities(const sim::ArmJoints& dq) {
  require_robot();
  if (!dq.allFinite()) throw InputError("command_joint_velocities: non-finite joint velocity");
  arm_mode_ = ArmMode::kVelocity;
  dq_target_ = dq;
}

void OdeBackend::set_joint_positions(const sim::ArmJoints& q) {
  require_robot();
  if (!q.allFinite() || !model_->within_limits(q, 1e-9))
    throw InputError("set_joint_positions: configuration outside the joint limits");
  place_robot(q, 0.5 * gripper_width());
}

void OdeBackend::command_gripper(const sim::GripperCommand& c) {
  require_robot();
  if (!std::isfinite(c.width) || !std::isfinite(c.speed) || !std::isfinite(c.max_force) ||
      c.speed <= 0 || c.max_force < 0)
    throw InputError("command_gripper: width, speed (> 0) and max_force (>= 0) must be finite");
  gripper_ = c;
}

void OdeBackend::apply_controls() {
  if (!model_) return;
  const robot::JointLimits& lim = model_->limits();
  const sim::ArmJoints q = joint_positions();
  for (int i = 0; i < 7; ++i) {
    double v =
        arm_mode_ == ArmMode::kPosition ? kArmPositionGain * (q_target_[i] - q[i]) : dq_target_[i];
    v = std::clamp(v, -lim.velocity[i], lim.velocity[i]);
    // Acceleration limit: velocity steps would hit the chain with impulses that the torque-limited
    // motors of the other joints cannot absorb.
    v = std::clamp(v, motor_velocity_[i] - kJointAcceleration * dt_,
                   motor_velocity_[i] + kJointAcceleration * dt_);
    // Brake before a limit so that the joint lands on it, and pull back from any overshoot (a
    // zero-velocity motor would otherwise freeze it against the stop).
    const double to_upper = lim.upper[i] - q[i], to_lower = q[i] - lim.lower[i];
    v = std::min(v, to_upper > 0
                        ? std::min(std::sqrt(2 * kJointAcceleration * to_upper), to_upper / dt_)
                        : to_upper / dt_);
    v = std::max(v, to_lower > 0
                        ? -std::min(std::sqrt(2 * kJointAcceleration * to_lower), to_lower / dt_)
                        : -to_lower / dt_);
    motor_velocity_[i] = v;
    dJointSetHingeParam(hinges_[i], dParamVel, v);
  }
  // The Franka Hand drives both fingers with one motor through a symmetric mechanism: each finger
  // pushes with the commanded force when it is blocked (the closing mode), and a load along the
  // closing direction is taken by the mechanism (the lateral mode). Each finger: velocity motor
  // toward half the commanded width at `speed`, force limited to max_force; the lateral mode: a
  // spring-damper that adds +g to one finger and -g to the other, so the squeeze stays max_force
  // per finger. (Mirroring the right finger on the left with a stiff position loop instead let the
  // pair push beyond max_force and made ODE slide the pads over an object gripped above its
  // equator rather than hold it: docs/PHYSICS.md.)
  const robot::HandGeometry& hg = model_->description().hand;
  const double target = 0.5 * std::clamp(gripper_.width, 0.0, 2.0 * hg.finger_travel);
  const double speed = std::min(gripper_.speed, hg.finger_velocity);
  for (int f = 0; f < 2; ++f) {
    const double v = std::clamp(kFingerPositionGain * (target - finger_position(f)), -speed, speed);
    dJointSetSliderParam(sliders_[f], dParamVel, v);
    dJointSetSliderParam(sliders_[f], dParamFMax, gripper_.max_force);
  }
  const double lateral = finger_position(0) - finger_position(1);
  const double lateral_rate =
      dJointGetSliderPositionRate(sliders_[0]) - dJointGetSliderPositionRate(sliders_[1]);
  const double g = -kFingerLateralStiffness * lateral - kFingerLateralDamping * lateral_rate;
  dJointAddSliderForce(sliders_[0], g);
  dJointAddSliderForce(sliders_[1], -g);
}

void OdeBackend::near_callback(void* data, dGeomID o1, dGeomID o2) {
  static_cast<OdeBackend*>(data)->on_near(o1, o2);
}

void OdeBackend::on_near(dGeomID o1, dGeomID o2) {
  const GeomInfo* g1 = static_cast<const GeomInfo*>(dGeomGetData(o1));
  const GeomInfo* g2 = static_cast<const GeomInfo*>(dGeomGetData(o2));
  BodyHandle h1 = g1->owner;
  BodyHandle h2 = g2->owner;
  if (h1 == h2) return;
  // Nothing awake in the pair (sleeping objects, the static table): ODE would not simulate its
  // contact joints, so they are not made either.
  const dBodyID ob1 = bodies_[h1].ode, ob2 = bodies_[h2].ode;
  if (!(ob1 && dBodyIsEnabled(ob1)) && !(ob2 && dBodyIsEnabled(ob2))) return;
  // Keep the static table second so that feedback f1 always refers to a real body.
  if (h1 == table_) {
    std::swap(o1, o2);
    std::swap(g1, g2);
    std::swap(h1, h2);
  }
  // Pad-object pairs: the object's trimesh first (the pad collider's g1).
  if (g1->is_pad && g2->pad_mesh) {
    std::swap(o1, o2);
    std::swap(g1, g2);
    std::swap(h1, h2);
  }
  dContact contact[kMaxContactsPerPair];
  int n;
  if (g2->is_pad && g1->pad_mesh)
    n = g1->pad_mesh->collide(o1, o2, kMaxContactsPerPair, &contact[0].geom, sizeof(dContact));
  else if (h2 == table_ && g1->table_mesh)
    n = g1->table_mesh->collide_spread(o1, o2, kMaxContactsPerPair, &contact[0].geom,
                                       sizeof(dContact));
  else
    n = dCollide(o1, o2, kMaxContactsPerPair, &contact[0].geom, sizeof(dContact));
  if (n <= 0) return;
  const BodyKind k1 = bodies_[h1].info.kind;
  const BodyKind k2 = bodies_[h2].info.kind;
  const bool with_table = h2 == table_;
  const bool with_object = k1 == BodyKind::kObject || k2 == BodyKind::kObject;
  dBodyID b1 = bodies_[h1].ode;
  dBodyID b2 = bodies_[h2].ode;
  for (int i = 0; i < n; ++i) {
    dSurfaceParameters& s = contact[i].surface;
    s.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1;
    s.mu = with_table ? cfg_.table_friction : cfg_.friction;
    s.soft_erp = cfg_.contact_erp;
    s.soft_cfm = cfg_.contact_cfm;
    if (with_object && cfg_.rolling_friction > 0.0) {
      s.mode |= dContactRolling;
      s.rho = s.rho2 = s.rhoN = cfg_.rolling_friction;
    }
    dJointID j = dJointCreateContact(world_, contact_group_, &contact[i]);
    dJointAttach(j, b1, b2);
    dJointFeedback* fb = &feedback_.emplace_back();
    dJointSetFeedback(j, fb);
    PendingContact pc;
    pc.a = std::min(h1, h2);
    pc.b = std::max(h1, h2);
    pc.body1 = b1;
    // ODE's normal pushes o1 away from o2; the reported normal pushes b away from a.
    pc.flip = pc.b != h1;
    pc.geom = contact[i].geom;
    pc.feedback = fb;
    pending_.push_back(pc);
  }
}

void OdeBackend::collide() {
  pending_.clear();
  feedback_.clear();
  dSpaceCollide(space_, this, &OdeBackend::near_callback);
}

void OdeBackend::harvest_contacts() {
  contacts_.clear();
  contacts_.reserve(pending_.size());
  for (const auto& pc : pending_) {
    sim::Contact c;
    c.a = pc.a;
    c.b = pc.b;
    c.position = vec(pc.geom.pos);
    const Eigen::Vector3d n_ode = vec(pc.geom.normal);
    c.normal = pc.flip ? Eigen::Vector3d(-n_ode) : n_ode;
    c.depth = pc.geom.depth;
    // f1 is the contact force on body 1 (o1's body), which n_ode pushes away from o2.
    c.normal_force = std::max(0.0, vec(pc.feedback->f1).dot(n_ode));
    contacts_.push_back(c);
  }
}

void OdeBackend::check_health() {
  for (const Body& b : bodies_) {
    if (!b.ode) continue;
    const Eigen::Vector3d p = vec(dBodyGetPosition(b.ode));
    const Eigen::Vector3d v = vec(dBodyGetLinearVel(b.ode));
    const Eigen::Vector3d w = vec(dBodyGetAngularVel(b.ode));
    // The common case first, without a stream (twice per step for every body).
    if (p.allFinite() && v.allFinite() && w.allFinite() &&
        from_ode_rotation(dBodyGetRotation(b.ode)).allFinite() &&
        !(p.norm() > setup_copy_.max_distance) && !(v.norm() > setup_copy_.max_speed) &&
        !(w.norm() > setup_copy_.max_angular_speed))
      continue;
    std::ostringstream why;
    if (!p.allFinite() || !v.allFinite() || !w.allFinite() ||
        !from_ode_rotation(dBodyGetRotation(b.ode)).allFinite())
      why << "non-finite state";
    else if (p.norm() > setup_copy_.max_distance)
      why << "position " << p.norm() << " m from the origin, beyond " << setup_copy_.max_distance
          << " m";
    else if (v.norm() > setup_copy_.max_speed)
      why << "speed " << v.norm() << " m/s beyond " << setup_copy_.max_speed << " m/s";
    else if (w.norm() > setup_copy_.max_angular_speed)
      why << "angular speed " << w.norm() << " rad/s beyond " << setup_copy_.max_angular_speed
          << " rad/s";
    else
      continue;
    std::ostringstream msg;
    msg << "ode: blow-up at t = " << time_ << " s: body '" << b.info.name << "': " << why.str();
    health_ = msg.str();
    throw PhysicsError(health_);
  }
}

void OdeBackend::step(double duration) {
  if (!health_.empty()) throw PhysicsError(health_ + " (the simulation cannot continue)");
  if (!std::isfinite(duration) || duration < 0.0)
    throw InputError("step: duration must be finite and >= 0");
  long n = std::lround(duration / dt_);
  if (n == 0 && duration > 0.0) n = 1;
  // A non-finite state must be caught before ODE sees it: its quaternion normalisation aborts the
  // process on NaN (dDebug "bSafeNormalize4Fault").
  check_health();
  for (long k = 0; k < n; ++k) {
    apply_controls();
    // ODE clears accumulated forces after every step: the wrenches are added again each time.
    for (const auto& [i, w] : wrenches_.by_object()) {
      const dBodyID body = bodies_[object_bodies_[i]].ode;  // at the COM (the object frame)
      dBodyEnable(body);                                    // ODE ignores forces on a sleeping body
      dBodyAddForce(body, w.first.x(), w.first.y(), w.first.z());
      dBodyAddTorque(body, w.second.x(), w.second.y(), w.second.z());
    }
    {
      // QuickStep reorders constraints with ODE's global random generator: give each backend its
      // own seed state so that a run does not depend on what other instances did. (It is set before
      // collision detection, though ODE 0.16.2's colliders do not draw from the generator.)
      std::lock_guard<std::mutex> lock(ode_global_mutex());
      dRandSetSeed(rand_seed_);
      collide();
      dWorldQuickStep(world_, dt_);
      rand_seed_ = dRandGetSeed();
    }
    harvest_contacts();
    dJointGroupEmpty(contact_group_);
    time_ += dt_;
    try {
      check_health();
    } catch (const PhysicsError&) {
      wrenches_.clear();
      throw;
    }
  }
  wrenches_.clear();
}

}  // namespace

std::unique_ptr<sim::PhysicsBackend> make_ode_backend(const sim::BackendSetup& setup) {
  return std::make_unique<OdeBackend>(setup);
}

}  // namespace nbvgrasp::backends
