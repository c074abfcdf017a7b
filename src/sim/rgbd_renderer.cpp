#include "nbvgrasp/sim/rgbd_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::sim {
namespace {

// Vertices are snapped to 1/256 px. Coordinates are kept inside a guard band of kGuardPx around the
// image (larger triangles are clipped in 3D first), so edge functions stay far inside int64.
constexpr int kSubpixelBits = 8;
constexpr double kSubpixel = 1 << kSubpixelBits;
constexpr double kGuardPx = 4096.0;
// Bounding boxes at least this wide are filled by per-row spans instead of per-pixel edge tests
// (both cover exactly the same pixels; the knob exists to check that).
#ifndef NBVGRASP_RASTER_SPAN_MIN_WIDTH
#define NBVGRASP_RASTER_SPAN_MIN_WIDTH 8
#endif
constexpr int kSpanMinWidth = NBVGRASP_RASTER_SPAN_MIN_WIDTH;

// Vertex classification bits against the clip volume (near plane + guard band) and the far plane.
constexpr std::uint8_t kOutNear = 1, kOutLeft = 2, kOutRight = 4, kOutTop = 8, kOutBottom = 16,
                       kBeyondFar = 32;
constexpr std::uint8_t kOutClip = kOutNear | kOutLeft | kOutRight | kOutTop | kOutBottom;

struct Plane {
  // 1 / z = a u + b v + c at pixel (u, v): exact for a planar triangle since 1/z is affine in the
  // image.
  double a, b, c;
};

struct Target {
  int width, height;
  float inv_near;
  float* inv_depth;  // 1 / z of the nearest hit so far; initialised to 1 / far
  std::uint16_t* label;
  Rgb* rgb;  // flat-shaded colour (only when shading)
};

struct FixedVertex {
  std::int64_t x, y;
};

struct ClipFrustum {
  // Guard band limits in normalised image coordinates (x / z, y / z).
  double x_min, x_max, y_min, y_max, near;
};

// Owner of an edge shared by two triangles (traversed in opposite directions): exactly one of them.
inline bool owns_edge(std::int64_t dx, std::int64_t dy) { return dy > 0 || (dy == 0 && dx < 0); }

// Rasterizes a triangle whose fixed-point vertices have positive signed area
// (x1 - x0)(y2 - y0) - (y1 - y0)(x2 - x0) > 0 (pixel coordinates, v down).
template <bool kShade>
void raster_triangle(const Target& t, FixedVertex p0, FixedVertex p1, FixedVertex p2,
                     const Plane& plane, std::uint16_t label, Rgb color) {
  const std::int64_t min_x = std::min({p0.x, p1.x, p2.x}), max_x = std::max({p0.x, p1.x, p2.x});
  const std::int64_t min_y = std::min({p0.y, p1.y, p2.y}), max_y = std::max({p0.y, p1.y, p2.y});
  // Pixel centres are at integer coordinates: the covered columns are ceil(min_x) .. floor(max_x).
  const int u0 = static_cast<int>(
      std::max<std::int64_t>((min_x + (1 << kSubpixelBits) - 1) >> kSubpixelBits, 0));
  const int u1 = static_cast<int>(std::min<std::int64_t>(max_x >> kSubpixelBits, t.width - 1));
  const int v0 = static_cast<int>(
      std::max<std::int64_t>((min_y + (1 << kSubpixelBits) - 1) >> kSubpixelBits, 0));
  const int v1 = static_cast<int>(std::min<std::int64_t>(max_y >> kSubpixelBits, t.height - 1));
  if (u0 > u1 || v0 > v1) return;

  // Edge function of edge a->b at point p: (b - a) x (p - a); positive inside for positive area.
  const std::int64_t dx01 = p1.x - p0.x, dy01 = p1.y - p0.y;
  const std::int64_t dx12 = p2.x - p1.x, dy12 = p2.y - p1.y;
  const std::int64_t dx20 = p0.x - p2.x, dy20 = p0.y - p2.y;
  const std::int64_t bias0 = owns_edge(dx01, dy01) ? 0 : -1;
  const std::int64_t bias1 = owns_edge(dx12, dy12) ? 0 : -1;
  const std::int64_t bias2 = owns_edge(dx20, dy20) ? 0 : -1;
  const std::int64_t px = static_cast<std::int64_t>(u0) * (1 << kSubpixelBits);
  const std::int64_t py = static_cast<std::int64_t>(v0) * (1 << kSubpixelBits);
  std::int64_t row0 = dx01 * (py - p0.y) - dy01 * (px - p0.x) + bias0;
  std::int64_t row1 = dx12 * (py - p1.y) - dy12 * (px - p1.x) + bias1;
  std::int64_t row2 = dx20 * (py - p2.y) - dy20 * (px - p2.x) + bias2;
  constexpr std::int64_t kOne = 1 << kSubpixelBits;
  const std::int64_t step_u0 = -dy01 * kOne, step_v0 = dx01 * kOne;
  const std::int64_t step_u1 = -dy12 * kOne, step_v1 = dx12 * kOne;
  const std::int64_t step_u2 = -dy20 * kOne, step_v2 = dx20 * kOne;

  auto write = [&](std::size_t i, float inv) {
    if (inv > t.inv_depth[i] && inv <= t.inv_near) {
      t.inv_depth[i] = inv;
      t.label[i] = label;
      if (kShade) t.rgb[i] = color;
    }
  };
  if (u1 - u0 < kSpanMinWidth) {
    // Small triangles (most of a 16k-face object): test every pixel of the bounding box.
    for (int v = v0; v <= v1; ++v) {
      std::int64_t w0 = row0, w1 = row1, w2 = row2;
      const double row_inv = plane.b * v + plane.c;
      const std::size_t row_offset = static_cast<std::size_t>(v) * t.width;
      for (int u = u0; u <= u1; ++u) {
        if ((w0 | w1 | w2) >= 0) write(row_offset + u, static_cast<float>(plane.a * u + row_inv));
        w0 += step_u0;
        w1 += step_u1;
        w2 += step_u2;
      }
      row0 += step_v0;
      row1 += step_v1;
      row2 += step_v2;
    }
    return;
  }
  // Wide triangles: solve each edge inequality w + s k >= 0 for the covered span [lo, hi] of every
  // row (the same pixels as the per-pixel test, without visiting the empty part of the bounding
  // box).
  const int last = u1 - u0;
  for (int v = v0; v <= v1; ++v) {
    int lo = 0, hi = last;
    const std::int64_t w[3] = {row0, row1, row2}, step[3] = {step_u0, step_u1, step_u2};
    for (int e = 0; e < 3 && lo <= hi; ++e) {
      if (step[e] > 0) {
        if (w[e] < 0)
          lo = static_cast<int>(std::max<std::int64_t>(lo, (-w[e] + step[e] - 1) / step[e]));
      } else if (step[e] < 0) {
        if (w[e] < 0)
          hi = -1;
        else
          hi = static_cast<int>(std::min<std::int64_t>(hi, w[e] / -step[e]));
      } else if (w[e] < 0) {
        hi = -1;
      }
    }
    const double row_inv = plane.b * v + plane.c;
    const std::size_t row_offset = static_cast<std::size_t>(v) * t.width;
    for (int k = lo; k <= hi; ++k) {
      const int u = u0 + k;
      write(row_offset + u, static_cast<float>(plane.a * u + row_inv));
    }
    row0 += step_v0;
    row1 += step_v1;
    row2 += step_v2;
  }
}

// Round half away from zero; inputs are inside the guard band, so no overflow.
inline std::int64_t round_fixed(double x) {
  const double s = x * kSubpixel;
  return static_cast<std::int64_t>(s >= 0 ? s + 0.5 : s - 0.5);
}
inline FixedVertex to_fixed(double u, double v) { return {round_fixed(u), round_fixed(v)}; }

// Clips a camera-frame polygon against the guard frustum (Sutherland-Hodgman).
int clip_polygon(const ClipFrustum& f, Eigen::Vector3d* poly, int n) {
  Eigen::Vector3d buffer[16];
  auto clip = [&](auto distance) {
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& a = poly[i];
      const Eigen::Vector3d& b = poly[(i + 1) % n];
      const double da = distance(a), db = distance(b);
      if (da >= 0) buffer[m++] = a;
      if ((da >= 0) != (db >= 0)) buffer[m++] = a + (b - a) * (da / (da - db));
    }
    for (int i = 0; i < m; ++i) poly[i] = buffer[i];
    n = m;
  };
  clip([&](const Eigen::Vector3d& p) { return p.z() - f.near; });
  if (n) clip([&](const Eigen::Vector3d& p) { return p.x() - f.x_min * p.z(); });
  if (n) clip([&](const Eigen::Vector3d& p) { return f.x_max * p.z() - p.x(); });
  if (n) clip([&](const Eigen::Vector3d& p) { return p.y() - f.y_min * p.z(); });
  if (n) clip([&](const Eigen::Vector3d& p) { return f.y_max * p.z() - p.y(); });
  return n;
}

inline std::uint8_t to_byte(float x) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0f, 1.0f) * 255.0f));
}

// Flat shading with a headlight: intensity 0.35 + 0.65 |cos| of the angle between the face normal n
// and the viewing direction to the face centroid (n . centroid = d for a point of the face's
// plane).
inline Rgb shade_face(const Eigen::Vector3f& color, const Eigen::Vector3d& n, double d,
                      const Eigen::Vector3d& centroid) {
  const double cosine = std::abs(d) / (n.norm() * centroid.norm());
  const float intensity = static_cast<float>(0.35 + 0.65 * std::min(1.0, cosine));
  return {to_byte(color.x() * intensity), to_byte(color.y() * intensity),
          to_byte(color.z() * intensity)};
}

// Per-thread scratch of the vertex stage, kept between calls: fresh multi-megabyte allocations per
// frame cost more in page faults than the rasterization itself.
struct Scratch {
  std::vector<Eigen::Vector3f> cam;
  std::vector<FixedVertex> fixed;
  std::vector<std::uint8_t> outcode;
};

// Resizes an image to w x h and fills it, reusing its storage.
template <class T>
void reset_image(Image<T>& image, int w, int h, const T& value) {
  image.width = w;
  image.height = h;
  image.data.assign(static_cast<std::size_t>(w) * h, value);
}

}  // namespace

RgbdRenderer::RgbdRenderer(const Scene& scene, const ObjectCatalog& catalog,
                           const RendererOptions& options)
    : options_(options) {
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& so = scene.objects[i];
    const std::string where = "scene '" + scene.name + "': objects[" + std::to_string(i) + "]";
    if (!catalog.contains(so.id))
      throw InputError(where + ".id: unknown object id '" + so.id + "'");
    if (!is_valid_pose(so.T_world_object))
      throw InputError(where + ".pose: not a finite rigid transform");
    const TriangleMesh& mesh = catalog.render_mesh(so.id);
    ObjectMesh m;
    m.vertices.reserve(mesh.vertices.size());
    for (const auto& v : mesh.vertices) m.vertices.push_back(v.cast<float>());
    m.faces = mesh.faces;
    m.color = catalog.get(so.id).color.cast<float>();
    m.T_world_object = so.T_world_object;
    objects_.push_back(std::move(m));
  }
  if (options_.render_table) {
    const Eigen::Vector2d lo = options_.table_min, hi = options_.table_max;
    if (!(lo.allFinite() && hi.allFinite() && lo.x() < hi.x() && lo.y() < hi.y()))
      throw InputError("renderer options: table_min must be below table_max in x and y");
    ObjectMesh table;
    table.vertices = {Eigen::Vector3f(lo.x(), lo.y(), 0), Eigen::Vector3f(hi.x(), lo.y(), 0),
                      Eigen::Vector3f(hi.x(), hi.y(), 0), Eigen::Vector3f(lo.x(), hi.y(), 0)};
    table.faces = {{0, 1, 2}, {0, 2, 3}};
    table.color = options_.table_color.cast<float>();
    table.two_sided = true;
    objects_.push_back(std::move(table));
  }
  for (auto& m : objects_) {
    max_vertices_ = std::max(max_vertices_, m.vertices.size());
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
    for (const auto& v : m.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    if (m.vertices.empty()) lo = hi = Eigen::Vector3f::Zero();
    m.bound_center = (0.5f * (lo + hi)).cast<double>();
    // Slightly enlarged so that float rounding never culls a visible object.
    m.bound_radius = 0.5 * (hi - lo).cast<double>().norm() * 1.001 + 1e-6;
  }
  // The table is the last mesh; it is not a scene object.
  if (options_.render_table) objects_.back().T_world_object = Pose::Identity();
}

int RgbdRenderer::num_objects() const {
  return static_cast<int>(objects_.size()) - (options_.render_table ? 1 : 0);
}

const Pose& RgbdRenderer::object_pose(int i) const {
  if (i < 0 || i >= num_objects())
    throw InputError("renderer: object index " + std::to_string(i) + " out of range");
  return objects_[static_cast<std::size_t>(i)].T_world_object;
}

void RgbdRenderer::set_object_pose(int i, const Pose& T_world_object) {
  if (i < 0 || i >= num_objects())
    throw InputError("renderer: object index " + std::to_string(i) + " out of range");
  if (!is_valid_pose(T_world_object))
    throw InputError("renderer: pose of object " + std::to_string(i) +
                     " is not a finite rigid transform");
  objects_[static_cast<std::size_t>(i)].T_world_object = T_world_object;
}

std::size_t RgbdRenderer::num_triangles() const {
  std::size_t n = 0;
  for (const auto& m : objects_) n += m.faces.size();
  return n;
}

RgbdFrame RgbdRenderer::render(const Pose& T_world_camera, const PinholeIntrinsics& K, double near,
                               double far, RenderChannels channels) const {
  RgbdFrame frame;
  render(T_world_camera, K, near, far, frame, channels);
  return frame;
}

void RgbdRenderer::render(const Pose& T_world_camera, const PinholeIntrinsics& K, double near,
                          double far, RgbdFrame& frame, RenderChannels channels) const {
  K.validate();
  if (!(std::isfinite(near) && std::isfinite(far) && near >= 1e-4 && far > near)) {
    std::ostringstream os;
    os << "render: need 1e-4 <= near < far (finite), got near = " << near << ", far = " << far;
    throw InputError(os.str());
  }
  if (!is_valid_pose(T_world_camera))
    throw InputError("render: T_world_camera is not a finite rigid transform");
  const bool shade = channels == RenderChannels::kAll;

  frame.intrinsics = K;
  frame.T_world_camera = T_world_camera;
  reset_image(frame.depth, K.width, K.height, static_cast<float>(1.0 / far));
  reset_image(frame.instance, K.width, K.height, kBackgroundLabel);
  if (shade) {
    const Rgb background{to_byte(static_cast<float>(options_.background_color.x())),
                         to_byte(static_cast<float>(options_.background_color.y())),
                         to_byte(static_cast<float>(options_.background_color.z()))};
    reset_image(frame.rgb, K.width, K.height, background);
  } else {
    frame.rgb = RgbImage();
  }
  Target target{K.width,
                K.height,
                static_cast<float>(1.0 / near),
                frame.depth.data.data(),
                frame.instance.data.data(),
                shade ? frame.rgb.data.data() : nullptr};

  const ClipFrustum frustum{(-kGuardPx - K.cx) / K.fx, (K.width - 1 + kGuardPx - K.cx) / K.fx,
                            (-kGuardPx - K.cy) / K.fy, (K.height - 1 + kGuardPx - K.cy) / K.fy,
                            near};
  // Inward unit normals of the four side planes of the image frustum (pixel centres at the border
  // +- 0.5).
  const double xl = (-0.5 - K.cx) / K.fx, xr = (K.width - 0.5 - K.cx) / K.fx;
  const double yt = (-0.5 - K.cy) / K.fy, yb = (K.height - 0.5 - K.cy) / K.fy;
  const Eigen::Vector3d side_normals[4] = {
      Eigen::Vector3d(1, 0, -xl).normalized(), Eigen::Vector3d(-1, 0, xr).normalized(),
      Eigen::Vector3d(0, 1, -yt).normalized(), Eigen::Vector3d(0, -1, yb).normalized()};

  thread_local Scratch scratch;
  if (scratch.cam.size() < max_vertices_) {
    scratch.cam.resize(max_vertices_);
    scratch.fixed.resize(max_vertices_);
    scratch.outcode.resize(max_vertices_);
  }
  Eigen::Vector3f* cam = scratch.cam.data();
  FixedVertex* fixed = scratch.fixed.data();
  std::uint8_t* outcode = scratch.outcode.data();

  const Pose T_camera_world = T_world_camera.inverse();
  const float fx = static_cast<float>(K.fx), fy = static_cast<float>(K.fy);
  const float cx = static_cast<float>(K.cx), cy = static_cast<float>(K.cy);
  const double inv_fx = 1.0 / K.fx, inv_fy = 1.0 / K.fy;

  for (std::size_t k = 0; k < objects_.size(); ++k) {
    const ObjectMesh& m = objects_[k];
    const Pose T_camera_object = T_camera_world * m.T_world_object;
    const std::uint16_t label = (options_.render_table && k + 1 == objects_.size())
                                    ? kTableLabel
                                    : object_label(static_cast<int>(k));

    // Whole-object culling by a bounding sphere.
    {
      const Eigen::Vector3d c = T_camera_object * m.bound_center;
      const double r = m.bound_radius;
      bool outside = c.z() + r < near || c.z() - r > far;
      for (const auto& n : side_normals) outside = outside || n.dot(c) < -r;
      if (outside) continue;
    }

    const Eigen::Matrix3f R = T_camera_object.linear().cast<float>();
    const Eigen::Vector3f tr = T_camera_object.translation().cast<float>();
    const float fnear = static_cast<float>(near), ffar = static_cast<float>(far);
    const std::size_t nv = m.vertices.size();
    for (std::size_t i = 0; i < nv; ++i) {
      const Eigen::Vector3f p = R * m.vertices[i] + tr;
      cam[i] = p;
      std::uint8_t code = p.z() > ffar ? kBeyondFar : 0;
      if (p.z() < fnear) {
        code |= kOutNear;
      } else {
        const float inv_z = 1.0f / p.z();
        const double u = static_cast<double>(fx * p.x() * inv_z + cx);
        const double v = static_cast<double>(fy * p.y() * inv_z + cy);
        if (u < -kGuardPx) code |= kOutLeft;
        if (u > K.width - 1 + kGuardPx) code |= kOutRight;
        if (v < -kGuardPx) code |= kOutTop;
        if (v > K.height - 1 + kGuardPx) code |= kOutBottom;
        if (!(code & kOutClip)) fixed[i] = to_fixed(u, v);
      }
      outcode[i] = code;
    }

    for (std::size_t f = 0; f < m.faces.size(); ++f) {
      const auto& face = m.faces[f];
      const int i0 = face[0], i1 = face[1], i2 = face[2];
      const std::uint8_t c0 = outcode[i0], c1 = outcode[i1], c2 = outcode[i2];
      if (c0 & c1 & c2) continue;  // entirely behind near, beyond far, or outside one guard plane

      if (!((c0 | c1 | c2) & kOutClip)) {
        // Fast path: all three vertices projected inside the guard band.
        FixedVertex p0 = fixed[i0], p1 = fixed[i1], p2 = fixed[i2];
        const std::int64_t area = (p1.x - p0.x) * (p2.y - p0.y) - (p1.y - p0.y) * (p2.x - p0.x);
        // Front faces (outward normal toward the camera) have negative area in (u, v) with v down.
        if (area == 0 || (area > 0 && !m.two_sided)) continue;
        if (area < 0) std::swap(p1, p2);
        // Quick reject before the plane set-up: most faces of a 16k-face object cover no pixel
        // centre.
        const std::int64_t min_x = std::min({p0.x, p1.x, p2.x}),
                           max_x = std::max({p0.x, p1.x, p2.x});
        const std::int64_t min_y = std::min({p0.y, p1.y, p2.y}),
                           max_y = std::max({p0.y, p1.y, p2.y});
        if (((min_x + (1 << kSubpixelBits) - 1) >> kSubpixelBits) > (max_x >> kSubpixelBits) ||
            ((min_y + (1 << kSubpixelBits) - 1) >> kSubpixelBits) > (max_y >> kSubpixelBits))
          continue;
        const Eigen::Vector3d q0 = cam[i0].cast<double>();
        const Eigen::Vector3d n = (cam[i1].cast<double>() - q0).cross(cam[i2].cast<double>() - q0);
        const double d = n.dot(q0);
        if (d == 0.0) continue;
        const Plane plane{n.x() * inv_fx / d, n.y() * inv_fy / d,
                          (n.z() - n.x() * K.cx * inv_fx - n.y() * K.cy * inv_fy) / d};
        if (shade) {
          const Eigen::Vector3d centroid =
              (q0 + cam[i1].cast<double>() + cam[i2].cast<double>()) / 3.0;
          raster_triangle<true>(target, p0, p1, p2, plane, label,
                                shade_face(m.color, n, d, centroid));
        } else {
          raster_triangle<false>(target, p0, p1, p2, plane, label, Rgb{});
        }
        continue;
      }

      // Slow path: clip in 3D against the near plane and the guard band, then fan-triangulate.
      const Eigen::Vector3d q0 = cam[i0].cast<double>(), q1 = cam[i1].cast<double>(),
                            q2 = cam[i2].cast<double>();
      const Eigen::Vector3d n = (q1 - q0).cross(q2 - q0);
      const double d = n.dot(q0);
      // d < 0: the face's normal points toward the camera centre (front face).
      if (d == 0.0 || (d > 0 && !m.two_sided)) continue;
      const Plane plane{n.x() * inv_fx / d, n.y() * inv_fy / d,
                        (n.z() - n.x() * K.cx * inv_fx - n.y() * K.cy * inv_fy) / d};
      const Rgb color = shade ? shade_face(m.color, n, d, (q0 + q1 + q2) / 3.0) : Rgb{};
      Eigen::Vector3d poly[16] = {q0, q1, q2};
      const int count = clip_polygon(frustum, poly, 3);
      if (count < 3) continue;
      FixedVertex pts[16];
      for (int j = 0; j < count; ++j)
        pts[j] = to_fixed(K.fx * poly[j].x() / poly[j].z() + K.cx,
                          K.fy * poly[j].y() / poly[j].z() + K.cy);
      for (int j = 1; j + 1 < count; ++j) {
        FixedVertex a = pts[0], b = pts[j], c = pts[j + 1];
        const std::int64_t area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if (area == 0) continue;
        if (area < 0) std::swap(b, c);
        if (shade)
          raster_triangle<true>(target, a, b, c, plane, label, color);
        else
          raster_triangle<false>(target, a, b, c, plane, label, Rgb{});
      }
    }
  }

  // Resolve: 1 / z -> z.
  float* depth = frame.depth.data.data();
  const std::uint16_t* label = frame.instance.data.data();
  const std::size_t num_pixels = frame.depth.data.size();
  for (std::size_t i = 0; i < num_pixels; ++i)
    depth[i] = label[i] == kBackgroundLabel ? 0.0f : 1.0f / depth[i];
}

}  // namespace nbvgrasp::sim
