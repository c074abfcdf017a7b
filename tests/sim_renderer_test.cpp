// RgbdRenderer, depth noise and PNG I/O against analytic ground truth: ray-plane, ray-sphere and
// ray-box intersections computed here independently of the rasterizer.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/sim/depth_noise.hpp"
#include "nbvgrasp/sim/image_io.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "test_shapes.hpp"

namespace nbvgrasp {
namespace {

using sim::RgbdRenderer;
using sim::Scene;

struct Shape {
  std::string id;
  TriangleMesh mesh;
  Eigen::Vector3d color;
};

ObjectCatalog make_catalog(const std::vector<Shape>& shapes) {
  ObjectCatalog catalog;
  for (const auto& s : shapes) {
    ObjectInfo info;
    info.id = s.id;
    info.class_name = s.id;
    info.mass = 0.1;
    info.color = s.color;
    const Aabb b = s.mesh.bounds();
    info.bbox_min = b.min;
    info.bbox_max = b.max;
    catalog.add(info);
    catalog.set_meshes(s.id, s.mesh, s.mesh);
  }
  return catalog;
}

Pose make_pose(const Eigen::Vector3d& t, const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

/// Camera at `eye` looking straight down (-z), image u along world +x, v along world -y.
Pose look_down(const Eigen::Vector3d& eye) {
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  return make_pose(eye, R);
}

Eigen::Matrix3d rotation(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

/// Entry distance of a ray (origin o, direction d) into an oriented box, or nothing.
std::optional<double> ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                              const Pose& T_world_box, const Eigen::Vector3d& half) {
  const Eigen::Vector3d ol = T_world_box.inverse() * o;
  const Eigen::Vector3d dl = T_world_box.linear().transpose() * d;
  double t0 = -1e30, t1 = 1e30;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dl[k]) < 1e-300) {
      if (std::abs(ol[k]) > half[k]) return std::nullopt;
      continue;
    }
    double a = (-half[k] - ol[k]) / dl[k], b = (half[k] - ol[k]) / dl[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (t0 > t1 || t0 <= 0) return std::nullopt;
  return t0;
}

struct World {
  Scene scene;
  ObjectCatalog catalog;
};

sim::RendererOptions no_table() {
  sim::RendererOptions o;
  o.render_table = false;
  return o;
}

// --- depth against analytic geometry -------------------------------------------------------------

TEST(RendererDepth, TiltedTablePlaneMatchesRayPlaneIntersection) {
  const ObjectCatalog catalog;
  const Scene scene;
  const RgbdRenderer renderer(scene, catalog);
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.25, 0.1, 0.4), Eigen::Vector3d(0.55, -0.05, 0.0));
  const sim::RgbdFrame f = renderer.render(T, K, 0.1, 2.0);
  double max_error = 0;
  int checked = 0, background_checked = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d = T.linear() * K.ray(u, v);  // camera z component 1: t is the depth
      const double t = -T.translation().z() / d.z();
      const Eigen::Vector3d p = T.translation() + t * d;
      const double margin = std::min({p.x() - 0.2, 0.8 - p.x(), p.y() + 0.4, 0.4 - p.y()});
      if (t > 0 && margin > 1e-4) {
        ASSERT_EQ(f.instance.at(u, v), sim::kTableLabel) << u << "," << v;
        max_error = std::max(max_error, std::abs(f.depth.at(u, v) - t));
        ++checked;
      } else if (t <= 0 || margin < -1e-4) {
        ASSERT_EQ(f.instance.at(u, v), sim::kBackgroundLabel) << u << "," << v;
        ASSERT_EQ(f.depth.at(u, v), 0.0f);
        ++background_checked;
      }
    }
  EXPECT_GT(checked, 100000);
  EXPECT_GT(background_checked, 10000);
  EXPECT_LT(max_error, 1e-3);
}

TEST(RendererDepth, SphereMatchesRaySphereIntersection) {
  // Radius 5 cm, nearest point 0.45 m from the camera. The mesh is inscribed (vertices on the
  // sphere), so pixels near the silhouette (ray offset above 0.95 r) are not compared.
  const double r = 0.05;
  const World w{
      [] {
        Scene s;
        s.objects.push_back({"sphere", make_pose(Eigen::Vector3d(0.5, 0.0, 0.05))});
        return s;
      }(),
      make_catalog({{"sphere", test::make_sphere(r, 90, 180), Eigen::Vector3d(0.8, 0.2, 0.2)}})};
  const RgbdRenderer renderer(w.scene, w.catalog, no_table());
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.2, -0.2, 0.35), Eigen::Vector3d(0.5, 0.0, 0.05));
  const sim::RgbdFrame f = renderer.render(T, K, 0.1, 2.0);
  const Eigen::Vector3d c =
      T.inverse() * Eigen::Vector3d(0.5, 0.0, 0.05);  // centre in the camera frame
  double max_error = 0;
  int inside = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d = K.ray(u, v);
      const double dn = d.norm();
      const double along = c.dot(d) / dn;
      const double offset = std::sqrt(std::max(0.0, c.squaredNorm() - along * along));
      if (offset < 0.95 * r) {
        const double t_ray =
            along - std::sqrt(r * r - offset * offset);  // distance along the unit ray
        const double depth = t_ray / dn;
        ASSERT_EQ(f.instance.at(u, v), sim::object_label(0)) << u << "," << v;
        max_error = std::max(max_error, std::abs(f.depth.at(u, v) - depth));
        ++inside;
      } else if (offset > r) {
        ASSERT_EQ(f.instance.at(u, v), sim::kBackgroundLabel) << u << "," << v;
      }
    }
  EXPECT_GT(inside, 3000);
  EXPECT_LT(max_error, 1e-3);
}

TEST(RendererDepth, BoxFacetsAreExactPlanes) {
  // A box has only planar facets: the rasterized depth must equal the ray-box entry distance to
  // float precision.
  const Eigen::Vector3d size(0.12, 0.08, 0.06);
  const Pose T_box =
      make_pose(Eigen::Vector3d(0.5, 0.02, 0.08), rotation(0.7, Eigen::Vector3d(1, 2, 3)));
  Scene scene;
  scene.objects.push_back({"box", T_box});
  const ObjectCatalog catalog =
      make_catalog({{"box", test::make_box(size), Eigen::Vector3d(0.2, 0.6, 0.3)}});
  const RgbdRenderer renderer(scene, catalog, no_table());
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.2, 0.25, 0.4), Eigen::Vector3d(0.5, 0.02, 0.08));
  const sim::RgbdFrame f = renderer.render(T, K, 0.1, 2.0);
  double max_error = 0;
  int hits = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d = T.linear() * K.ray(u, v);
      const auto grown =
          ray_box(T.translation(), d, T_box, 0.5 * size + Eigen::Vector3d::Constant(1e-5));
      const auto shrunk =
          ray_box(T.translation(), d, T_box, 0.5 * size - Eigen::Vector3d::Constant(1e-5));
      if (!grown) {
        ASSERT_EQ(f.instance.at(u, v), sim::kBackgroundLabel) << u << "," << v;
      } else if (shrunk) {
        ASSERT_EQ(f.instance.at(u, v), sim::object_label(0)) << u << "," << v;
        const auto exact = ray_box(T.translation(), d, T_box, 0.5 * size);
        max_error = std::max(max_error, std::abs(f.depth.at(u, v) - *exact));
        ++hits;
      }
    }
  EXPECT_GT(hits, 5000);
  // Float vertices in the camera frame: ~1e-6 m at grazing incidence.
  EXPECT_LT(max_error, 1e-5);
}

TEST(RendererDepth, BackProjectedDepthLiesOnTheSurface) {
  // core's back_project of rendered depth, mapped with T_world_camera, must land on the box surface
  // (signed distance of the axis-aligned box zero).
  const Eigen::Vector3d size(0.2, 0.2, 0.05);
  Scene scene;
  scene.objects.push_back({"slab", make_pose(Eigen::Vector3d(0.5, 0.0, 0.025))});
  const ObjectCatalog catalog =
      make_catalog({{"slab", test::make_box(size), Eigen::Vector3d(0.5, 0.5, 0.5)}});
  const RgbdRenderer renderer(scene, catalog, no_table());
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.3, 0.15, 0.45), Eigen::Vector3d(0.52, -0.01, 0.05));
  const sim::RgbdFrame f = renderer.render(T, K, 0.1, 2.0);
  double max_distance = 0;
  int pixels = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      if (f.instance.at(u, v) != sim::object_label(0)) continue;
      const Eigen::Vector3d p = T * K.back_project(u, v, f.depth.at(u, v));
      const Eigen::Vector3d q = (p - Eigen::Vector3d(0.5, 0.0, 0.025)).cwiseAbs() - 0.5 * size;
      max_distance = std::max(max_distance, std::abs(q.maxCoeff()));
      ++pixels;
    }
  EXPECT_GT(pixels, 20000);
  EXPECT_LT(max_distance, 1e-5);
}

// --- coverage and the pixel-centre convention
// -----------------------------------------------------

TEST(RendererInstance, BoxBehindBoxHiddenExactlyWhereGeometrySays) {
  const Eigen::Vector3d front_size(0.05, 0.06, 0.18), back_size(0.1, 0.12, 0.1);
  const Pose T_front =
      make_pose(Eigen::Vector3d(0.45, 0.0, 0.09), rotation(0.2, Eigen::Vector3d::UnitZ()));
  const Pose T_back =
      make_pose(Eigen::Vector3d(0.6, 0.03, 0.05), rotation(-0.4, Eigen::Vector3d::UnitZ()));
  Scene scene;
  scene.objects.push_back({"front", T_front});
  scene.objects.push_back({"back", T_back});
  const ObjectCatalog catalog =
      make_catalog({{"front", test::make_box(front_size), Eigen::Vector3d(1, 0, 0)},
                    {"back", test::make_box(back_size), Eigen::Vector3d(0, 0, 1)}});
  const RgbdRenderer renderer(scene, catalog);
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.15, -0.02, 0.3), Eigen::Vector3d(0.55, 0.0, 0.06));
  const sim::RgbdFrame f = renderer.render(T, K, 0.1, 2.0);
  const double eps = 1e-5;
  int back_visible = 0, back_hidden = 0, mismatches = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d o = T.translation(), d = T.linear() * K.ray(u, v);
      const auto front_in =
          ray_box(o, d, T_front, 0.5 * front_size - Eigen::Vector3d::Constant(eps));
      const auto front_out =
          ray_box(o, d, T_front, 0.5 * front_size + Eigen::Vector3d::Constant(eps));
      const auto back_in = ray_box(o, d, T_back, 0.5 * back_size - Eigen::Vector3d::Constant(eps));
      const auto back_out = ray_box(o, d, T_back, 0.5 * back_size + Eigen::Vector3d::Constant(eps));
      const std::uint16_t got = f.instance.at(u, v);
      if (front_in) {
        mismatches += got != sim::object_label(0);
        if (back_in) ++back_hidden;
      } else if (!front_out && back_in) {
        mismatches += got != sim::object_label(1);
        ++back_visible;
      } else if (!front_out && !back_out) {
        mismatches += got == sim::object_label(0) || got == sim::object_label(1);
      }
    }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(back_visible, 2000);
  EXPECT_GT(back_hidden, 2000);
}

struct TopFaceView {
  sim::RgbdFrame frame;
  std::vector<Eigen::Vector2d> corners;  // projected top-face corners, in order around the face
  Eigen::Vector2d centre;                // projected face centre
};

// A 12 x 10 cm box top face seen from straight above at 0.5 m, yawed 7 deg so its edges are
// slanted.
TopFaceView render_top_face() {
  const Eigen::Vector3d size(0.12, 0.1, 0.05);
  const Pose T_box = make_pose(Eigen::Vector3d(0.5, 0.0, 0.025),
                               rotation(deg_to_rad(7.0), Eigen::Vector3d::UnitZ()));
  Scene scene;
  scene.objects.push_back({"box", T_box});
  const ObjectCatalog catalog =
      make_catalog({{"box", test::make_box(size), Eigen::Vector3d(0.5, 0.5, 0.5)}});
  const RgbdRenderer renderer(scene, catalog, no_table());
  const PinholeIntrinsics K;
  const Pose T = look_down(Eigen::Vector3d(0.5137, 0.0071, 0.55));
  TopFaceView view;
  view.frame = renderer.render(T, K, 0.1, 2.0);
  const Pose T_camera_world = T.inverse();
  for (const auto& c : {Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, -1), Eigen::Vector2d(1, 1),
                        Eigen::Vector2d(-1, 1)})
    view.corners.push_back(
        K.project(T_camera_world * (T_box * Eigen::Vector3d(c.x() * 0.06, c.y() * 0.05, 0.025))));
  view.centre = K.project(T_camera_world * (T_box * Eigen::Vector3d(0, 0, 0.025)));
  return view;
}

TEST(RendererPixels, MaskCentroidIsProjectedCentre) {
  // Pixel (u, v) samples the ray through integer coordinates: a half-pixel convention error would
  // move the centroid of a large mask by 0.5 px.
  const TopFaceView view = render_top_face();
  double su = 0, sv = 0;
  int n = 0;
  for (int v = 0; v < view.frame.instance.height; ++v)
    for (int u = 0; u < view.frame.instance.width; ++u)
      if (view.frame.instance.at(u, v) == sim::object_label(0)) {
        su += u;
        sv += v;
        ++n;
      }
  ASSERT_GT(n, 5000);
  EXPECT_NEAR(su / n, view.centre.x(), 0.05);
  EXPECT_NEAR(sv / n, view.centre.y(), 0.05);
}

TEST(RendererPixels, RenderedCornerRoundTripsWithinHalfPixel) {
  // Locate the top-left corner of the rendered face from the mask alone: fit its two slanted edges
  // to the coverage transitions (edge at first covered pixel - 0.5), intersect, and compare with
  // the projection.
  const TopFaceView view = render_top_face();
  const auto& mask = view.frame.instance;
  const auto covered = [&](int u, int v) {
    return mask.contains(u, v) && mask.at(u, v) == sim::object_label(0);
  };
  // Corner with the smallest u + v and its neighbours.
  int c = 0;
  for (int i = 1; i < 4; ++i)
    if (view.corners[i].sum() < view.corners[c].sum()) c = i;
  const Eigen::Vector2d C = view.corners[c], A = view.corners[(c + 1) % 4],
                        B = view.corners[(c + 3) % 4];
  const Eigen::Vector2d horizontal = std::abs((A - C).x()) > std::abs((B - C).x()) ? A : B;
  const Eigen::Vector2d vertical = horizontal == A ? B : A;

  // Top edge: v = a u + b from the first covered row of each column.
  auto fit = [](const std::vector<Eigen::Vector2d>& pts) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const auto& p : pts) {
      sx += p.x();
      sy += p.y();
      sxx += p.x() * p.x();
      sxy += p.x() * p.y();
    }
    const double n = static_cast<double>(pts.size());
    const double a = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    return Eigen::Vector2d(a, (sy - a * sx) / n);
  };
  std::vector<Eigen::Vector2d> top, left;
  for (int u = static_cast<int>(C.x() + 0.2 * (horizontal - C).x());
       u <= static_cast<int>(C.x() + 0.8 * (horizontal - C).x()); ++u) {
    int v = static_cast<int>(std::min(C.y(), horizontal.y())) - 3;
    while (!covered(u, v) && v < mask.height) ++v;
    top.emplace_back(u, v - 0.5);
  }
  for (int v = static_cast<int>(C.y() + 0.2 * (vertical - C).y());
       v <= static_cast<int>(C.y() + 0.8 * (vertical - C).y()); ++v) {
    int u = static_cast<int>(std::min(C.x(), vertical.x())) - 3;
    while (!covered(u, v) && u < mask.width) ++u;
    left.emplace_back(v, u - 0.5);
  }
  ASSERT_GT(top.size(), 30u);
  ASSERT_GT(left.size(), 30u);
  const Eigen::Vector2d t = fit(top);   // v = t0 u + t1
  const Eigen::Vector2d l = fit(left);  // u = l0 v + l1
  // Intersection: u = l0 (t0 u + t1) + l1.
  const double u = (l[0] * t[1] + l[1]) / (1 - l[0] * t[0]);
  const double v = t[0] * u + t[1];
  EXPECT_LT((Eigen::Vector2d(u, v) - C).norm(), 0.5)
      << "rendered corner " << u << "," << v << " projected " << C.transpose();
}

// --- behaviour -----------------------------------------------------------------------------------

World two_boxes() {
  World w;
  w.catalog = make_catalog(
      {{"a", test::make_box(Eigen::Vector3d(0.06, 0.06, 0.1)), Eigen::Vector3d(0.9, 0.1, 0.1)},
       {"b", test::make_sphere(0.04, 16, 32), Eigen::Vector3d(0.1, 0.8, 0.1)}});
  w.scene.objects.push_back({"a", make_pose(Eigen::Vector3d(0.45, -0.05, 0.05))});
  w.scene.objects.push_back({"b", make_pose(Eigen::Vector3d(0.55, 0.05, 0.04))});
  return w;
}

const Pose kView = look_at(Eigen::Vector3d(0.15, 0.0, 0.4), Eigen::Vector3d(0.5, 0.0, 0.05));

TEST(RendererBehaviour, RenderIsBitIdenticalAcrossCalls) {
  const World w = two_boxes();
  const RgbdRenderer renderer(w.scene, w.catalog);
  const sim::RgbdFrame a = renderer.render(kView, PinholeIntrinsics(), 0.1, 2.0);
  const sim::RgbdFrame b = renderer.render(kView, PinholeIntrinsics(), 0.1, 2.0);
  EXPECT_EQ(0, std::memcmp(a.depth.data.data(), b.depth.data.data(),
                           a.depth.data.size() * sizeof(float)));
  EXPECT_EQ(a.instance.data, b.instance.data);
  EXPECT_EQ(a.rgb.data, b.rgb.data);
}

TEST(RendererBehaviour, SetObjectPoseEqualsSceneWithThatPose) {
  World w = two_boxes();
  RgbdRenderer moved(w.scene, w.catalog);
  const Pose p =
      make_pose(Eigen::Vector3d(0.5, 0.08, 0.05), rotation(0.5, Eigen::Vector3d::UnitZ()));
  moved.set_object_pose(0, p);
  w.scene.objects[0].T_world_object = p;
  const RgbdRenderer fresh(w.scene, w.catalog);
  const PinholeIntrinsics K;
  const sim::RgbdFrame a = moved.render(kView, K, 0.1, 2.0), b = fresh.render(kView, K, 0.1, 2.0);
  EXPECT_EQ(a.instance.data, b.instance.data);
  EXPECT_EQ(0, std::memcmp(a.depth.data.data(), b.depth.data.data(),
                           a.depth.data.size() * sizeof(float)));
  EXPECT_TRUE(moved.object_pose(0).isApprox(p));
}

TEST(RendererBehaviour, ConcurrentRendersMatchSerial) {
  const World w = two_boxes();
  const RgbdRenderer renderer(w.scene, w.catalog);
  const PinholeIntrinsics K;
  std::vector<Pose> views;
  for (int i = 0; i < 8; ++i)
    views.push_back(hemisphere_view(Eigen::Vector3d(0.5, 0, 0.1), 0.45, 0.7 * i, 0.6));
  std::vector<sim::RgbdFrame> serial, parallel(views.size());
  for (const auto& v : views) serial.push_back(renderer.render(v, K, 0.1, 2.0));
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (std::size_t i = static_cast<std::size_t>(t); i < views.size(); i += 4)
        parallel[i] = renderer.render(views[i], K, 0.1, 2.0);
    });
  for (auto& t : threads) t.join();
  for (std::size_t i = 0; i < views.size(); ++i) {
    EXPECT_EQ(serial[i].instance.data, parallel[i].instance.data) << i;
    EXPECT_EQ(serial[i].depth.data, parallel[i].depth.data) << i;
  }
}

TEST(RendererBehaviour, NearPlaneClipsTheTable) {
  // Grazing view from 4 cm above the table: the table crosses the near plane and reaches behind the
  // camera.
  const ObjectCatalog catalog;
  const RgbdRenderer renderer(Scene{}, catalog);
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.3, 0.0, 0.04), Eigen::Vector3d(0.7, 0.05, 0.0));
  const double near = 0.15, far = 2.0;
  const sim::RgbdFrame f = renderer.render(T, K, near, far);
  int clipped = 0, kept = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d = T.linear() * K.ray(u, v);
      const double t = -T.translation().z() / d.z();
      const Eigen::Vector3d p = T.translation() + t * d;
      const double margin = std::min({p.x() - 0.2, 0.8 - p.x(), p.y() + 0.4, 0.4 - p.y()});
      if (t <= 0 || margin < -1e-4 || t < near * (1 - 1e-6)) {
        ASSERT_EQ(f.depth.at(u, v), 0.0f) << u << "," << v;
        if (t > 0 && margin > 0) ++clipped;
      } else if (margin > 1e-4 && t > near * (1 + 1e-6)) {
        ASSERT_EQ(f.instance.at(u, v), sim::kTableLabel) << u << "," << v;
        ASSERT_NEAR(f.depth.at(u, v), t, 1e-5) << u << "," << v;
        ++kept;
      }
    }
  EXPECT_GT(clipped, 1000);
  EXPECT_GT(kept, 10000);
}

TEST(RendererBehaviour, BeyondFarIsNoReturn) {
  const World w = two_boxes();
  const RgbdRenderer renderer(w.scene, w.catalog);
  const sim::RgbdFrame f = renderer.render(kView, PinholeIntrinsics(), 0.1, 0.3);
  for (std::size_t i = 0; i < f.depth.data.size(); ++i) {
    if (f.depth.data[i] == 0.0f)
      EXPECT_EQ(f.instance.data[i], sim::kBackgroundLabel);
    else
      EXPECT_LE(f.depth.data[i], 0.3f * (1 + 1e-6f));
  }
}

TEST(RendererBehaviour, FlatShadingUsesCatalogColour) {
  // Straight above a box: at the principal point the top face is seen head-on (full intensity).
  const Eigen::Vector3d color(0.8, 0.4, 0.2);
  Scene scene;
  scene.objects.push_back({"box", make_pose(Eigen::Vector3d(0.5, 0.0, 0.05))});
  const ObjectCatalog catalog =
      make_catalog({{"box", test::make_box(Eigen::Vector3d(0.1, 0.1, 0.1)), color}});
  const RgbdRenderer renderer(scene, catalog);
  PinholeIntrinsics K;
  K.cx = 320;
  K.cy = 240;
  const sim::RgbdFrame f = renderer.render(look_down(Eigen::Vector3d(0.5, 0.0, 0.6)), K, 0.1, 2.0);
  const Rgb c = f.rgb.at(320, 240);
  EXPECT_NEAR(c[0], 204, 1);
  EXPECT_NEAR(c[1], 102, 1);
  EXPECT_NEAR(c[2], 51, 1);
  EXPECT_EQ(f.rgb.at(0, 0), (Rgb{0, 0, 0})) << "background";
}

TEST(RendererBehaviour, DepthInstanceChannelsSkipRgb) {
  const World w = two_boxes();
  const RgbdRenderer renderer(w.scene, w.catalog);
  const sim::RgbdFrame a =
      renderer.render(kView, PinholeIntrinsics(), 0.1, 2.0, sim::RenderChannels::kDepthInstance);
  const sim::RgbdFrame b = renderer.render(kView, PinholeIntrinsics(), 0.1, 2.0);
  EXPECT_TRUE(a.rgb.empty());
  EXPECT_EQ(a.instance.data, b.instance.data);
}

TEST(RendererBehaviour, InvalidArgumentsThrow) {
  const World w = two_boxes();
  RgbdRenderer renderer(w.scene, w.catalog);
  EXPECT_THROW(renderer.render(kView, PinholeIntrinsics(), 0.5, 0.2), InputError);
  EXPECT_THROW(renderer.render(kView, PinholeIntrinsics(), 0.0, 2.0), InputError);
  PinholeIntrinsics bad;
  bad.width = 0;
  EXPECT_THROW(renderer.render(kView, bad, 0.1, 2.0), InputError);
  EXPECT_THROW(renderer.set_object_pose(5, Pose::Identity()), InputError);
}

// --- depth noise ---------------------------------------------------------------------------------

// A fronto-parallel plane at distance z filling a small (160 x 120) image.
struct NoisePlane {
  PinholeIntrinsics K;
  DepthImage depth;
};

NoisePlane plane_at(double z) {
  NoisePlane p;
  p.K = PinholeIntrinsics().scaled(0.25);
  sim::RendererOptions o;
  o.table_min = Eigen::Vector2d(-10, -10);
  o.table_max = Eigen::Vector2d(10, 10);
  const ObjectCatalog catalog;
  const RgbdRenderer renderer(Scene{}, catalog, o);
  p.depth = renderer.render(look_down(Eigen::Vector3d(0, 0, z)), p.K, 0.05, 5.0).depth;
  return p;
}

TEST(DepthNoise, NoneIsBitIdentical) {
  const NoisePlane p = plane_at(0.5);
  DepthImage a = p.depth, b = p.depth;
  Rng r1 = make_rng(1, "noise"), r2 = make_rng(2, "noise");
  sim::apply_depth_noise(a, "none", p.K, r1);
  sim::apply_depth_noise(b, "none", p.K, r2);
  EXPECT_EQ(0, std::memcmp(a.data.data(), p.depth.data.data(), a.data.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(b.data.data(), p.depth.data.data(), b.data.size() * sizeof(float)));
}

TEST(DepthNoise, SameSeedSameNoise) {
  const NoisePlane p = plane_at(0.5);
  for (const char* model : {"dex", "stereo"}) {
    DepthImage a = p.depth, b = p.depth;
    Rng r1 = make_rng(7, "noise"), r2 = make_rng(7, "noise");
    sim::apply_depth_noise(a, model, p.K, r1);
    sim::apply_depth_noise(b, model, p.K, r2);
    EXPECT_EQ(a.data, b.data) << model;
    EXPECT_NE(a.data, p.depth.data) << model;
  }
}

TEST(DepthNoise, DexMatchesGammaFactorAndSmoothedField) {
  // Model: d' = g d + n, g ~ Gamma(1000, 0.001) (mean 1, std 0.0316), n = bilinear upsampling
  // (factor 4) of i.i.d. N(0, 5 mm): per-pixel variance sigma^2 (a^2 + (1 - a)^2)(b^2 + (1 - b)^2)
  // with the bilinear weights a, b of the pixel. Estimate g per image from the image mean (the
  // field averages out).
  const double z = 0.5, sigma = 0.005;
  const NoisePlane p = plane_at(z);
  const int w = p.K.width, h = p.K.height;
  // Expected field variance, averaged over pixels (weights from the cv::resize INTER_LINEAR
  // mapping).
  auto weight_factor = [](int dst, int n_dst, int n_src) {
    double s = std::max(0.0, (dst + 0.5) * n_src / n_dst - 0.5);
    double a = s - std::floor(s);
    if (std::floor(s) >= n_src - 1) a = 0;
    return a * a + (1 - a) * (1 - a);
  };
  double field_var = 0;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      field_var += weight_factor(u, w, w / 4) * weight_factor(v, h, h / 4);
  field_var *= sigma * sigma / (w * h);

  Rng rng = make_rng(11, "noise");
  const int images = 1500;
  double sg = 0, sgg = 0, sr = 0, srr = 0;
  std::size_t nr = 0;
  for (int k = 0; k < images; ++k) {
    DepthImage d = p.depth;
    sim::apply_depth_noise(d, "dex", p.K, rng);
    double mean = 0;
    for (float x : d.data) mean += x;
    mean /= static_cast<double>(d.data.size());
    const double g = mean / z;
    sg += g;
    sgg += g * g;
    for (float x : d.data) {
      const double r = x - g * z;
      sr += r;
      srr += r * r;
      ++nr;
    }
  }
  const double g_mean = sg / images, g_std = std::sqrt(sgg / images - g_mean * g_mean);
  EXPECT_NEAR(g_mean, 1.0, 0.1 * 0.0316) << "mean of the gamma factor";
  EXPECT_NEAR(g_std, std::sqrt(1000.0) * 0.001, 0.1 * 0.0316) << "std of the gamma factor";
  const double r_mean = sr / nr, r_std = std::sqrt(srr / nr - r_mean * r_mean);
  EXPECT_NEAR(r_mean, 0.0, 0.1 * sigma);
  EXPECT_NEAR(r_std, std::sqrt(field_var), 0.1 * std::sqrt(field_var)) << "field std";
}

TEST(DepthNoise, StereoMatchesDisparityModel) {
  // sigma_z = z^2 * 0.08 / (fx * 0.05); with 1 mm rounding the std is sqrt(sigma_z^2 + (1 mm)^2 /
  // 12).
  const double z = 1.0;
  const NoisePlane p = plane_at(z);
  const double sigma_z = z * z * 0.08 / (p.K.fx * 0.05);
  const double expected_std = std::sqrt(sigma_z * sigma_z + 1e-6 / 12.0);
  Rng rng = make_rng(5, "noise");
  double s = 0, ss = 0;
  std::size_t n = 0;
  bool quantised = true;
  for (int k = 0; k < 100; ++k) {
    DepthImage d = p.depth;
    sim::apply_depth_noise(d, "stereo", p.K, rng);
    for (float x : d.data) {
      const double mm = x * 1000.0;
      quantised = quantised && std::abs(mm - std::round(mm)) < 1e-3;
      s += x;
      ss += static_cast<double>(x) * x;
      ++n;
    }
  }
  const double mean = s / n, std = std::sqrt(ss / n - mean * mean);
  EXPECT_TRUE(quantised);
  EXPECT_NEAR(mean, z, 0.1 * sigma_z);
  EXPECT_NEAR(std, expected_std, 0.1 * expected_std);
}

TEST(DepthNoise, StereoInvalidBelowMinimumRange) {
  const NoisePlane p = plane_at(0.15);
  DepthImage d = p.depth;
  Rng rng = make_rng(5, "noise");
  sim::apply_depth_noise(d, "stereo", p.K, rng);
  for (float x : d.data) ASSERT_EQ(x, 0.0f);
}

TEST(DepthNoise, NoReturnStaysNoReturn) {
  const World w = two_boxes();
  const RgbdRenderer renderer(w.scene, w.catalog, no_table());
  const PinholeIntrinsics K;
  const DepthImage clean = renderer.render(kView, K, 0.1, 2.0).depth;
  for (const char* model : {"dex", "stereo"}) {
    DepthImage d = clean;
    Rng rng = make_rng(3, model);
    sim::apply_depth_noise(d, model, K, rng);
    for (std::size_t i = 0; i < d.data.size(); ++i) {
      if (clean.data[i] == 0.0f) {
        ASSERT_EQ(d.data[i], 0.0f) << model;
      }
    }
  }
}

TEST(DepthNoise, UnknownModelListsTheModels) {
  DepthImage d(4, 4, 0.5f);
  PinholeIntrinsics K;
  K.width = K.height = 4;
  Rng rng = make_rng(1, "noise");
  try {
    sim::apply_depth_noise(d, "kinect", K, rng);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'kinect'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("none, dex, stereo"), std::string::npos) << e.what();
  }
}

// --- PNG I/O -------------------------------------------------------------------------------------

std::string temp_png(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("nbvgrasp_sim_test_" + name + ".png")).string();
}

TEST(ImageIo, DepthPngRoundTripsInMillimetres) {
  DepthImage d(3, 2, 0.0f);
  d.at(0, 0) = 0.5004f;
  d.at(1, 0) = 1.2346f;
  d.at(2, 1) = 65.6f;  // beyond 16 bits of mm: no return
  const std::string path = temp_png("depth");
  sim::write_depth_png_mm(path, d);
  const DepthImage r = sim::read_depth_png_mm(path);
  ASSERT_EQ(r.width, 3);
  ASSERT_EQ(r.height, 2);
  EXPECT_FLOAT_EQ(r.at(0, 0), 0.5f);
  EXPECT_FLOAT_EQ(r.at(1, 0), 1.235f);
  EXPECT_EQ(r.at(2, 1), 0.0f);
  EXPECT_EQ(r.at(0, 1), 0.0f);
  std::filesystem::remove(path);
}

TEST(ImageIo, InstanceRgbAndMaskRoundTrip) {
  InstanceImage inst(4, 3, 0);
  inst.at(1, 2) = 300;
  RgbImage rgb(4, 3, Rgb{1, 2, 3});
  rgb.at(3, 0) = Rgb{250, 128, 7};
  Mask mask(4, 3, 0);
  mask.at(2, 1) = 1;
  sim::write_instance_png(temp_png("inst"), inst);
  sim::write_rgb_png(temp_png("rgb"), rgb);
  sim::write_mask_png(temp_png("mask"), mask);
  EXPECT_EQ(sim::read_instance_png(temp_png("inst")).data, inst.data);
  EXPECT_EQ(sim::read_rgb_png(temp_png("rgb")).data, rgb.data);
  EXPECT_EQ(sim::read_mask_png(temp_png("mask")).data, mask.data);
  for (const char* n : {"inst", "rgb", "mask"}) std::filesystem::remove(temp_png(n));
}

TEST(ImageIo, ErrorsNameTheFile) {
  try {
    sim::read_depth_png_mm("/nonexistent/depth.png");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/depth.png"), std::string::npos) << e.what();
  }
  const std::string path = temp_png("not_depth");
  sim::write_rgb_png(path, RgbImage(2, 2, Rgb{1, 2, 3}));
  try {
    sim::read_depth_png_mm(path);
    FAIL() << "an 8-bit colour PNG is not a depth image";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("16-bit single-channel"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  EXPECT_THROW(sim::write_depth_png_mm("/nonexistent/dir/d.png", DepthImage(2, 2, 1.0f)),
               InputError);
}

}  // namespace
}  // namespace nbvgrasp
