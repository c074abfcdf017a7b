// `nbvgrasp grasp-model train|eval`: the learned grasp success probability (docs/GRASPING.md,
// "Learned grasp quality"). train fits grasp::GraspQualityModel on one or more grasp datasets;
// eval scores a dataset with the model and with the analytic quality and writes the comparison.

#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/experiment/grasp_model_report.hpp"
#include "nbvgrasp/grasp/grasp_dataset.hpp"
#include "nbvgrasp/grasp/grasp_quality_metrics.hpp"
#include "nbvgrasp/grasp/grasp_quality_model.hpp"

namespace nbvgrasp::cli {
namespace {

struct TrainCommandOptions {
  std::vector<std::string> data;
  std::string out;
  grasp::TrainOptions train;
  std::vector<std::string> drop_features;
};

struct EvalCommandOptions {
  std::string model;
  std::vector<std::string> data;
  std::string engine;
  std::string kind;
  std::string out;
};

void run_train(const TrainCommandOptions& o, const GlobalOptions& g) {
  const grasp::GraspDataset all =
      grasp::drop_features(grasp::load_grasp_datasets(o.data), o.drop_features);
  const grasp::GraspQualityModel model = grasp::train_grasp_quality_model(all, o.train, o.out);
  const grasp::GraspDataset used = grasp::filter_by_engine(all, o.train.engine);
  nlohmann::ordered_json j;
  j["model"] = o.out;
  j["rows"] = used.rows();
  j["positives"] = used.positives();
  j["features"] = model.feature_names().size();
  j["rounds"] = o.train.rounds;
  j["engine"] = o.train.engine.empty() ? nlohmann::ordered_json(nullptr)
                                       : nlohmann::ordered_json(o.train.engine);
  if (g.json) {
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "grasp-model train: wrote " << o.out << " (" << used.rows() << " rows, "
              << used.positives() << " successes, " << model.feature_names().size() << " features, "
              << o.train.rounds << " rounds)\n";
  }
}

void run_eval(const EvalCommandOptions& o, const GlobalOptions& g) {
  const grasp::GraspQualityModel model = grasp::GraspQualityModel::load(o.model);
  const grasp::GraspDataset all = grasp::filter_by_kind(
      grasp::filter_by_engine(grasp::load_grasp_datasets(o.data), o.engine), o.kind);
  // The model's columns of the data, in the model's order.
  const grasp::GraspDataset data = grasp::select_feature_columns(
      all, grasp::model_feature_columns(model, all.feature_names, o.data[0] + "/dataset.json"));
  if (data.rows() == 0)
    throw InputError(o.data[0] + ": no rows" +
                     (o.engine.empty() ? std::string() : " labelled by engine '" + o.engine + "'") +
                     (o.kind.empty() ? std::string() : " of scene kind '" + o.kind + "'"));
  const std::vector<double> predicted = model.predict_batch(data.features, data.rows());
  const std::vector<grasp::ScorerMetrics> scorers = {
      grasp::evaluate_scorer("model", predicted, data),
      grasp::evaluate_scorer("analytic", data.analytic_quality, data)};
  experiment::GraspModelReportInfo info;
  info.model_path = o.model;
  info.data_dirs = o.data;
  info.engine = o.engine;
  info.kind = o.kind;
  experiment::write_grasp_model_report(scorers, info, o.out);
  experiment::write_grasp_predictions(data, predicted, o.out + "/predictions.csv");
  if (g.json) {
    std::cout << nlohmann::json::parse(experiment::grasp_model_metrics_json(scorers, info)).dump()
              << "\n";
  } else {
    std::cout << experiment::grasp_model_summary_markdown(scorers, info)
              << "\ngrasp-model eval: wrote " << o.out << "/{metrics.json,summary.md,"
              << "reliability.png,predictions.csv}\n";
  }
}

}  // namespace

void register_grasp_model_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* cmd =
      app.add_subcommand("grasp-model",
                         "Learned grasp success probability (XGBoost): train on grasp datasets, "
                         "evaluate against the analytic quality");
  cmd->require_subcommand(1);

  auto t = std::make_shared<TrainCommandOptions>();
  CLI::App* train = cmd->add_subcommand("train", "Train the model on grasp datasets");
  train
      ->add_option("--data", t->data,
                   "Grasp dataset directory (dataset.json + *.jsonl; repeatable)")
      ->required();
  train->add_option("--out", t->out, "Model file to write (XGBoost JSON)")->required();
  train->add_option("--engine", t->train.engine, "Train only on rows labelled by this engine");
  train->add_option("--seed", t->train.seed, "Random seed (row and feature subsampling)")
      ->capture_default_str();
  train->add_option("--rounds", t->train.rounds, "Boosting rounds (trees)")->capture_default_str();
  train->add_option("--max-depth", t->train.max_depth, "Maximum tree depth")->capture_default_str();
  train->add_option("--eta", t->train.eta, "Learning rate")->capture_default_str();
  train->add_option("--drop-feature", t->drop_features,
                    "Train without this feature (repeatable; an ablation, or an older build's "
                    "model from data with more features)");
  train->callback([t, &global] { run_train(*t, global); });

  auto e = std::make_shared<EvalCommandOptions>();
  CLI::App* eval = cmd->add_subcommand(
      "eval",
      "Score a grasp dataset with the model and the analytic quality; write metrics.json, "
      "summary.md, reliability.png, predictions.csv");
  eval->add_option("--model", e->model, "Model file written by `grasp-model train`")->required();
  eval->add_option("--data", e->data, "Grasp dataset directory (repeatable)")->required();
  eval->add_option("--engine", e->engine, "Evaluate only rows labelled by this engine");
  eval->add_option("--kind", e->kind, "Evaluate only rows of this scene kind (packed, pile)");
  eval->add_option("--out", e->out, "Report directory")->required();
  eval->callback([e, &global] { run_eval(*e, global); });
}

}  // namespace nbvgrasp::cli
