#include "nbvgrasp/eval/mesh_preparation.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_policies.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>
#include <CGAL/alpha_wrap_3.h>
#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"

namespace nbvgrasp::eval {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;
namespace SMS = CGAL::Surface_mesh_simplification;

void to_soup(const TriangleMesh& mesh, std::vector<Point>* points,
             std::vector<std::vector<std::size_t>>* polys) {
  points->clear();
  polys->clear();
  for (const auto& v : mesh.vertices) points->emplace_back(v.x(), v.y(), v.z());
  for (const auto& f : mesh.faces)
    polys->push_back({static_cast<std::size_t>(f[0]), static_cast<std::size_t>(f[1]),
                      static_cast<std::size_t>(f[2])});
}

TriangleMesh from_surface_mesh(const SurfaceMesh& sm) {
  TriangleMesh out;
  std::vector<int> index(sm.number_of_vertices() + sm.number_of_removed_vertices(), -1);
  for (auto v : sm.vertices()) {
    index[v.idx()] = static_cast<int>(out.vertices.size());
    const Point& p = sm.point(v);
    out.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (auto f : sm.faces()) {
    std::array<int, 3> tri{};
    int k = 0;
    for (auto v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
      if (k < 3) tri[k] = index[v.idx()];
      ++k;
    }
    if (k == 3) out.faces.push_back(tri);
  }
  return out;
}

// Removes faces of (near) zero area and welds coincident vertices, as CGAL's soup repair does.
bool repair_to_mesh(const TriangleMesh& raw, SurfaceMesh* sm, std::vector<std::string>* repairs) {
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polys;
  to_soup(raw, &points, &polys);
  const std::size_t faces_before = polys.size();
  const std::size_t points_before = points.size();
  // Zero-area faces come with coincident vertices in scanned meshes: drop them *before* welding, or
  // the weld turns each coincident pair into a non-manifold edge.
  std::vector<std::vector<std::size_t>> kept;
  for (const auto& p : polys) {
    const auto a = points[p[0]], b = points[p[1]], c = points[p[2]];
    if (std::sqrt(CGAL::cross_product(b - a, c - a).squared_length()) * 0.5 < 1e-14) continue;
    kept.push_back(p);
  }
  polys.swap(kept);
  // Welding can turn a sliver pair into two copies of one triangle (a zero-volume flap): drop both.
  PMP::repair_polygon_soup(
      points, polys, CGAL::parameters::erase_all_duplicates(true).require_same_orientation(false));
  if (polys.size() != faces_before || points.size() != points_before) {
    std::ostringstream os;
    os << "soup repair: " << (points_before - points.size()) << " duplicate points merged, "
       << (faces_before - polys.size()) << " degenerate faces removed";
    repairs->push_back(os.str());
  }
  if (!PMP::orient_polygon_soup(points, polys))
    repairs->push_back("orientation needed duplicated points");
  sm->clear();
  PMP::polygon_soup_to_polygon_mesh(points, polys, *sm);
  if (sm->is_empty() || !CGAL::is_triangle_mesh(*sm)) return false;
  if (!CGAL::is_closed(*sm)) {
    std::vector<SurfaceMesh::Halfedge_index> holes;
    PMP::extract_boundary_cycles(*sm, std::back_inserter(holes));
    for (auto h : holes) {
      std::vector<SurfaceMesh::Face_index> patch;
      PMP::triangulate_hole(*sm, h, std::back_inserter(patch));
    }
    std::ostringstream os;
    os << "filled " << holes.size() << " hole(s)";
    repairs->push_back(os.str());
    if (!CGAL::is_closed(*sm)) return false;
  }
  if (!PMP::is_outward_oriented(*sm)) {
    PMP::reverse_face_orientations(*sm);
    repairs->push_back("reversed face orientation");
  }
  const TriangleMesh check = from_surface_mesh(*sm);
  return analyze_topology(check).valid() && check.signed_volume() > 0;
}

SurfaceMesh alpha_wrap(const TriangleMesh& raw, double alpha, double offset) {
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polys;
  to_soup(raw, &points, &polys);
  SurfaceMesh wrap;
  CGAL::alpha_wrap_3(points, polys, alpha, offset, wrap);
  return wrap;
}

double diagonal(const TriangleMesh& m) { return m.bounds().extents().norm(); }

}  // namespace

TriangleMesh read_raw_mesh(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": mesh file does not exist");
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polys;
  if (!CGAL::IO::read_polygon_soup(path, points, polys) || polys.empty())
    throw InputError(path + ": cannot read a polygon mesh (OBJ, STL, PLY or OFF expected)");
  TriangleMesh mesh;
  for (const auto& p : points) mesh.vertices.emplace_back(p.x(), p.y(), p.z());
  for (const auto& poly : polys) {
    if (poly.size() < 3) continue;
    for (std::size_t i = 1; i + 1 < poly.size(); ++i)
      mesh.faces.push_back(
          {static_cast<int>(poly[0]), static_cast<int>(poly[i]), static_cast<int>(poly[i + 1])});
  }
  for (const auto& f : mesh.faces)
    for (int i : f)
      if (i < 0 || i >= static_cast<int>(mesh.vertices.size()))
        throw InputError(path + ": face index out of range");
  if (mesh.faces.empty()) throw InputError(path + ": mesh has no triangles");
  return mesh;
}

PreparedMesh prepare_mesh(const TriangleMesh& raw, const std::string& name,
                          const MeshPreparationOptions& options) {
  if (raw.faces.empty()) throw InputError(name + ": mesh has no faces");
  for (const auto& v : raw.vertices)
    if (!v.allFinite()) throw InputError(name + ": mesh has non-finite vertices");
  const double diag = diagonal(raw);
  if (!(diag > 1e-6)) throw InputError(name + ": mesh is degenerate (zero extent)");
  PreparedMesh out;
  SurfaceMesh sm;
  if (repair_to_mesh(raw, &sm, &out.repairs)) {
    out.render = from_surface_mesh(sm);
  } else {
    out.repairs.push_back("not closed/manifold after repair: render mesh alpha-wrapped");
    SurfaceMesh wrap = alpha_wrap(raw, diag * options.wrap_alpha_relative / 4.0,
                                  diag * options.wrap_offset_relative);
    out.render = from_surface_mesh(wrap);
    const MeshTopology t = analyze_topology(out.render);
    if (!t.valid() || !(out.render.signed_volume() > 0))
      throw InputError(name + ": mesh cannot be repaired into a closed manifold (" + t.describe() +
                       ")");
  }

  // Collision mesh: a watertight wrap removes scan tunnels and self-intersections, then decimation.
  SurfaceMesh wrap = alpha_wrap(out.render, diag * options.wrap_alpha_relative,
                                diag * options.wrap_offset_relative);
  if (static_cast<int>(wrap.number_of_faces()) > options.max_collision_faces) {
    // A closed triangle mesh has E = 1.5 F.
    const std::size_t edges = static_cast<std::size_t>(options.max_collision_faces) * 3 / 2;
    using GH = SMS::GarlandHeckbert_plane_policies<SurfaceMesh, Kernel>;
    GH gh(wrap);
    SMS::Count_stop_predicate<SurfaceMesh> stop(edges);
    SMS::edge_collapse(wrap, stop,
                       CGAL::parameters::get_cost(gh.get_cost()).get_placement(gh.get_placement()));
    wrap.collect_garbage();
  }
  out.collision = from_surface_mesh(wrap);
  const MeshTopology t = analyze_topology(out.collision);
  if (!t.valid() || !(out.collision.signed_volume() > 0))
    throw InputError(name + ": collision mesh is not a closed manifold after simplification (" +
                     t.describe() + ")");
  if (static_cast<int>(out.collision.faces.size()) > options.max_collision_faces)
    throw InputError(name + ": collision mesh has " + std::to_string(out.collision.faces.size()) +
                     " faces, more than " + std::to_string(options.max_collision_faces));
  std::ostringstream os;
  os << "collision: alpha wrap + simplification to " << out.collision.faces.size() << " faces";
  out.repairs.push_back(os.str());
  return out;
}

std::vector<RawObject> read_raw_object_list(const std::string& dir) {
  const std::string path = dir + "/objects.json";
  std::ifstream in(path);
  if (!in)
    throw InputError(path +
                     ": cannot open (a list of id, name, file, mass_kg per object is required)");
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for 1e400
    throw InputError(path + ": invalid JSON: " + e.what());
  }
  if (!root.is_array()) throw InputError(path + ": expected a JSON array of objects");
  std::vector<RawObject> out;
  for (std::size_t i = 0; i < root.size(); ++i) {
    const auto& o = root[i];
    const std::string where = path + ": [" + std::to_string(i) + "]";
    for (const char* key : {"id", "name", "file"})
      if (!o.contains(key) || !o[key].is_string())
        throw InputError(where + ": field '" + key + "' must be a string");
    if (!o.contains("mass_kg") || !o["mass_kg"].is_number() || !(o["mass_kg"].get<double>() > 0))
      throw InputError(where + ": field 'mass_kg' must be a positive number");
    RawObject r;
    r.id = o["id"].get<std::string>();
    r.class_name = o["name"].get<std::string>();
    r.mesh_path = dir + "/" + o["file"].get<std::string>();
    r.mass = o["mass_kg"].get<double>();
    if (o.contains("mean_rgb") && o["mean_rgb"].is_array() && o["mean_rgb"].size() == 3)
      for (int k = 0; k < 3; ++k) r.color[k] = o["mean_rgb"][k].get<double>();
    r.source = o["file"].get<std::string>();
    if (o.contains("source") && o["source"].is_object() && o["source"].contains("repo"))
      r.source = o["source"]["repo"].get<std::string>() + "@" + o["source"].value("commit", "") +
                 ":" + o["source"].value("mesh", "");
    out.push_back(r);
  }
  return out;
}

PrepareReport prepare_objects(const std::vector<RawObject>& objects, const std::string& out_dir,
                              const MeshPreparationOptions& options,
                              const std::function<void(const std::string&)>& log) {
  std::filesystem::create_directories(out_dir);
  ObjectCatalog catalog;
  catalog.set_directory(out_dir);
  PrepareReport report;
  for (const auto& raw : objects) {
    try {
      const TriangleMesh mesh = read_raw_mesh(raw.mesh_path);
      PreparedMesh prepared = prepare_mesh(mesh, raw.id, options);
      const MassProperties mp = compute_mass_properties(prepared.render, raw.mass);
      Pose to_com = Pose::Identity();
      to_com.translation() = -mp.com;
      prepared.render = prepared.render.transformed(to_com);
      prepared.collision = prepared.collision.transformed(to_com);
      ObjectInfo info;
      info.id = raw.id;
      info.class_name = raw.class_name;
      info.mass = raw.mass;
      info.com = Eigen::Vector3d::Zero();
      info.inertia = mp.inertia;
      const Aabb box = prepared.render.bounds();
      info.bbox_min = box.min;
      info.bbox_max = box.max;
      info.color = raw.color;
      info.volume = mp.volume;
      info.graspable = info.extents().minCoeff() < 0.075;
      info.render_mesh = raw.id + ".render.ply";
      info.collision_mesh = raw.id + ".collision.ply";
      info.source = raw.source;
      write_ply(out_dir + "/" + info.render_mesh, prepared.render);
      write_ply(out_dir + "/" + info.collision_mesh, prepared.collision);
      catalog.add(info);
      report.prepared.push_back(raw.id);
      if (log) {
        std::ostringstream os;
        os << raw.id << ": render " << prepared.render.faces.size() << " faces, collision "
           << prepared.collision.faces.size() << " faces, volume " << mp.volume * 1e6 << " cm^3";
        for (const auto& r : prepared.repairs) os << "; " << r;
        log(os.str());
      }
    } catch (const std::exception& e) {  // CGAL failures too: skip, never write broken
      report.skipped.emplace_back(raw.id, e.what());
      if (log) log(raw.id + ": SKIPPED: " + e.what());
    }
  }
  catalog.save(out_dir + "/catalog.json");
  return report;
}

}  // namespace nbvgrasp::eval
