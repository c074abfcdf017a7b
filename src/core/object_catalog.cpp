#include "nbvgrasp/core/object_catalog.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"

#ifndef NBVGRASP_SOURCE_DATA_DIR
#define NBVGRASP_SOURCE_DATA_DIR "data"
#endif

namespace nbvgrasp {

using nlohmann::json;

struct ObjectCatalog::MeshCache {
  std::mutex mutex;
  std::map<std::string, std::unique_ptr<TriangleMesh>> render;
  std::map<std::string, std::unique_ptr<TriangleMesh>> collision;
};

ObjectCatalog::ObjectCatalog() : cache_(std::make_unique<MeshCache>()) {}
ObjectCatalog::~ObjectCatalog() = default;
ObjectCatalog::ObjectCatalog(ObjectCatalog&&) noexcept = default;
ObjectCatalog& ObjectCatalog::operator=(ObjectCatalog&&) noexcept = default;

namespace {

std::string dirname_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

double number(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw InputError(where + ": missing field '" + key + "'");
  const auto& v = j.at(key);
  if (!v.is_number())
    throw InputError(where + ": field '" + std::string(key) + "' must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x))
    throw InputError(where + ": field '" + std::string(key) + "' is not finite");
  return x;
}

std::string text(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || !j.at(key).is_string())
    throw InputError(where + ": field '" + std::string(key) + "' must be a string");
  return j.at(key).get<std::string>();
}

Eigen::VectorXd numbers(const json& j, const char* key, std::size_t n, const std::string& where) {
  if (!j.contains(key) || !j.at(key).is_array() || j.at(key).size() != n)
    throw InputError(where + ": field '" + std::string(key) + "' must be a list of " +
                     std::to_string(n) + " numbers");
  Eigen::VectorXd out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& v = j.at(key)[i];
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw InputError(where + ": field '" + std::string(key) + "[" + std::to_string(i) +
                       "]' must be a finite number");
    out[static_cast<Eigen::Index>(i)] = v.get<double>();
  }
  return out;
}

json vec_json(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

ObjectCatalog ObjectCatalog::load(const std::string& catalog_path) {
  std::ifstream in(catalog_path);
  if (!in) throw InputError(catalog_path + ": cannot open object catalog");
  json root;
  try {
    root = json::parse(in);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number such as 1e400
    throw InputError(catalog_path + ": invalid JSON: " + e.what());
  }
  if (!root.is_object() || !root.contains("objects") || !root["objects"].is_array())
    throw InputError(catalog_path + ": expected an object with an 'objects' list");
  ObjectCatalog catalog;
  catalog.path_ = catalog_path;
  catalog.directory_ = dirname_of(catalog_path);
  std::size_t index = 0;
  for (const auto& o : root["objects"]) {
    const std::string where = catalog_path + ": objects[" + std::to_string(index++) + "]";
    if (!o.is_object()) throw InputError(where + ": expected an object");
    ObjectInfo info;
    info.id = text(o, "id", where);
    const std::string w = where + " (" + info.id + ")";
    info.class_name = text(o, "class", w);
    info.mass = number(o, "mass", w);
    if (!(info.mass > 0)) throw InputError(w + ": mass must be positive");
    info.com = numbers(o, "com", 3, w);
    const Eigen::VectorXd I = numbers(o, "inertia", 6, w);
    info.inertia << I[0], I[3], I[4], I[3], I[1], I[5], I[4], I[5], I[2];
    info.bbox_min = numbers(o, "bbox_min", 3, w);
    info.bbox_max = numbers(o, "bbox_max", 3, w);
    info.color = numbers(o, "color", 3, w);
    info.volume = number(o, "volume", w);
    if (!o.contains("graspable") || !o["graspable"].is_boolean())
      throw InputError(w + ": field 'graspable' must be true or false");
    info.graspable = o["graspable"].get<bool>();
    info.render_mesh = text(o, "render_mesh", w);
    info.collision_mesh = text(o, "collision_mesh", w);
    if (o.contains("source") && o["source"].is_string())
      info.source = o["source"].get<std::string>();
    if (catalog.objects_.count(info.id)) throw InputError(w + ": duplicate id");
    catalog.objects_[info.id] = info;
  }
  return catalog;
}

const ObjectInfo& ObjectCatalog::get(const std::string& id) const {
  const auto it = objects_.find(id);
  if (it == objects_.end()) {
    std::string known;
    for (const auto& [k, v] : objects_) known += (known.empty() ? "" : ", ") + k;
    throw NotFoundError("unknown object id '" + id + "'; the catalog has: " + known);
  }
  return it->second;
}

std::vector<std::string> ObjectCatalog::ids() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : objects_) out.push_back(k);
  return out;
}

void ObjectCatalog::add(const ObjectInfo& info) { objects_[info.id] = info; }

void ObjectCatalog::set_meshes(const std::string& id, TriangleMesh render, TriangleMesh collision) {
  get(id);
  std::lock_guard<std::mutex> lock(cache_->mutex);
  cache_->render[id] = std::make_unique<TriangleMesh>(std::move(render));
  cache_->collision[id] = std::make_unique<TriangleMesh>(std::move(collision));
}

const TriangleMesh& ObjectCatalog::render_mesh(const std::string& id) const {
  const ObjectInfo& info = get(id);
  std::lock_guard<std::mutex> lock(cache_->mutex);
  auto& slot = cache_->render[id];
  if (!slot) slot = std::make_unique<TriangleMesh>(read_mesh(directory_ + "/" + info.render_mesh));
  return *slot;
}

const TriangleMesh& ObjectCatalog::collision_mesh(const std::string& id) const {
  const ObjectInfo& info = get(id);
  std::lock_guard<std::mutex> lock(cache_->mutex);
  auto& slot = cache_->collision[id];
  if (!slot)
    slot = std::make_unique<TriangleMesh>(read_mesh(directory_ + "/" + info.collision_mesh));
  return *slot;
}

void ObjectCatalog::save(const std::string& catalog_path) const {
  json objects = json::array();
  for (const auto& [id, o] : objects_) {
    json j;
    j["id"] = o.id;
    j["class"] = o.class_name;
    j["mass"] = o.mass;
    j["com"] = vec_json(o.com);
    j["inertia"] = json::array({o.inertia(0, 0), o.inertia(1, 1), o.inertia(2, 2), o.inertia(0, 1),
                                o.inertia(0, 2), o.inertia(1, 2)});
    j["bbox_min"] = vec_json(o.bbox_min);
    j["bbox_max"] = vec_json(o.bbox_max);
    j["color"] = vec_json(o.color);
    j["volume"] = o.volume;
    j["graspable"] = o.graspable;
    j["render_mesh"] = o.render_mesh;
    j["collision_mesh"] = o.collision_mesh;
    j["source"] = o.source;
    objects.push_back(j);
  }
  json root;
  root["format"] = "nbvgrasp-catalog-1";
  root["frame"] = "object origin at the uniform-density centre of mass; axes of the source scan";
  root["inertia_order"] = "Ixx, Iyy, Izz, Ixy, Ixz, Iyz (tensor entries, about the COM)";
  root["objects"] = objects;
  std::ofstream out(catalog_path);
  if (!out) throw InputError(catalog_path + ": cannot open for writing");
  out << root.dump(1) << "\n";
}

std::vector<ObjectCheck> check_catalog(const ObjectCatalog& catalog) {
  std::vector<ObjectCheck> results;
  for (const auto& id : catalog.ids()) {
    const ObjectInfo& info = catalog.get(id);
    ObjectCheck check;
    check.id = id;
    auto fail = [&](const std::string& file, const std::string& problem) {
      if (!check.ok) return;
      check.ok = false;
      check.file = file;
      check.problem = problem;
    };
    for (const auto& [file, is_render] :
         {std::pair<std::string, bool>{info.render_mesh, true}, {info.collision_mesh, false}}) {
      const std::string path = catalog.directory() + "/" + file;
      try {
        const TriangleMesh& mesh = is_render ? catalog.render_mesh(id) : catalog.collision_mesh(id);
        const MeshTopology topo = analyze_topology(mesh);
        if (!topo.valid())
          fail(path, topo.describe());
        else if (!(mesh.signed_volume() > 0))
          fail(path, "volume is not positive");
      } catch (const Error& e) {
        fail(path, e.what());
      }
    }
    const Eigen::Matrix3d& I = info.inertia;
    if (!(info.mass > 0)) fail(catalog.path(), "mass is not positive");
    if (!I.allFinite() || (I - I.transpose()).cwiseAbs().maxCoeff() > 1e-12) {
      fail(catalog.path(), "inertia is not symmetric and finite");
    } else {
      const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I).eigenvalues();
      if (!(ev.minCoeff() > 0))
        fail(catalog.path(), "inertia is not positive definite");
      else if (ev[0] + ev[1] < ev[2] * (1 - 1e-9))
        fail(catalog.path(), "inertia violates the triangle inequality");
    }
    results.push_back(check);
  }
  return results;
}

std::string default_data_dir() {
  if (const char* env = std::getenv("NBVGRASP_DATA_DIR"); env && *env) return env;
  return NBVGRASP_SOURCE_DATA_DIR;
}

}  // namespace nbvgrasp
