// `nbvgrasp grasp-data generate`: physics-labelled grasps on our own scenes and maps (VGN's
// self-supervised protocol), the training data of the learned grasp quality; `nbvgrasp grasp-data
// agreement`: two engines' labels of the same grasps compared; `nbvgrasp grasp-data featurize`: a
// dataset's features recomputed by this build. docs/GRASPING.md.

#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/experiment/grasp_data.hpp"
#include "nbvgrasp/grasp/grasp_dataset.hpp"
#include "nbvgrasp/grasp/label_agreement.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "text_output.hpp"

namespace nbvgrasp::cli {
namespace {

struct GraspDataCommandOptions {
  std::string spec;
  std::string out;
  std::string backend = "ode";
  int jobs = 1;
  std::string shard = "1/1";
  int limit = -1;
};

void run_grasp_data(const GraspDataCommandOptions& o, const GlobalOptions& g) {
  backends::register_builtin_backends();
  const experiment::GraspDataSpec spec = experiment::load_grasp_data_spec(o.spec, g.data_dir);
  const ObjectCatalog catalog = ObjectCatalog::load(g.data_dir + "/objects/catalog.json");
  const robot::PandaModel robot(robot::load_robot_description(g.data_dir + "/robots/panda.yaml"));
  experiment::GraspDataOptions opts;
  opts.out_dir = o.out;
  opts.backend = o.backend;
  opts.jobs = o.jobs;
  opts.shard = experiment::parse_shard(o.shard);
  if (o.limit >= 0) opts.limit = static_cast<std::size_t>(o.limit);
  if (!g.json)
    opts.on_progress = [](std::size_t done, std::size_t total, std::size_t labels) {
      std::cerr << "\rgrasp-data: " << done << "/" << total << " scenes, " << labels << " labels"
                << std::flush;
    };
  const experiment::GraspDataSummary s =
      experiment::generate_grasp_data(spec, catalog, robot, opts);
  if (!g.json) std::cerr << "\n";
  const double per_core = s.label_cpu_s > 0 ? s.labels / s.label_cpu_s : 0.0;
  if (g.json) {
    std::cout << "{\"output\": \"" << s.output << "\", \"scenes\": " << s.scenes_done
              << ", \"skipped\": " << s.scenes_skipped << ", \"labels\": " << s.labels
              << ", \"positives\": " << s.positives << ", \"wall_s\": " << s.wall_s
              << ", \"labels_per_execution_second\": " << per_core << "}\n";
  } else {
    std::cout << s.output << ": " << s.labels << " labels (" << s.positives << " positive) from "
              << s.scenes_done << " scenes (" << s.scenes_skipped << " already done) in "
              << s.wall_s << " s wall; " << (s.wall_s > 0 ? s.labels / s.wall_s : 0.0)
              << " labels/s overall, " << per_core << " labels per second of execution\n";
  }
}

struct AgreementCommandOptions {
  std::vector<std::string> data;
  std::vector<std::string> engines{"ode", "simbody"};
  std::string out;
  std::size_t min_object_pairs = 20;
};

void run_agreement(const AgreementCommandOptions& o, const GlobalOptions& g) {
  if (o.engines.size() != 2)
    throw InputError("grasp-data agreement: --engines takes two engine names, got " +
                     std::to_string(o.engines.size()));
  const grasp::GraspDataset data = grasp::load_grasp_datasets(o.data);
  const grasp::LabelAgreement a = grasp::compare_engine_labels(data, o.engines[0], o.engines[1]);
  const std::string md = grasp::label_agreement_markdown(a, o.min_object_pairs);
  const std::string json = grasp::label_agreement_json(a) + "\n";
  if (!o.out.empty()) {
    std::filesystem::create_directories(o.out);
    write_text(o.out + "/agreement.md", md);
    write_text(o.out + "/agreement.json", json);
  }
  std::cout << (g.json ? json : md);
}

struct FeaturizeCommandOptions {
  std::string spec;
  std::string in;
  std::string out;
};

void run_featurize(const FeaturizeCommandOptions& o, const GlobalOptions& g) {
  const experiment::GraspDataSpec spec = experiment::load_grasp_data_spec(o.spec, g.data_dir);
  const ObjectCatalog catalog = ObjectCatalog::load(g.data_dir + "/objects/catalog.json");
  const experiment::GraspFeaturizeSummary s =
      experiment::featurize_grasp_data(spec, catalog, o.in, o.out);
  if (g.json) {
    nlohmann::json j = {
        {"outputs", s.outputs}, {"scenes", s.scenes}, {"labels", s.labels}, {"wall_s", s.wall_s}};
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "grasp-data featurize: " << s.labels << " labels of " << s.scenes
              << " scenes written to " << o.out << " in " << s.wall_s << " s\n";
  }
}

}  // namespace

void register_grasp_data_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* top = app.add_subcommand("grasp-data", "Physics-labelled grasp data (learned quality)");
  top->require_subcommand(1);
  auto opts = std::make_shared<GraspDataCommandOptions>();
  CLI::App* cmd = top->add_subcommand(
      "generate",
      "Generate scenes, fuse random views, execute detector candidates from the pregrasp in "
      "physics; one JSON line per grasp (resumable, shardable)");
  cmd->add_option("--spec", opts->spec, "Grasp-data spec (YAML; benchmarks/grasp_data_*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", opts->out, "Output directory")->required();
  cmd->add_option("--backend", opts->backend, "Engine that executes the grasps")
      ->capture_default_str();
  cmd->add_option("--jobs", opts->jobs, "Worker processes")->capture_default_str();
  cmd->add_option("--shard", opts->shard, "k/N: label scenes i with i % N == k - 1")
      ->capture_default_str();
  cmd->add_option("--limit", opts->limit, "Label at most this many pending scenes");
  cmd->callback([opts, &global] { run_grasp_data(*opts, global); });

  auto feat = std::make_shared<FeaturizeCommandOptions>();
  CLI::App* fe = top->add_subcommand(
      "featurize",
      "Recompute a dataset's features with this build (new features added to old labels; no "
      "grasp executed again); writes a new dataset directory");
  fe->add_option("--spec", feat->spec, "The grasp-data spec the dataset was generated from")
      ->required()
      ->check(CLI::ExistingFile);
  fe->add_option("--in", feat->in, "Dataset directory (dataset.json, scenes/, *.jsonl)")
      ->required()
      ->check(CLI::ExistingDirectory);
  fe->add_option("--out", feat->out, "New dataset directory")->required();
  fe->callback([feat, &global] { run_featurize(*feat, global); });

  auto agree = std::make_shared<AgreementCommandOptions>();
  CLI::App* ag = top->add_subcommand(
      "agreement",
      "Pair two engines' labels of the same grasps (scene, candidate): confusion matrix, Cohen's "
      "kappa, per outcome type and object (docs/ENGINES.md)");
  ag->add_option("--data", agree->data, "Dataset directories holding both engines' label files")
      ->required()
      ->check(CLI::ExistingDirectory);
  ag->add_option("--engines", agree->engines, "Engine A and engine B")
      ->expected(2)
      ->capture_default_str();
  ag->add_option("--min-object-pairs", agree->min_object_pairs,
                 "Give an object's kappa from this many pairs on")
      ->capture_default_str();
  ag->add_option("--out", agree->out, "Also write agreement.md and agreement.json here");
  ag->callback([agree, &global] { run_agreement(*agree, global); });
}

}  // namespace nbvgrasp::cli
