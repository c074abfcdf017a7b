// The only CGAL translation unit of the ground truth (visibility and metrics go through MeshQuery).
#include "nbvgrasp/eval/ground_truth.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>
#include <tbb/parallel_for.h>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::eval {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Surface = CGAL::Surface_mesh<Point>;
using Side = CGAL::Side_of_triangle_mesh<Surface, Kernel>;
using Tree = Side::AABB_tree;

Point to_cgal(const Eigen::Vector3d& p) { return Point(p.x(), p.y(), p.z()); }
Eigen::Vector3d to_eigen(const Point& p) { return Eigen::Vector3d(p.x(), p.y(), p.z()); }

// Closest point of triangle abc to p, by the Voronoi region of p (vertex, edge or face region).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = va + vb + vc;
  if (!(denom > 0.0)) {
    // Degenerate (zero-area) triangle: the nearest of its three edges' closest points.
    Eigen::Vector3d best = a;
    for (const auto& [s, t] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
      const Eigen::Vector3d e = t - s;
      const double l2 = e.squaredNorm();
      const double u = l2 > 0.0 ? std::clamp((p - s).dot(e) / l2, 0.0, 1.0) : 0.0;
      const Eigen::Vector3d q = s + u * e;
      if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
    }
    return best;
  }
  return a + ab * (vb / denom) + ac * (vc / denom);
}

double box_distance2(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                     const Eigen::Vector3d& hi) {
  return (lo - p).cwiseMax(p - hi).cwiseMax(0.0).squaredNorm();
}

// Bounding-volume hierarchy for closest-point queries. CGAL's AABB_tree visits children in a fixed
// order and prunes weakly at distances of a few centimetres; visiting the nearer child first and
// pruning by box distance makes band-wide SDF queries much cheaper (docs/PERFORMANCE.md,
// "Measurements behind the code").
class DistanceBvh {
 public:
  explicit DistanceBvh(const TriangleMesh& mesh) {
    const std::size_t n = mesh.faces.size();
    tris_.reserve(n);
    for (const auto& f : mesh.faces)
      tris_.push_back({mesh.vertices[f[0]], mesh.vertices[f[1]], mesh.vertices[f[2]]});
    std::vector<int> order(n);
    std::vector<Eigen::Vector3d> centroid(n);
    for (std::size_t i = 0; i < n; ++i) {
      order[i] = static_cast<int>(i);
      centroid[i] = (tris_[i][0] + tris_[i][1] + tris_[i][2]) / 3.0;
    }
    nodes_.reserve(2 * n / kLeafSize + 2);
    build(order, centroid, 0, static_cast<int>(n));
    // Triangles in leaf order so that a leaf reads contiguous memory.
    std::vector<std::array<Eigen::Vector3d, 3>> sorted(n);
    for (std::size_t i = 0; i < n; ++i) sorted[i] = tris_[static_cast<std::size_t>(order[i])];
    tris_.swap(sorted);
  }

  // Closest surface point to p; starts from `best` (a surface point or anything with best2 = inf).
  Eigen::Vector3d closest(const Eigen::Vector3d& p, Eigen::Vector3d best, double best2) const {
    int stack[96];
    double stack_d2[96];
    int top = 0;
    stack[top] = 0;
    stack_d2[top++] = box_distance2(p, nodes_[0].lo, nodes_[0].hi);
    while (top > 0) {
      --top;
      if (stack_d2[top] >= best2) continue;
      const Node& node = nodes_[static_cast<std::size_t>(stack[top])];
      if (node.count > 0) {
        for (int i = node.first; i < node.first + node.count; ++i) {
          const auto& t = tris_[static_cast<std::size_t>(i)];
          const Eigen::Vector3d q = closest_on_triangle(p, t[0], t[1], t[2]);
          const double d2 = (q - p).squaredNorm();
          if (d2 < best2) {
            best2 = d2;
            best = q;
          }
        }
        continue;
      }
      const int l = stack[top] + 1, r = node.first;
      const double dl = box_distance2(p, nodes_[l].lo, nodes_[l].hi);
      const double dr = box_distance2(p, nodes_[r].lo, nodes_[r].hi);
      // Push the farther child first so that the nearer one is searched first.
      const bool left_first = dl <= dr;
      if (top + 2 > 96) throw std::logic_error("DistanceBvh: stack overflow");
      stack[top] = left_first ? r : l;
      stack_d2[top++] = left_first ? dr : dl;
      stack[top] = left_first ? l : r;
      stack_d2[top++] = left_first ? dl : dr;
    }
    return best;
  }

 private:
  static constexpr int kLeafSize = 4;
  struct Node {
    Eigen::Vector3d lo, hi;
    int first = 0;  // leaf: first triangle; inner: index of the right child (the left one follows)
    int count = 0;  // > 0 for a leaf
  };

  // Median split on the longest axis of the centroids; node boxes are merged bottom-up.
  int build(std::vector<int>& order, const std::vector<Eigen::Vector3d>& centroid, int begin,
            int end) {
    const int index = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    if (end - begin <= kLeafSize) {
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
      Eigen::Vector3d hi = -lo;
      for (int i = begin; i < end; ++i)
        for (const auto& v : tris_[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])]) {
          lo = lo.cwiseMin(v);
          hi = hi.cwiseMax(v);
        }
      Node& leaf = nodes_[static_cast<std::size_t>(index)];
      leaf.lo = lo;
      leaf.hi = hi;
      leaf.first = begin;
      leaf.count = end - begin;
      return index;
    }
    Eigen::Vector3d clo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d chi = -clo;
    for (int i = begin; i < end; ++i) {
      const Eigen::Vector3d& c =
          centroid[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])];
      clo = clo.cwiseMin(c);
      chi = chi.cwiseMax(c);
    }
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const int mid = begin + (end - begin) / 2;
    std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                     [&](int a, int b) {
                       return centroid[static_cast<std::size_t>(a)][axis] <
                              centroid[static_cast<std::size_t>(b)][axis];
                     });
    const int left = build(order, centroid, begin, mid);
    const int right = build(order, centroid, mid, end);
    Node& node = nodes_[static_cast<std::size_t>(index)];
    node.lo = nodes_[static_cast<std::size_t>(left)].lo.cwiseMin(
        nodes_[static_cast<std::size_t>(right)].lo);
    node.hi = nodes_[static_cast<std::size_t>(left)].hi.cwiseMax(
        nodes_[static_cast<std::size_t>(right)].hi);
    node.first = right;
    return index;
  }

  std::vector<std::array<Eigen::Vector3d, 3>> tris_;
  std::vector<Node> nodes_;
};

}  // namespace

struct MeshQuery::Impl {
  Surface surface;
  std::unique_ptr<Tree> tree;
  std::unique_ptr<Side> side;
  std::unique_ptr<DistanceBvh> bvh;
};

MeshQuery::MeshQuery(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()), mesh_(mesh) {
  if (mesh.empty()) throw InputError("MeshQuery: the mesh has no faces");
  const int nv = static_cast<int>(mesh.vertices.size());
  for (const auto& v : mesh.vertices)
    if (!v.allFinite()) throw InputError("MeshQuery: the mesh has a non-finite vertex");
  for (const auto& f : mesh.faces)
    if (f[0] < 0 || f[1] < 0 || f[2] < 0 || f[0] >= nv || f[1] >= nv || f[2] >= nv)
      throw InputError("MeshQuery: a face index is outside the vertex array");
  bounds_ = mesh.bounds();
  std::vector<Surface::Vertex_index> vids;
  vids.reserve(mesh.vertices.size());
  impl_->surface.reserve(mesh.vertices.size(), 3 * mesh.faces.size() / 2, mesh.faces.size());
  for (const auto& v : mesh.vertices) vids.push_back(impl_->surface.add_vertex(to_cgal(v)));
  for (const auto& f : mesh.faces) {
    const auto face = impl_->surface.add_face(vids[f[0]], vids[f[1]], vids[f[2]]);
    if (face == Surface::null_face())
      throw InputError(
          "MeshQuery: the mesh is not a consistently oriented 2-manifold (a face was rejected)");
  }
  // The inside test counts ray crossings: it needs a closed surface.
  if (!CGAL::is_closed(impl_->surface))
    throw InputError("MeshQuery: the mesh must be closed (it has boundary edges)");
  impl_->tree = std::make_unique<Tree>(faces(impl_->surface).first, faces(impl_->surface).second,
                                       impl_->surface);
  impl_->tree->build();
  // Distances go through DistanceBvh: CGAL's k-d tree of hints is not needed.
  impl_->tree->do_not_accelerate_distance_queries();
  impl_->side = std::make_unique<Side>(*impl_->tree);
  impl_->bvh = std::make_unique<DistanceBvh>(mesh);
}

MeshQuery::~MeshQuery() = default;

std::size_t MeshQuery::face_count() const { return mesh_.faces.size(); }

bool MeshQuery::inside(const Eigen::Vector3d& p) const {
  if (!bounds_.contains(p)) return false;
  return (*impl_->side)(to_cgal(p)) != CGAL::ON_UNBOUNDED_SIDE;
}

double MeshQuery::distance(const Eigen::Vector3d& p) const { return (closest_point(p) - p).norm(); }

Eigen::Vector3d MeshQuery::closest_point(const Eigen::Vector3d& p) const {
  return impl_->bvh->closest(p, p, std::numeric_limits<double>::infinity());
}

Eigen::Vector3d MeshQuery::closest_point(const Eigen::Vector3d& p,
                                         const Eigen::Vector3d& hint) const {
  return impl_->bvh->closest(p, hint, (hint - p).squaredNorm());
}

double MeshQuery::signed_distance(const Eigen::Vector3d& p) const {
  const double d = distance(p);
  return inside(p) ? -d : d;
}

bool MeshQuery::segment_hits(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  if (a == b) return (*impl_->side)(to_cgal(a)) == CGAL::ON_BOUNDARY;
  return impl_->tree->do_intersect(Kernel::Segment_3(to_cgal(a), to_cgal(b)));
}

double MeshQuery::first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const {
  if (direction.squaredNorm() == 0.0) return -1.0;
  const Kernel::Ray_3 ray(to_cgal(origin),
                          Kernel::Vector_3(direction.x(), direction.y(), direction.z()));
  const auto hit = impl_->tree->first_intersection(ray);
  if (!hit) return -1.0;
  Eigen::Vector3d p;
  if (const Point* point = boost::get<Point>(&hit->first)) {
    p = to_eigen(*point);
  } else if (const Kernel::Segment_3* seg = boost::get<Kernel::Segment_3>(&hit->first)) {
    // The ray runs inside a triangle's plane: the nearer end of the overlap is the hit.
    const Eigen::Vector3d s = to_eigen(seg->source()), t = to_eigen(seg->target());
    p = (s - origin).squaredNorm() < (t - origin).squaredNorm() ? s : t;
  } else {
    return -1.0;
  }
  return (p - origin).dot(direction) / direction.squaredNorm();
}

std::shared_ptr<const MeshQuery> MeshQueryCache::get(const TriangleMesh& mesh) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = queries_.find(&mesh);
    if (it != queries_.end()) return it->second;
  }
  // Built outside the lock so that two threads can build different trees at once.
  auto query = std::make_shared<const MeshQuery>(mesh);
  std::lock_guard<std::mutex> lock(mutex_);
  return queries_.emplace(&mesh, std::move(query)).first->second;
}

std::size_t MeshQueryCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queries_.size();
}

SceneGeometry::SceneGeometry(const std::vector<PosedMesh>& objects, bool with_table,
                             double table_height, MeshQueryCache* cache)
    : with_table_(with_table), table_height_(table_height) {
  if (!std::isfinite(table_height)) throw InputError("SceneGeometry: table height is not finite");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const PosedMesh& pm = objects[i];
    if (pm.mesh == nullptr)
      throw InputError("SceneGeometry: object " + std::to_string(i) + " has no mesh");
    if (!is_valid_pose(pm.T_world_object))
      throw InputError("SceneGeometry: object " + std::to_string(i) +
                       " has an invalid pose (non-finite or non-orthonormal rotation)");
  }
  objects_.resize(objects.size());
  // The search structures of a large mesh take tens of milliseconds each: build them side by side.
  // The first error by object index is the one reported, as in a serial build.
  std::vector<std::string> errors(objects.size());
  tbb::parallel_for(std::size_t{0}, objects.size(), [&](std::size_t i) {
    const PosedMesh& pm = objects[i];
    try {
      objects_[i].query =
          cache ? cache->get(*pm.mesh) : std::make_shared<const MeshQuery>(*pm.mesh);
    } catch (const InputError& e) {
      errors[i] = e.what();
    }
  });
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (!errors[i].empty())
      throw InputError("SceneGeometry: object " + std::to_string(i) + ": " + errors[i]);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const PosedMesh& pm = objects[i];
    Object& o = objects_[i];
    o.T_world_object = pm.T_world_object;
    o.T_object_world = pm.T_world_object.inverse();
    for (const auto& v : pm.mesh->vertices) o.world_bounds.extend(pm.T_world_object * v);
  }
}

TriangleMesh SceneGeometry::world_mesh(int i) const {
  const Object& o = object(i);
  return o.query->mesh().transformed(o.T_world_object);
}

bool SceneGeometry::segment_hits_object(int i, const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b) const {
  const Object& o = object(i);
  Aabb seg;
  seg.extend(a);
  seg.extend(b);
  if (!seg.intersects(o.world_bounds)) return false;
  return o.query->segment_hits(o.T_object_world * a, o.T_object_world * b);
}

bool SceneGeometry::segment_hits_table(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  return with_table_ && (a.z() < table_height_ || b.z() < table_height_);
}

VoxelBox GroundTruthVolume::object_box(int i) const {
  const Aabb& b = object_bounds(i);
  VoxelBox box;
  if (b.empty() || !b.intersects(grid_.bounds())) return box;
  const VoxelIndex last = VoxelIndex::Constant(grid_.resolution() - 1);
  box.lo = grid_.voxel_of(b.min).cwiseMax(VoxelIndex::Zero()).cwiseMin(last);
  box.hi = grid_.voxel_of(b.max).cwiseMax(VoxelIndex::Zero()).cwiseMin(last);
  return box;
}

GroundTruthVolume compute_ground_truth(const SceneGeometry& scene, const GridSpec& grid,
                                       const GroundTruthOptions& options) {
  if (!(options.sdf_band > 0.0) || !std::isfinite(options.sdf_band)) {
    std::ostringstream os;
    os << "ground truth: sdf_band " << options.sdf_band << " must be positive and finite";
    throw InputError(os.str());
  }
  if (grid.voxel_count() > std::numeric_limits<std::uint32_t>::max())
    throw InputError("ground truth: grid of " + std::to_string(grid.resolution()) +
                     "^3 voxels is too large (at most 2^32 voxels)");
  const int n = grid.resolution();
  const double h = grid.voxel_size();
  const double band = options.sdf_band;
  const double half_diagonal = 0.5 * std::sqrt(3.0) * h;
  // Beyond this distance a voxel is neither in the band nor a surface voxel: its distance need not
  // be known exactly.
  const double cutoff = std::max(band, half_diagonal);

  GroundTruthVolume gt;
  gt.grid_ = grid;
  gt.band_ = band;
  gt.labels_.assign(grid.voxel_count(), 0);
  gt.sdf_.assign(grid.voxel_count(), static_cast<float>(band));
  if (scene.with_table()) {
    for (std::size_t i = 0; i < grid.voxel_count(); ++i) {
      const double z = grid.voxel_center(grid.unlinear(i)).z() - scene.table_height();
      gt.sdf_[i] = static_cast<float>(std::clamp(z, -band, band));
      if (z < 0.0) gt.labels_[i] = kTableVoxelLabel;
    }
  }
  // Deepest object signed distance seen so far per voxel, to label interpenetrating objects.
  std::vector<float> deepest(grid.voxel_count(), std::numeric_limits<float>::infinity());

  const int count = scene.object_count();
  gt.surface_.assign(static_cast<std::size_t>(count), {});
  gt.bounds_.resize(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const SceneGeometry::Object& obj = scene.object(i);
    const MeshQuery& query = *obj.query;
    gt.bounds_[static_cast<std::size_t>(i)] = obj.world_bounds;
    // Voxels whose centres lie in the world box grown by the band.
    VoxelIndex lo, hi;
    for (int a = 0; a < 3; ++a) {
      const double lo_c = (obj.world_bounds.min[a] - cutoff - grid.origin()[a]) / h - 0.5;
      const double hi_c = (obj.world_bounds.max[a] + cutoff - grid.origin()[a]) / h - 0.5;
      lo[a] = std::max(0, static_cast<int>(std::ceil(lo_c)));
      hi[a] = std::min(n - 1, static_cast<int>(std::floor(hi_c)));
    }
    if ((lo.array() > hi.array()).any()) continue;
    const std::int32_t label = 1 + i;
    const Eigen::Vector3d step = obj.T_object_world.linear() * Eigen::Vector3d(0, 0, h);
    // Slabs of constant x write disjoint voxels, so they run in parallel. Each slab starts its own
    // chain of closest-point hints, and its surface voxels are kept apart and joined in x order,
    // so the result does not depend on how the slabs are scheduled.
    std::vector<std::vector<std::uint32_t>> slab_surface(
        static_cast<std::size_t>(hi.x() - lo.x() + 1));
    tbb::parallel_for(lo.x(), hi.x() + 1, [&](int x) {
      std::vector<std::uint32_t>& surface = slab_surface[static_cast<std::size_t>(x - lo.x())];
      Eigen::Vector3d hint = Eigen::Vector3d::Zero();
      bool have_hint = false;
      for (int y = lo.y(); y <= hi.y(); ++y) {
        Eigen::Vector3d p = obj.T_object_world * grid.voxel_center(VoxelIndex(x, y, lo.z()));
        double prev_bound = -1.0;  // lower bound on the previous voxel's distance; < 0: none yet
        bool prev_inside = false;
        for (int z = lo.z(); z <= hi.z(); ++z, p += step) {
          const std::size_t index = grid.linear(VoxelIndex(x, y, z));
          // Distance, or a lower bound that already proves it is beyond the cutoff.
          double d;
          bool exact;
          // The distance to the mesh's bounding box is a lower bound too.
          const double lower =
              std::max(prev_bound >= 0.0 ? prev_bound - h : 0.0,
                       std::sqrt(box_distance2(p, query.bounds().min, query.bounds().max)));
          if (lower > cutoff) {
            d = lower;
            exact = false;
          } else {
            const Eigen::Vector3d cp =
                have_hint ? query.closest_point(p, hint) : query.closest_point(p);
            d = (cp - p).norm();
            hint = cp;
            have_hint = true;
            exact = true;
          }
          // A ball of radius > h around either centre contains the other and no surface: same side.
          bool inside;
          if (!query.bounds().contains(p)) {
            inside = false;
          } else if (prev_bound >= 0.0 && std::max(prev_bound, d) > h) {
            inside = prev_inside;
          } else {
            inside = query.inside(p);
          }
          prev_bound = d;
          prev_inside = inside;

          const float sd = static_cast<float>(inside ? -std::min(d, band) : std::min(d, band));
          if (sd < gt.sdf_[index]) gt.sdf_[index] = sd;
          if (inside && sd < deepest[index]) {
            deepest[index] = sd;
            gt.labels_[index] = label;
          }
          if (exact && d <= half_diagonal) surface.push_back(static_cast<std::uint32_t>(index));
        }
      }
    });
    std::vector<std::uint32_t>& surface = gt.surface_[static_cast<std::size_t>(i)];
    for (const auto& part : slab_surface) surface.insert(surface.end(), part.begin(), part.end());
  }
  gt.occupied_counts_.assign(static_cast<std::size_t>(count), 0);
  for (const std::int32_t l : gt.labels_)
    if (l > 0) ++gt.occupied_counts_[static_cast<std::size_t>(l - 1)];
  return gt;
}

}  // namespace nbvgrasp::eval
