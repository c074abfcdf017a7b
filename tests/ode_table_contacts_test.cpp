// The ODE backend's object-table collider against ODE's own dCollideTrimeshPlane: the same
// contacts, bit for bit, for YCB collision meshes in random poses around the table plane.
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <ode/ode.h>

#include "nbvgrasp/core/object_catalog.hpp"
#include "table_contacts.hpp"

namespace nbvgrasp::backends::ode_internal {
namespace {

class OdeTableContacts : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() { dInitODE2(0); }
  static void TearDownTestSuite() { dCloseODE(); }
};

TEST_P(OdeTableContacts, SameContactsAsOdeForRandomPoses) {
  const ObjectCatalog catalog =
      ObjectCatalog::load(std::string(NBVGRASP_TEST_DATA_DIR) + "/objects/catalog.json");
  const TriangleMesh& mesh = catalog.collision_mesh(GetParam());
  std::vector<double> xyz;
  for (const auto& v : mesh.vertices) xyz.insert(xyz.end(), {v.x(), v.y(), v.z()});
  std::vector<dTriIndex> corners;
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) corners.push_back(static_cast<dTriIndex>(f[k]));
  const TableContactMesh table_mesh(xyz, corners);

  dSpaceID space = dSimpleSpaceCreate(nullptr);
  dTriMeshDataID data = dGeomTriMeshDataCreate();
  dGeomTriMeshDataBuildDouble(data, xyz.data(), 3 * sizeof(double),
                              static_cast<int>(mesh.vertices.size()), corners.data(),
                              static_cast<int>(corners.size()), 3 * sizeof(dTriIndex));
  dGeomID trimesh = dCreateTriMesh(space, data, nullptr, nullptr, nullptr);
  dGeomID plane = dCreatePlane(space, 0, 0, 1, 0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double r = 0.5 * (mesh.bounds().max - mesh.bounds().min).norm();
  int with_contacts = 0, without = 0;
  for (int trial = 0; trial < 300; ++trial) {
    dQuaternion q = {unit(rng), unit(rng), unit(rng), unit(rng)};
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (double& c : q) c /= norm;
    dGeomSetQuaternion(trimesh, q);
    dGeomSetPosition(trimesh, 0.5 * unit(rng), 0.5 * unit(rng), r * unit(rng));
    for (const int max_contacts : {1, 8, 64}) {
      std::vector<dContactGeom> expected(64), actual(64);
      std::memset(expected.data(), 0, expected.size() * sizeof(dContactGeom));
      std::memset(actual.data(), 0, actual.size() * sizeof(dContactGeom));
      const int n = dCollide(trimesh, plane, max_contacts, expected.data(), sizeof(dContactGeom));
      const int m =
          table_mesh.collide(trimesh, plane, max_contacts, actual.data(), sizeof(dContactGeom));
      ASSERT_EQ(m, n) << "pose " << trial << ", max " << max_contacts;
      for (int i = 0; i < n; ++i) {
        for (int a = 0; a < 3; ++a) {
          ASSERT_EQ(actual[i].pos[a], expected[i].pos[a]) << "pose " << trial << " contact " << i;
          ASSERT_EQ(actual[i].normal[a], expected[i].normal[a]);
        }
        ASSERT_EQ(actual[i].depth, expected[i].depth);
        ASSERT_EQ(actual[i].g1, expected[i].g1);
        ASSERT_EQ(actual[i].g2, expected[i].g2);
        ASSERT_EQ(actual[i].side1, expected[i].side1);
        ASSERT_EQ(actual[i].side2, expected[i].side2);
      }
      if (max_contacts == 8) (n > 0 ? with_contacts : without)++;
    }
  }
  // Both cases were exercised.
  EXPECT_GT(with_contacts, 50);
  EXPECT_GT(without, 20);
  dGeomDestroy(trimesh);
  dGeomDestroy(plane);
  dGeomTriMeshDataDestroy(data);
  dSpaceDestroy(space);
}

INSTANTIATE_TEST_SUITE_P(YcbMeshes, OdeTableContacts,
                         ::testing::Values("005_tomato_soup_can", "003_cracker_box", "011_banana"));

TEST(OdeTableContactMesh, RejectsMalformedArrays) {
  EXPECT_THROW(TableContactMesh({0.0, 1.0}, {0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(TableContactMesh({0.0, 0.0, 0.0}, {0, 0, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace nbvgrasp::backends::ode_internal
