// The elastic-foundation contact force of the Simbody backend.
#include <algorithm>
#include <cmath>

#include <Simbody.h>

#include "contact_models.hpp"

namespace nbvgrasp::backends::simbody_detail {
namespace {

// Elastic-foundation contact force for TriangleMeshContact (mesh-mesh and mesh-half-space),
// replacing Simbody's ContactForceGenerator::ElasticFoundation. Same spring model: one spring per
// face of a mesh whose centroid lies inside the other surface, pressure = k x / h (k the series
// combination of the two materials' stiffnesses, h the mean layer thickness, x the distance to the
// other surface), scaled by (1 + c dx/dt) (Hunt-Crossley). The difference is friction: Simbody's
// Stribeck curve rises as the cube of the slip speed below the transition velocity v_t, so an
// object held against gravity creeps and the stiff cubic makes CPodes' Newton iterations fail; here
// mu(v) = mu v / sqrt(v^2 + v_t^2), linear near zero (a held object creeps at v_t * F_needed /
// F_max) and smooth everywhere.
class FoundationContactForce : public SimTK::ContactForceGenerator {
 public:
  /// `rolling`: rolling and spinning resistance (m), as ODE's dContactRolling rho: a torque
  /// opposing the relative angular velocity w, of magnitude rolling * N * |w| / sqrt(|w|^2 +
  /// w_t^2) (N the contact's normal force; w_t the friction transition velocity over 5 cm).
  explicit FoundationContactForce(double rolling)
      : ContactForceGenerator(SimTK::TriangleMeshContact::classTypeId()), rolling_(rolling) {}

  void calcContactForce(const SimTK::State&, const SimTK::Contact& overlap,
                        const SimTK::SpatialVec& V_S1S2, SimTK::ContactForce& out) const override {
    using Mesh = SimTK::ContactGeometry::TriangleMesh;
    const auto& contact = SimTK::TriangleMeshContact::getAs(overlap);
    const SimTK::ContactTrackerSubsystem& tracker =
        getCompliantContactSubsystem().getContactTrackerSubsystem();
    const SimTK::ContactSurface& surf1 = tracker.getContactSurface(contact.getSurface1());
    const SimTK::ContactSurface& surf2 = tracker.getContactSurface(contact.getSurface2());
    const SimTK::ContactMaterial& m1 = surf1.getMaterial();
    const SimTK::ContactMaterial& m2 = surf2.getMaterial();
    const double k1 = m1.getStiffness(), k2 = m2.getStiffness();
    const double h = 0.5 * (surf1.getThickness() + surf2.getThickness());
    const double K = k1 * k2 / (k1 + k2) / h;  // N/m^3
    const double c = 0.5 * (m1.getDissipation() + m2.getDissipation());
    const double u1 = m1.getStaticFriction(), u2 = m2.getStaticFriction();
    const double mu = u1 + u2 > 0.0 ? 2.0 * u1 * u2 / (u1 + u2) : 0.0;
    const double vt = getCompliantContactSubsystem().getTransitionVelocity();
    const SimTK::Transform& X_S1S2 = contact.getTransform();

    // Springs in S1: position, direction of the force on surface 2, penetration, area.
    struct Spring {
      SimTK::Vec3 point;
      SimTK::Vec3 n;
      double x, area;
    };
    std::vector<Spring> springs;
    const SimTK::ContactGeometry& g1 = surf1.getShape();
    const SimTK::ContactGeometry& g2 = surf2.getShape();
    const bool mesh_pair = Mesh::isInstance(g1) && Mesh::isInstance(g2);
    if (Mesh::isInstance(g1)) {
      const Mesh& mesh = Mesh::getAs(g1);
      const SimTK::Transform X_S2S1 = ~X_S1S2;
      for (int f : contact.getSurface1Faces()) {
        const SimTK::Vec3 centroid = mesh.findCentroid(f);
        bool inside = false;
        SimTK::UnitVec3 normal;
        const SimTK::Vec3 nearest = X_S1S2 * g2.findNearestPoint(X_S2S1 * centroid, inside, normal);
        if (!inside) continue;
        const SimTK::Vec3 d = centroid - nearest;  // into surface 2: the push on surface 2
        const double x = d.norm();
        if (x <= 0.0) continue;
        // Between two meshes each spring of the foundation stands on its own surface and pushes
        // along that surface's normal: where a curved object meets a pad edge the force leans with
        // the object's surface, as for rigid bodies, instead of along whichever pad face happens to
        // be nearest to the spring.
        SimTK::Vec3 n = d / x;
        if (mesh_pair) {
          const SimTK::Vec3 own = mesh.getFaceNormal(f);
          if (SimTK::dot(own, n) <= 0.0) continue;  // a face turned away from the contact
          n = own;
        }
        springs.push_back({0.5 * (centroid + nearest), n, x, mesh.getFaceArea(f)});
      }
    }
    if (Mesh::isInstance(g2)) {
      const Mesh& mesh = Mesh::getAs(g2);
      for (int f : contact.getSurface2Faces()) {
        const SimTK::Vec3 centroid = X_S1S2 * mesh.findCentroid(f);
        bool inside = false;
        SimTK::UnitVec3 normal;
        const SimTK::Vec3 nearest = g1.findNearestPoint(centroid, inside, normal);
        if (!inside) continue;
        const SimTK::Vec3 d = nearest - centroid;  // out of surface 1 toward surface 2's side
        const double x = d.norm();
        if (x <= 0.0) continue;
        SimTK::Vec3 n = d / x;
        if (mesh_pair) {
          const SimTK::Vec3 own = -(X_S1S2.R() * mesh.getFaceNormal(f));
          if (SimTK::dot(own, n) <= 0.0) continue;
          n = own;
        }
        springs.push_back({0.5 * (centroid + nearest), n, x, mesh.getFaceArea(f)});
      }
    }
    if (springs.empty()) {
      out.clear();
      return;
    }
    SimTK::Vec3 origin(0);
    double area = 0.0;
    for (const Spring& sp : springs) {
      origin += sp.area * sp.point;
      area += sp.area;
    }
    origin /= area;
    SimTK::Vec3 force(0), moment(0);
    double energy = 0.0, power = 0.0, normal_total = 0.0;
    const SimTK::Vec3& w = V_S1S2[0];
    const SimTK::Vec3& v0 = V_S1S2[1];
    for (const Spring& sp : springs) {
      // Velocity of surface 2's material at the spring relative to surface 1.
      const SimTK::Vec3 v = v0 + w % (sp.point - X_S1S2.p());
      const double xdot = -SimTK::dot(v, sp.n);  // penetration rate
      const double fk = K * sp.area * sp.x;
      const double fn = fk * (1.0 + c * xdot);
      if (fn <= 0.0) continue;  // separating faster than the material recovers
      normal_total += fn;
      const SimTK::Vec3 vt_vec = v - SimTK::dot(v, sp.n) * sp.n;
      const double slip = vt_vec.norm();
      const SimTK::Vec3 friction = (-mu * fn / std::sqrt(slip * slip + vt * vt)) * vt_vec;
      const SimTK::Vec3 f = fn * sp.n + friction;
      force += f;
      moment += (sp.point - origin) % f;
      energy += 0.5 * fk * sp.x;
      power += fk * c * xdot * xdot + mu * fn * slip * slip / std::sqrt(slip * slip + vt * vt);
    }
    if (rolling_ > 0.0) {
      // Without it nothing but the integrator stops a bottle circling on its rim.
      const double normal = normal_total;
      const double wt = vt / 0.05;
      const double wn = w.norm();
      moment -= (rolling_ * normal / std::sqrt(wn * wn + wt * wt)) * w;
      power += rolling_ * normal * wn * wn / std::sqrt(wn * wn + wt * wt);
    }
    out.setTo(contact.getContactId(), origin, SimTK::SpatialVec(moment, force), energy, power);
  }

 private:
  double rolling_ = 0.0;

  void calcContactPatch(const SimTK::State&, const SimTK::Contact&, const SimTK::SpatialVec&,
                        SimTK::ContactPatch& patch) const override {
    patch.clear();  // per-element details are not provided
  }
};

}  // namespace

SimTK::ContactForceGenerator* new_foundation_contact_force(double rolling) {
  return new FoundationContactForce(rolling);
}

}  // namespace nbvgrasp::backends::simbody_detail
