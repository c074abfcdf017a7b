#include <iomanip>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/eval/mesh_preparation.hpp"

namespace nbvgrasp::cli {
namespace {

struct ObjectsOptions {
  std::string from;
  std::string out;
  std::string catalog;
  int max_faces = 1500;
};

std::string catalog_path(const ObjectsOptions& o, const GlobalOptions& g) {
  return o.catalog.empty() ? g.data_dir + "/objects/catalog.json" : o.catalog;
}

void run_prepare(const ObjectsOptions& o, const GlobalOptions& g) {
  eval::MeshPreparationOptions options;
  options.max_collision_faces = o.max_faces;
  const auto raw = eval::read_raw_object_list(o.from);
  const auto report = eval::prepare_objects(raw, o.out, options, [&](const std::string& line) {
    if (!g.json) std::cerr << line << "\n";
  });
  nlohmann::json j;
  j["prepared"] = report.prepared;
  j["skipped"] = nlohmann::json::array();
  for (const auto& [id, why] : report.skipped)
    j["skipped"].push_back({{"id", id}, {"reason", why}});
  if (g.json)
    std::cout << j.dump() << "\n";
  else
    std::cout << "prepared " << report.prepared.size() << " objects into " << o.out
              << "/catalog.json, skipped " << report.skipped.size() << "\n";
  if (report.prepared.empty()) throw InputError(o.from + ": no object could be prepared");
}

void run_list(const ObjectsOptions& o, const GlobalOptions& g) {
  const ObjectCatalog catalog = ObjectCatalog::load(catalog_path(o, g));
  if (g.json) {
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& id : catalog.ids()) {
      const auto& info = catalog.get(id);
      const Eigen::Vector3d e = info.extents();
      arr.push_back({{"id", id},
                     {"class", info.class_name},
                     {"mass", info.mass},
                     {"extents", {e.x(), e.y(), e.z()}},
                     {"graspable", info.graspable}});
    }
    std::cout << arr.dump() << "\n";
    return;
  }
  std::cout << std::left << std::setw(26) << "id" << std::setw(22) << "class" << std::right
            << std::setw(8) << "mass kg" << std::setw(22) << "extents (cm)"
            << "  graspable\n";
  for (const auto& id : catalog.ids()) {
    const auto& info = catalog.get(id);
    const Eigen::Vector3d e = info.extents() * 100.0;
    std::ostringstream ext;
    ext << std::fixed << std::setprecision(1) << e.x() << " x " << e.y() << " x " << e.z();
    std::cout << std::left << std::setw(26) << id << std::setw(22) << info.class_name << std::right
              << std::setw(8) << std::fixed << std::setprecision(3) << info.mass << std::setw(22)
              << ext.str() << "  " << (info.graspable ? "yes" : "no") << "\n";
  }
}

void run_check(const ObjectsOptions& o, const GlobalOptions& g) {
  const ObjectCatalog catalog = ObjectCatalog::load(catalog_path(o, g));
  const auto results = check_catalog(catalog);
  std::size_t bad = 0;
  std::string first_bad;
  for (const auto& r : results) {
    if (!r.ok) {
      ++bad;
      if (first_bad.empty()) first_bad = r.file + ": " + r.problem;
    }
    if (!g.json)
      std::cout << (r.ok ? "ok    " : "FAIL  ") << r.id
                << (r.ok ? "" : "  " + r.file + ": " + r.problem) << "\n";
  }
  if (g.json) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& r : results)
      j.push_back({{"id", r.id}, {"ok", r.ok}, {"file", r.file}, {"problem", r.problem}});
    std::cout << j.dump() << "\n";
  } else {
    std::cout << results.size() - bad << " of " << results.size() << " objects pass\n";
  }
  if (results.empty()) throw InputError(catalog.path() + ": the catalog has no objects");
  if (bad > 0)
    throw InputError(std::to_string(bad) + " object(s) fail the check; first: " + first_bad);
}

}  // namespace

void register_objects_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<ObjectsOptions>();
  CLI::App* objects = app.add_subcommand("objects", "Prepare, list and check the object catalog");
  objects->require_subcommand(1);

  CLI::App* prepare = objects->add_subcommand(
      "prepare", "Build render and collision meshes and catalog.json from raw meshes");
  prepare->add_option("--from", opts->from, "Folder with raw meshes and objects.json")
      ->required()
      ->check(CLI::ExistingDirectory);
  prepare->add_option("--out", opts->out, "Output folder (e.g. data/objects)")->required();
  prepare->add_option("--max-faces", opts->max_faces, "Maximum faces of a collision mesh")
      ->capture_default_str()
      ->check(CLI::Range(100, 100000));
  prepare->callback([opts, &global] { run_prepare(*opts, global); });

  CLI::App* list = objects->add_subcommand("list", "Print the catalog");
  list->add_option("--catalog", opts->catalog,
                   "catalog.json (default: <data>/objects/catalog.json)");
  list->callback([opts, &global] { run_list(*opts, global); });

  CLI::App* check =
      objects->add_subcommand("check", "Verify every mesh and inertial of the catalog");
  check->add_option("--catalog", opts->catalog,
                    "catalog.json (default: <data>/objects/catalog.json)");
  check->callback([opts, &global] { run_check(*opts, global); });
}

}  // namespace nbvgrasp::cli
