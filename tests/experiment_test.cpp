// Experiment runner (spec expansion, resumable sharded parallel runs) and report (tables, plots).
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_runner.hpp"
#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/experiment/experiment.hpp"
#include "nbvgrasp/loop/trial.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/records/report.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::experiment {
namespace {

using namespace ::nbvgrasp::sim;
using namespace ::nbvgrasp::loop;
using namespace ::nbvgrasp::records;

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string kData = NBVGRASP_TEST_DATA_DIR;

fs::path scratch_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("nbvgrasp_experiment_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

const ObjectCatalog& catalog() {
  static const ObjectCatalog c = ObjectCatalog::load(kData + "/objects/catalog.json");
  return c;
}

const robot::PandaModel& panda() {
  static const robot::PandaModel m(robot::load_robot_description(kData + "/robots/panda.yaml"));
  return m;
}

ExperimentSpec parse(const std::string& yaml) {
  backends::register_builtin_backends();
  return parse_experiment_spec(yaml, "spec.yaml", kData, kData);
}

// ---- spec expansion ----

const char* kSweepSpec = R"(
experiment: sweep_test
backend: ode
policies: [initial, random]
scenes:
  files: [scenes/simple_three.json, scenes/occluded_soup_can.json]
trial_seeds: [3, 4]
sweeps:
  planner.alpha: [0, 0.5]
  grasp.stability_window: [1, 5]
)";

TEST(ExperimentSpec, ExpansionOrderIsPolicySweepsSceneSeed) {
  const ExpandedExperiment ex = expand_experiment(parse(kSweepSpec), catalog());
  ASSERT_EQ(ex.trials.size(), 2u * 2u * 2u * 2u * 2u);
  std::vector<std::string> expected;
  for (const std::string p : {"initial", "random"})
    for (const std::string a : {"0", "0.5"})
      for (const std::string t : {"1", "5"})
        for (const std::string s : {"simple_three", "occluded_soup_can"})
          for (const std::string seed : {"3", "4"})
            expected.push_back("policy=" + p + "|planner.alpha=" + a +
                               "|grasp.stability_window=" + t + "|scene=" + s + "|seed=" + seed);
  for (std::size_t i = 0; i < ex.trials.size(); ++i) {
    EXPECT_EQ(ex.trials[i].key, expected[i]);
    EXPECT_EQ(ex.trials[i].index, i);
  }
}

TEST(ExperimentSpec, TrialConfigsCarryPolicyBackendAndSweepValues) {
  const ExpandedExperiment ex = expand_experiment(parse(kSweepSpec), catalog());
  for (const TrialSpec& t : ex.trials) {
    EXPECT_EQ(t.config.planner.policy, t.policy);
    EXPECT_EQ(t.config.physics.backend, "ode");
    ASSERT_EQ(t.sweep.size(), 2u);
    EXPECT_DOUBLE_EQ(t.config.planner.alpha, std::stod(t.sweep[0].second));
    EXPECT_EQ(t.config.grasp.stability_window, std::stoi(t.sweep[1].second));
  }
}

TEST(ExperimentSpec, ExpansionIsDeterministic) {
  const ExpandedExperiment a = expand_experiment(parse(kSweepSpec), catalog());
  const ExpandedExperiment b = expand_experiment(parse(kSweepSpec), catalog());
  ASSERT_EQ(a.trials.size(), b.trials.size());
  for (std::size_t i = 0; i < a.trials.size(); ++i) {
    EXPECT_EQ(a.trials[i].key, b.trials[i].key);
    EXPECT_EQ(to_yaml(a.trials[i].config), to_yaml(b.trials[i].config));
    EXPECT_EQ(a.trials[i].seed, b.trials[i].seed);
  }
}

TEST(ExperimentSpec, SeparateSweepsVaryOneKeyAndKeepTheBaseTrialOnce) {
  const ExpandedExperiment ex = expand_experiment(parse(R"(
experiment: table3
policies: [semantic]
overrides: {planner.alpha: 0.5, grasp.stability_window: 5}
scenes: {files: [scenes/occluded_soup_can.json]}
trial_seeds: [1]
sweep_mode: separate
sweeps:
  planner.alpha: [0, 0.5, 1.0]
  grasp.stability_window: [1, 5]
)"),
                                                  catalog());
  std::vector<std::string> keys;
  for (const auto& t : ex.trials) keys.push_back(t.key);
  const std::string tail = "|scene=occluded_soup_can|seed=1";
  EXPECT_EQ(keys, (std::vector<std::string>{
                      "policy=semantic|planner.alpha=0|grasp.stability_window=5" + tail,
                      "policy=semantic|planner.alpha=0.5|grasp.stability_window=5" + tail,
                      "policy=semantic|planner.alpha=1|grasp.stability_window=5" + tail,
                      "policy=semantic|planner.alpha=0.5|grasp.stability_window=1" + tail,
                  }));
}

TEST(ExperimentSpec, KeyValuesDoNotDependOnHowTheSpecWritesThem) {
  const auto key_of = [](const std::string& value) {
    return expand_experiment(parse("experiment: k\npolicies: [semantic]\nscenes: {files: "
                                   "[scenes/simple_three.json]}\n"
                                   "trial_seeds: [0]\nsweeps: {planner.alpha: [" +
                                   value + "]}\n"),
                             catalog())
        .trials.at(0)
        .key;
  };
  EXPECT_EQ(key_of("0.50"), key_of("0.5"));
  EXPECT_EQ(key_of("5e-1"), key_of("0.5"));
  EXPECT_NE(key_of("0.5").find("planner.alpha=0.5|"), std::string::npos) << key_of("0.5");
}

TEST(ExperimentSpec, TrialSeedsDefaultToTheSceneSeed) {
  const ExpandedExperiment ex = expand_experiment(
      parse("experiment: s\npolicies: [top]\nscenes: {files: [scenes/simple_three.json]}\n"),
      catalog());
  ASSERT_EQ(ex.trials.size(), 1u);
  EXPECT_EQ(ex.trials[0].seed, ex.loaded_scenes[0].seed);
  EXPECT_EQ(ex.trials[0].key,
            "policy=top|scene=simple_three|seed=" + std::to_string(ex.loaded_scenes[0].seed));
}

TEST(ExperimentSpec, SeedRangesAreInclusive) {
  const ExperimentSpec spec = parse(
      "experiment: s\npolicies: [top]\nscenes: {files: [scenes/simple_three.json]}\ntrial_seeds: "
      "{from: 5, to: 8}\n");
  EXPECT_EQ(spec.trial_seeds, (std::vector<std::uint64_t>{5, 6, 7, 8}));
}

TEST(ExperimentSpec, BadSpecsFailNamingTheField) {
  const std::string ok_scenes = "scenes: {files: [scenes/simple_three.json]}\n";
  struct Case {
    std::string yaml;
    std::vector<std::string> expected;  // substrings of the message
  };
  const std::vector<Case> cases = {
      {"experiment: x\npolices: [top]\n" + ok_scenes, {"spec.yaml", "unknown key 'polices'"}},
      {"experiment: x\npolicies: [top]\n" + ok_scenes + "sweeps: {planner.alpah: [0]}\n",
       {"sweeps.planner.alpah", "unknown config key"}},
      {"experiment: x\npolicies: [top]\n" + ok_scenes + "sweeps: {planner.alpha: [0.5, 1.5]}\n",
       {"sweeps.planner.alpha[1]", "1.5"}},
      {"experiment: x\npolicies: [top]\n" + ok_scenes + "overrides: {planner.max_views: 0}\n",
       {"overrides.planner.max_views"}},
      {"experiment: x\npolicies: [semantik]\n" + ok_scenes,
       {"policies[0]", "unknown policy 'semantik'"}},
      {"experiment: x\nbackend: bullet\npolicies: [top]\n" + ok_scenes,
       {"backend", "unknown backend 'bullet'"}},
      {"experiment: x\npolicies: []\n" + ok_scenes, {"policies", "non-empty"}},
      {"experiment: x\npolicies: [top]\n", {"scenes", "missing"}},
      {"experiment: x\npolicies: [top]\nscenes: {files: [scenes/nope.json]}\n",
       {"scenes.files[0]", "nope.json"}},
      {"experiment: x\npolicies: [top]\n" + ok_scenes + "trial_seeds: {from: 4, to: 2}\n",
       {"trial_seeds", "below"}},
      {"experiment: x\npolicies: [top]\n" + ok_scenes + "trial_seeds: [1, -2]\n",
       {"trial_seeds[1]", "-2"}},
      {"experiment: x\npolicies: [top]\n" + ok_scenes + "sweeps: {planner.policy: [top]}\n",
       {"sweeps.planner.policy", "policies"}},
      {"experiment: x\npolicies: [top]\n" + ok_scenes + "sweep_mode: zip\n", {"sweep_mode", "zip"}},
      {"experiment: x\npolicies: [top]\nscenes: {generate: {kind: heap, seeds: [1]}}\n",
       {"scenes.generate.kind", "heap"}},
      {"experiment: a/b\npolicies: [top]\n" + ok_scenes, {"experiment", "a/b"}},
      {"experiment: x\npolicies: [top, top]\n" + ok_scenes, {"policies[1]", "twice"}},
      {"experiment: x\npolicies: [top\n", {"spec.yaml", "invalid YAML"}},
  };
  for (const Case& c : cases) {
    try {
      expand_experiment(parse(c.yaml), catalog());
      ADD_FAILURE() << "no error for:\n" << c.yaml;
    } catch (const InputError& e) {
      for (const auto& s : c.expected)
        EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << e.what();
    }
  }
}

TEST(ExperimentSpec, ShardParsingAndMembership) {
  const Shard s = parse_shard("2/3");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 3);
  EXPECT_TRUE(s.contains(1));
  EXPECT_TRUE(s.contains(4));
  EXPECT_FALSE(s.contains(0));
  EXPECT_FALSE(s.contains(2));
  for (const char* bad : {"0/2", "3/2", "a/b", "2", "1/0", "-1/2", "/2", "1/"})
    EXPECT_THROW(parse_shard(bad), InputError) << bad;
  EXPECT_EQ(fs::path(experiment_output_path("r", "e", parse_shard("1/1"))).filename(), "e.jsonl");
  EXPECT_EQ(fs::path(experiment_output_path("r", "e", parse_shard("2/3"))).filename(),
            "e.shard-2-of-3.jsonl");
}

// ---- runs ----

// The tiny experiment every run test uses: 3 policies x 2 shipped scenes, one seed, short trials.
std::string tiny_spec_text() {
  return "experiment: tiny\n"
         "base_config: " +
         kData +
         "/configs/paper.yaml\n"
         "backend: ode\n"
         "overrides:\n"
         "  planner.max_views: 6\n"
         "  planner.num_candidates: 16\n"
         "  execution.hold_time: 0.2\n"
         // The runner tests need trials of a known, not too short length (the kill test lands
         // its kills inside trials); the analytic detector rarely finds a grasp on these scenes,
         // so the random policy's trials run to the view budget.
         "  grasp.detector: antipodal\n"
         "policies: [initial, top, random]\n"
         "scenes:\n"
         "  files: [" +
         kData + "/scenes/simple_three.json, " + kData +
         "/scenes/occluded_soup_can.json]\n"
         "trial_seeds: [7]\n";
}

fs::path tiny_spec_file(const fs::path& dir) {
  const fs::path p = dir / "tiny.yaml";
  write_file(p, tiny_spec_text());
  return p;
}

ExperimentSpec tiny_spec() { return parse(tiny_spec_text()); }

// A record without its wall-clock "timing" object: what must be identical between runs.
std::string without_timing(const std::string& line) {
  json j = json::parse(line);
  j.erase("timing");
  return j.dump();
}

// key -> record without timing, over the given files; fails the test on a duplicated key.
std::map<std::string, std::string> records_by_key(const std::vector<fs::path>& files) {
  std::map<std::string, std::string> out;
  for (const auto& f : files) {
    const ResultsFile rf = read_results_file(f.string());
    EXPECT_FALSE(rf.torn_tail) << f;
    for (const auto& line : rf.lines) {
      const std::string key = json::parse(line).at("key").get<std::string>();
      EXPECT_TRUE(out.emplace(key, without_timing(line)).second)
          << "duplicate key " << key << " in " << f;
    }
  }
  return out;
}

ExperimentSummary run(const fs::path& out, int jobs = 1, const std::string& shard = "1/1",
                      std::optional<std::size_t> limit = std::nullopt) {
  ExperimentOptions o;
  o.out_dir = out.string();
  o.jobs = jobs;
  o.shard = parse_shard(shard);
  o.limit = limit;
  return run_experiment(tiny_spec(), catalog(), panda(), o);
}

// The serial reference run, once per build: ctest runs each test in its own process, so the file is
// cached next to the test binary, keyed by the binary's build time (a rebuild never reuses it).
fs::path reference_file() {
  const auto stamp = fs::last_write_time("/proc/self/exe").time_since_epoch().count();
  const fs::path cache = fs::path(NBVGRASP_EXPERIMENT_TEST_CACHE) / std::to_string(stamp);
  const fs::path file = cache / "tiny.jsonl";
  if (fs::exists(file)) return file;
  const fs::path dir = scratch_dir("reference");
  const ExperimentSummary s = run(dir);
  EXPECT_EQ(s.run, 6u);
  EXPECT_EQ(s.errors, 0u);
  fs::create_directories(cache);
  const fs::path tmp = cache / ("tiny.jsonl.tmp" + std::to_string(::getpid()));
  fs::copy_file(dir / "tiny.jsonl", tmp, fs::copy_options::overwrite_existing);
  fs::rename(tmp, file);
  return file;
}

const std::map<std::string, std::string>& reference() {
  static const std::map<std::string, std::string> r = records_by_key({reference_file()});
  return r;
}

TEST(ExperimentRun, SerialRunWritesOneRecordPerTrialWithTheKeyInFront) {
  const ResultsFile rf = read_results_file(reference_file().string());
  const ExpandedExperiment ex = expand_experiment(tiny_spec(), catalog());
  ASSERT_EQ(rf.lines.size(), ex.trials.size());
  std::set<std::string> keys;
  for (std::size_t i = 0; i < rf.lines.size(); ++i) {
    const nlohmann::ordered_json j = nlohmann::ordered_json::parse(rf.lines[i]);
    auto it = j.begin();
    EXPECT_EQ(it.key(), "experiment");
    EXPECT_EQ(it.value(), "tiny");
    EXPECT_EQ((++it).key(), "key");
    EXPECT_EQ((++it).key(), "sweep");
    EXPECT_EQ(j["key"], ex.trials[i].key);  // serial: file order = expansion order
    EXPECT_EQ(j["policy"], ex.trials[i].policy);
    EXPECT_EQ(j["seed"], 7);
    const std::string outcome = j["outcome"];
    EXPECT_TRUE(outcome == "success" || outcome == "abort" || outcome == "grasp-failure" ||
                outcome == "physics-error")
        << outcome << ": " << j["message"];
    EXPECT_TRUE(j["timing"].contains("search_time"));
    keys.insert(j["key"].get<std::string>());
  }
  EXPECT_EQ(keys.size(), ex.trials.size());
}

TEST(ExperimentRun, RerunOfAFinishedExperimentRunsNothing) {
  const fs::path dir = scratch_dir("rerun");
  fs::copy_file(reference_file(), dir / "tiny.jsonl");
  const std::string before = read_file(dir / "tiny.jsonl");
  const ExperimentSummary s = run(dir);
  EXPECT_EQ(s.run, 0u);
  EXPECT_EQ(s.skipped, 6u);
  EXPECT_EQ(s.remaining, 0u);
  EXPECT_EQ(read_file(dir / "tiny.jsonl"), before);
}

TEST(ExperimentRun, LimitRunsAtMostThatManyPendingTrials) {
  const fs::path dir = scratch_dir("limit");
  const ResultsFile rf = read_results_file(reference_file().string());
  std::string kept;
  for (std::size_t i = 0; i + 2 < rf.lines.size(); ++i) kept += rf.lines[i] + "\n";
  write_file(dir / "tiny.jsonl", kept);
  const ExperimentSummary s = run(dir, 1, "1/1", 1);
  EXPECT_EQ(s.run, 1u);
  EXPECT_EQ(s.remaining, 1u);
  const auto got = records_by_key({dir / "tiny.jsonl"});
  EXPECT_EQ(got.size(), 5u);
  for (const auto& [key, rec] : got) EXPECT_EQ(rec, reference().at(key)) << key;
}

TEST(ExperimentRun, TornLastLineIsTruncatedAndItsTrialRerun) {
  const fs::path dir = scratch_dir("torn");
  const std::string full = read_file(reference_file());
  const std::size_t last_start = full.rfind('\n', full.size() - 2) + 1;
  // Cut the last record in the middle: the state a kill during the write leaves.
  write_file(dir / "tiny.jsonl", full.substr(0, last_start + (full.size() - last_start) / 2));
  const ExperimentSummary s = run(dir);
  EXPECT_TRUE(s.repaired);
  EXPECT_EQ(s.run, 1u);
  EXPECT_EQ(records_by_key({dir / "tiny.jsonl"}), reference());
}

TEST(ExperimentRun, LastRecordWithoutNewlineIsRerunNotDuplicated) {
  const fs::path dir = scratch_dir("newline");
  const std::string full = read_file(reference_file());
  write_file(dir / "tiny.jsonl", full.substr(0, full.size() - 1));
  const ExperimentSummary s = run(dir);
  EXPECT_TRUE(s.repaired);
  EXPECT_EQ(s.run, 1u);
  EXPECT_EQ(records_by_key({dir / "tiny.jsonl"}), reference());
}

TEST(ExperimentRun, CorruptLineBeforeTheLastFailsBeforeAnyTrial) {
  const fs::path dir = scratch_dir("corrupt");
  const ResultsFile rf = read_results_file(reference_file().string());
  const std::string text = rf.lines[0] + "\n{\"key\": broken\n" + rf.lines[1] + "\n";
  write_file(dir / "tiny.jsonl", text);
  try {
    run(dir);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tiny.jsonl:2"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_file(dir / "tiny.jsonl"), text);
}

TEST(ExperimentRun, TwoJobsGiveTheSameRecordsAsSerial) {
  const fs::path dir = scratch_dir("jobs2");
  const ExperimentSummary s = run(dir, 2);
  EXPECT_EQ(s.run, 6u);
  EXPECT_EQ(records_by_key({dir / "tiny.jsonl"}), reference());
}

// --jobs runs trials in worker processes: the trials of a two-job run run in two processes other
// than the caller (each writes its pid from the settle hook).
TEST(ExperimentRun, TwoJobsRunTheTrialsInTwoWorkerProcesses) {
  const fs::path dir = scratch_dir("jobs2_pids");
  ExperimentOptions o;
  o.out_dir = (dir / "out").string();
  o.jobs = 2;
  o.after_settle = [dir](const std::string&, PhysicsBackend&) {
    std::ofstream(dir / ("pid-" + std::to_string(::getpid())));
  };
  ASSERT_EQ(run_experiment(tiny_spec(), catalog(), panda(), o).run, 6u);
  std::set<std::string> pids;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind("pid-", 0) == 0)
      pids.insert(e.path().filename().string());
  EXPECT_EQ(pids.size(), 2u);
  EXPECT_FALSE(pids.count("pid-" + std::to_string(::getpid())));
  EXPECT_EQ(records_by_key({dir / "out" / "tiny.jsonl"}), reference());
}

// A worker process that dies in a trial (here: killed from inside it) leaves an "error" record for
// that trial saying so; the other workers' trials are recorded as usual and the run goes on.
TEST(ExperimentRun, WorkerThatDiesLeavesAnErrorRecordAndTheRunGoesOn) {
  const ExpandedExperiment ex = expand_experiment(tiny_spec(), catalog());
  const std::string doomed = ex.trials[1].key;
  const fs::path dir = scratch_dir("jobs2_crash");
  ExperimentOptions o;
  o.out_dir = dir.string();
  o.jobs = 2;
  o.after_settle = [doomed](const std::string& key, PhysicsBackend&) {
    if (key == doomed) ::raise(SIGKILL);
  };
  const ExperimentSummary s = run_experiment(tiny_spec(), catalog(), panda(), o);
  EXPECT_EQ(s.run, 6u);
  EXPECT_EQ(s.errors, 1u);
  const auto records = records_by_key({dir / "tiny.jsonl"});
  ASSERT_EQ(records.size(), 6u);
  const json j = json::parse(records.at(doomed));
  EXPECT_EQ(j.at("outcome"), "error");
  EXPECT_NE(j.at("message").get<std::string>().find("killed by signal 9"), std::string::npos)
      << j.at("message");
  for (const auto& [key, record] : records) {
    if (key != doomed) {
      EXPECT_EQ(record, reference().at(key)) << key;
    }
  }
}

// The same on the second engine (Simbody keeps per-instance state and must not share any between
// the workers): two Simbody trials, serial and on two jobs, give the same records.
TEST(ExperimentRun, TwoJobsGiveTheSameRecordsAsSerialOnSimbody) {
  const ExperimentSpec spec = parse(
      "experiment: tiny_simbody\n"
      "base_config: " +
      kData +
      "/configs/paper.yaml\n"
      "backend: simbody\n"
      "overrides:\n"
      "  planner.max_views: 1\n"
      "  planner.num_candidates: 16\n"
      "  execution.hold_time: 0.2\n"
      "policies: [initial]\n"
      "scenes:\n"
      "  files: [" +
      kData +
      "/scenes/simple_three.json]\n"
      "trial_seeds: [7, 8]\n");
  std::map<std::string, std::string> by_jobs[2];
  for (int jobs = 1; jobs <= 2; ++jobs) {
    const fs::path dir = scratch_dir("simbody_jobs" + std::to_string(jobs));
    ExperimentOptions o;
    o.out_dir = dir.string();
    o.jobs = jobs;
    const ExperimentSummary s = run_experiment(spec, catalog(), panda(), o);
    EXPECT_EQ(s.run, 2u);
    EXPECT_EQ(s.errors, 0u);
    by_jobs[jobs - 1] = records_by_key({dir / "tiny_simbody.jsonl"});
  }
  ASSERT_EQ(by_jobs[0].size(), 2u);
  for (const auto& [key, record] : by_jobs[0])
    EXPECT_NE(record.find("\"backend\":\"simbody\""), std::string::npos) << key;
  EXPECT_EQ(by_jobs[0], by_jobs[1]);
}

// A blow-up (an absurd force) in one trial and a NaN state in another: both end as physics-error
// with what happened in the record, and the experiment goes on; the other trials are exactly the
// reference ones.
TEST(ExperimentRun, InjectedPhysicsFaultsEndTheirTrialsAndTheRunGoesOn) {
  const ExpandedExperiment ex = expand_experiment(tiny_spec(), catalog());
  ASSERT_GE(ex.trials.size(), 3u);
  // The force needs a trial that steps the engine after the settle: `top` moves the arm (an
  // `initial` trial that finds no grasp ends without another step).
  const std::string nan_key = ex.trials[0].key;
  std::string force_key;
  for (const auto& t : ex.trials)
    if (t.policy == "top" && force_key.empty()) force_key = t.key;
  ASSERT_FALSE(force_key.empty());
  const fs::path dir = scratch_dir("faults");
  ExperimentOptions o;
  o.out_dir = dir.string();
  o.after_settle = [&](const std::string& key, PhysicsBackend& b) {
    if (key == nan_key) b.inject_nan_velocity(0);
    if (key == force_key)
      b.apply_object_wrench(0, Eigen::Vector3d(0, 0, 1e9), Eigen::Vector3d::Zero());
  };
  const ExperimentSummary s = run_experiment(tiny_spec(), catalog(), panda(), o);
  EXPECT_EQ(s.run, ex.trials.size());
  const auto records = records_by_key({dir / "tiny.jsonl"});
  ASSERT_EQ(records.size(), ex.trials.size());
  for (const std::string& key : {nan_key, force_key}) {
    const json j = json::parse(records.at(key));
    EXPECT_EQ(j.at("outcome"), "physics-error") << key;
    EXPECT_FALSE(j.at("message").get<std::string>().empty()) << key;
  }
  for (const auto& [key, record] : records) {
    if (key != nan_key && key != force_key) {
      EXPECT_EQ(record, reference().at(key)) << key;
    }
  }
}

TEST(ExperimentRun, TwoShardsMergedEqualTheFullRun) {
  const fs::path dir = scratch_dir("shards");
  const ExperimentSummary a = run(dir, 2, "1/2");
  const ExperimentSummary b = run(dir, 1, "2/2");
  EXPECT_EQ(a.run + b.run, 6u);
  EXPECT_EQ(a.skipped + b.skipped, 0u);
  const fs::path fa = dir / "tiny.shard-1-of-2.jsonl", fb = dir / "tiny.shard-2-of-2.jsonl";
  EXPECT_EQ(records_by_key({fa, fb}), reference());
  // Each shard holds exactly the trials whose index % 2 == k - 1.
  const ExpandedExperiment ex = expand_experiment(tiny_spec(), catalog());
  std::map<std::string, std::size_t> index;
  for (const auto& t : ex.trials) index[t.key] = t.index;
  for (const auto& [key, rec] : records_by_key({fa})) EXPECT_EQ(index.at(key) % 2, 0u) << key;
  for (const auto& [key, rec] : records_by_key({fb})) EXPECT_EQ(index.at(key) % 2, 1u) << key;
}

// Generated scenes: the run that generates a scene and every later run (resumed, other shards,
// other machines) that finds it on disk must give the same records. The stored pose (a quaternion)
// does not round-trip the generator's rotation bit for bit, so every trial must use the stored one.
// Both trials (development seeds, top view) attempt a grasp, whose physics shows any difference.
TEST(ExperimentRun, RunThatGeneratesItsScenesEqualsRunThatLoadsThem) {
  const ExperimentSpec spec = parse(
      "experiment: gen\n"
      "base_config: " +
      kData +
      "/configs/paper.yaml\n"
      "backend: ode\n"
      "overrides:\n"
      "  planner.max_views: 1\n"
      "  execution.hold_time: 0.2\n"
      "policies: [top]\n"
      "scenes:\n"
      "  generate: {kind: packed, seeds: [3, 4]}\n"
      "trial_seeds: scene\n");
  ExperimentOptions o;
  const fs::path generating = scratch_dir("generating"), loading = scratch_dir("loading");
  o.out_dir = generating.string();
  ASSERT_EQ(run_experiment(spec, catalog(), panda(), o).run, 2u);
  fs::create_directories(loading / "scenes");
  fs::copy(generating / "scenes", loading / "scenes");
  o.out_dir = loading.string();
  ASSERT_EQ(run_experiment(spec, catalog(), panda(), o).run, 2u);
  EXPECT_EQ(records_by_key({loading / "gen.jsonl"}), records_by_key({generating / "gen.jsonl"}));
}

TEST(ExperimentRun, UnwritableOutputFailsBeforeAnyTrial) {
  const fs::path dir = scratch_dir("unwritable");
  write_file(dir / "a_file", "x");
  try {
    run(dir / "a_file" / "results");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a_file/results"), std::string::npos) << e.what();
  }
}

TEST(ExperimentRun, OutputLockedByAnotherRunIsRefused) {
  const fs::path dir = scratch_dir("locked");
  const int fd = ::open((dir / "tiny.jsonl").c_str(), O_WRONLY | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX), 0);
  // flock locks belong to the open file description: a second open in this process conflicts too.
  EXPECT_THROW(run(dir), InputError);
  ::close(fd);
}

// ---- the real CLI: kill, interrupt, bad spec ----

pid_t spawn_cli(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(NBVGRASP_TEST_BINARY));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(NBVGRASP_TEST_BINARY, argv.data());
    ::_exit(127);
  }
  return pid;
}

std::size_t complete_lines(const fs::path& p) {
  const std::string s = read_file(p);
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

// Waits until the child has written `lines` records (or exited); returns false if it exited.
bool wait_for_lines(pid_t pid, const fs::path& out, std::size_t lines) {
  while (complete_lines(out) < lines) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

TEST(ExperimentCli, KilledRunResumesWithoutLossOrDuplicates) {
  const fs::path dir = scratch_dir("kill");
  const fs::path spec = tiny_spec_file(dir);
  const fs::path out = dir / "results";
  const fs::path file = out / "tiny.jsonl";
  (void)reference();
  // Up to three rounds: start (or resume) the run and SIGKILL it at a random moment after its next
  // record, usually in the middle of a trial, sometimes in the middle of a write. Every round must
  // add at least one record, so the kills make progress.
  Rng rng = make_rng(static_cast<std::uint64_t>(::getpid()), "kill");
  int kills = 0;
  for (int round = 0; round < 6 && kills < 3; ++round) {
    const std::size_t before = complete_lines(file);
    if (before + 1 >= 6) break;  // too close to the end to kill within a trial
    const fs::path log = dir / ("log" + std::to_string(round) + ".txt");
    const pid_t pid = spawn_cli(
        {"experiment", "--config", spec.string(), "--out", out.string(), "--jobs", "2"}, log);
    const auto start = std::chrono::steady_clock::now();
    if (!wait_for_lines(pid, file, before + 1)) break;  // it finished first
    // Within a quarter of the time the first record took, so that the kill lands while trials are
    // running (a trial of the tick loop is short: six ticks are 5 s of simulated motion).
    const double first_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::this_thread::sleep_for(
        std::chrono::milliseconds(static_cast<int>(uniform(rng, 0.0, 0.25 * first_ms))));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (complete_lines(file) >= 6) {
      // On a loaded machine the last records can land between the wait and the kill: nothing is
      // left to resume, so start over from an empty output.
      fs::remove_all(out);
      kills = 0;
      continue;
    }
    if (!WIFSIGNALED(status)) break;  // finished before the kill
    ++kills;
  }
  ASSERT_GE(kills, 1) << "no run was killed";
  ASSERT_LT(complete_lines(file), 6u);

  const test::CommandResult r = test::run_cli("experiment --config " + spec.string() + " --out " +
                                              out.string() + " --jobs 2");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(records_by_key({file}), reference());
}

TEST(ExperimentCli, SigintFinishesTheTrialInFlightAndExitsNonZero) {
  const fs::path dir = scratch_dir("sigint");
  const fs::path spec = tiny_spec_file(dir);
  const fs::path out = dir / "results";
  const fs::path file = out / "tiny.jsonl";
  const pid_t pid =
      spawn_cli({"experiment", "--config", spec.string(), "--out", out.string()}, dir / "log.txt");
  ASSERT_TRUE(wait_for_lines(pid, file, 1)) << read_file(dir / "log.txt");
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << read_file(dir / "log.txt");
  EXPECT_NE(WEXITSTATUS(status), 0);
  const std::string log = read_file(dir / "log.txt");
  EXPECT_NE(log.find("interrupted"), std::string::npos) << log;
  EXPECT_NE(log.find("rerun the same command to resume"), std::string::npos) << log;
  const ResultsFile rf = read_results_file(file.string());
  EXPECT_FALSE(rf.torn_tail);
  EXPECT_GE(rf.lines.size(), 1u);
  EXPECT_LT(rf.lines.size(), 6u);
  for (const auto& line : rf.lines) {
    const std::string key = json::parse(line).at("key");
    EXPECT_EQ(without_timing(line), reference().at(key)) << key;
  }
}

TEST(ExperimentCli, BadSpecFailsBeforeAnyTrialWithTheKeyInTheMessage) {
  const fs::path dir = scratch_dir("badspec");
  const fs::path spec = dir / "bad.yaml";
  write_file(spec, tiny_spec_text() + "sweeps:\n  planner.alpha: [0.5, 2.0]\n");
  const test::CommandResult r = test::run_cli("experiment --config " + spec.string() + " --out " +
                                              (dir / "results").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("sweeps.planner.alpha[1]"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "results" / "tiny.jsonl"));
}

TEST(ExperimentCli, ListPrintsTheKeysOfTheShard) {
  const fs::path dir = scratch_dir("list");
  const test::CommandResult r =
      test::run_cli("experiment --list --shard 2/4 --config " + tiny_spec_file(dir).string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const ExpandedExperiment ex = expand_experiment(tiny_spec(), catalog());
  std::string expected;
  for (const auto& t : ex.trials)
    if (t.index % 4 == 1) expected += std::to_string(t.index) + "\t" + t.key + "\n";
  EXPECT_EQ(r.output, expected);
}

// ---- report ----

// A hand-made record with the fields the report reads.
std::string record(const std::string& key, const std::string& policy, const std::string& outcome,
                   int views, double search_time, const std::string& type = "",
                   const std::string& sweep = "{}", const std::string& experiment = "hand") {
  json j;
  j["experiment"] = experiment;
  j["key"] = key;
  j["sweep"] = json::parse(sweep);
  j["scene"] = "s";
  j["seed"] = 0;
  j["backend"] = "ode";
  j["policy"] = policy;
  j["outcome"] = outcome;
  j["outcome_type"] = type.empty() ? outcome : type;
  j["message"] = "m-" + key;
  j["views"] = views;
  j["robot_time"] = search_time / 2;
  j["view_records"] = json::array();
  j["timing"] = {{"compute_time", search_time / 2}, {"search_time", search_time}};
  return j.dump();
}

fs::path handmade(const fs::path& dir) {
  const fs::path p = dir / "hand.jsonl";
  write_file(p, record("a1", "random", "success", 2, 1.0) + "\n" +
                    record("a2", "random", "success", 4, 2.0) + "\n" +
                    record("a3", "random", "success", 6, 3.0) + "\n" +
                    record("a4", "random", "abort", 15, 10.0) + "\n" +
                    record("a5", "random", "grasp-failure", 3, 4.0, "slipped") + "\n" +
                    record("a6", "random", "physics-error", 5, 5.0, "physics-error") + "\n" +
                    record("b1", "top", "grasp-failure", 1, 9.0, "missed") + "\n" +
                    record("b2", "top", "success", 1, 11.0) + "\n");
  return p;
}

TEST(Report, RatesAndMeansOfHandmadeRecords) {
  const fs::path dir = scratch_dir("report");
  const Report r = build_report({handmade(dir).string()});
  ASSERT_EQ(r.groups.size(), 2u);
  const ReportGroup& top = r.groups[0];  // paper order: top before random
  const ReportGroup& rnd = r.groups[1];
  EXPECT_EQ(top.policy, "top");
  EXPECT_EQ(rnd.policy, "random");
  EXPECT_EQ(rnd.trials, 6u);
  EXPECT_DOUBLE_EQ(rnd.rate(rnd.success), 50.0);
  EXPECT_NEAR(rnd.rate(rnd.abort), 100.0 / 6, 1e-12);
  EXPECT_NEAR(rnd.rate(rnd.grasp_failure), 100.0 / 6, 1e-12);
  EXPECT_NEAR(rnd.rate(rnd.physics_error), 100.0 / 6, 1e-12);
  EXPECT_EQ(rnd.failure_types.at("slipped"), 1u);
  // Views 2, 4, 6, 15, 3, 5: mean 35/6, sample std from the sum of squares.
  const double mv = 35.0 / 6;
  double ss = 0;
  for (double v : {2.0, 4.0, 6.0, 15.0, 3.0, 5.0}) ss += (v - mv) * (v - mv);
  EXPECT_NEAR(rnd.views.mean, mv, 1e-12);
  EXPECT_NEAR(rnd.views.std, std::sqrt(ss / 5), 1e-12);
  EXPECT_NEAR(rnd.search_time.mean, 25.0 / 6, 1e-12);
  ASSERT_EQ(rnd.problems.size(), 1u);
  EXPECT_EQ(rnd.problems[0].first, "a6");
  EXPECT_DOUBLE_EQ(top.rate(top.success), 50.0);
  EXPECT_DOUBLE_EQ(top.search_time.mean, 10.0);
  EXPECT_NEAR(top.search_time.std, std::sqrt(2.0), 1e-12);
  const std::string md = report_markdown(r);
  EXPECT_NE(md.find("| random | 50.0 | 16.7 | 16.7 | 16.7 | 5.83 ± 4.71 | 4.17 ± "),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| top | 50.0 | 0.0 | 50.0 | 0.0 | 1.00 ± 0.00 | 10.00 ± 1.41 | 2 |"),
            std::string::npos)
      << md;
  const std::string csv = report_csv(r);
  EXPECT_NE(csv.find("hand,ode,random,6,3,1,1,1,0,50,"), std::string::npos) << csv;
}

TEST(Report, SuccessesPerTargetClassComeFromTheRecordsTargets) {
  const fs::path dir = scratch_dir("report-target");
  const auto with_target = [](std::string rec, const std::string& cls) {
    json j = json::parse(rec);
    j["target"] = {{"class", cls}, {"id", "id-" + cls}};
    return j.dump();
  };
  const fs::path p = dir / "t.jsonl";
  write_file(p, with_target(record("a1", "random", "success", 2, 1.0), "mug") + "\n" +
                    with_target(record("a2", "random", "abort", 15, 2.0), "mug") + "\n" +
                    with_target(record("a3", "random", "success", 3, 2.0), "bowl") + "\n" +
                    record("a4", "random", "success", 3, 2.0) + "\n");  // no target: left out
  const Report r = build_report({p.string()});
  ASSERT_EQ(r.groups.size(), 1u);
  const auto& bt = r.groups[0].by_target;
  ASSERT_EQ(bt.size(), 2u);
  EXPECT_EQ(bt.at("mug"), std::make_pair(std::size_t{2}, std::size_t{1}));
  EXPECT_EQ(bt.at("bowl"), std::make_pair(std::size_t{1}, std::size_t{1}));
  const std::string md = report_markdown(r);
  EXPECT_NE(md.find("| mug | 1 / 2 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| bowl | 1 / 1 |"), std::string::npos) << md;
}

TEST(Report, ErrorRecordsCountAsTrialsButNotInTheMeans) {
  const fs::path dir = scratch_dir("report_error");
  json err = json::parse(record("e1", "top", "error", 0, 0.0));
  err.erase("timing");
  err.erase("views");
  write_file(dir / "e.jsonl", record("t1", "top", "success", 1, 2.0) + "\n" + err.dump() + "\n");
  const Report r = build_report({(dir / "e.jsonl").string()});
  ASSERT_EQ(r.groups.size(), 1u);
  EXPECT_EQ(r.groups[0].trials, 2u);
  EXPECT_EQ(r.groups[0].error, 1u);
  EXPECT_DOUBLE_EQ(r.groups[0].rate(r.groups[0].success), 50.0);
  EXPECT_EQ(r.groups[0].views.n, 1u);
  EXPECT_DOUBLE_EQ(r.groups[0].search_time.mean, 2.0);
}

TEST(Report, FileAndLineOrderDoNotChangeTheReport) {
  const fs::path dir = scratch_dir("report_order");
  const ResultsFile rf = read_results_file(handmade(dir).string());
  std::string a, b;
  for (std::size_t i = 0; i < rf.lines.size(); ++i) (i % 2 ? a : b) += rf.lines[i] + "\n";
  write_file(dir / "x.jsonl", a);
  std::string reversed;
  for (auto it = rf.lines.rbegin(); it != rf.lines.rend(); ++it) reversed += *it + "\n";
  write_file(dir / "y.jsonl", b);
  write_file(dir / "z.jsonl", reversed);
  const Report whole = build_report({(dir / "hand.jsonl").string()});
  const Report split = build_report({(dir / "y.jsonl").string(), (dir / "x.jsonl").string()});
  const Report rev = build_report({(dir / "z.jsonl").string()});
  EXPECT_EQ(report_csv(split), report_csv(whole));
  EXPECT_EQ(report_csv(rev), report_csv(whole));
  EXPECT_EQ(report_json(rev), report_json(whole));
}

TEST(Report, DuplicateKeyIsAnErrorNamingBothPlaces) {
  const fs::path dir = scratch_dir("report_dup");
  const fs::path p = handmade(dir);
  write_file(dir / "again.jsonl", record("a3", "random", "success", 6, 3.0) + "\n");
  try {
    build_report({p.string(), (dir / "again.jsonl").string()});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("again.jsonl:1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("hand.jsonl:3"), std::string::npos) << e.what();
  }
}

TEST(Report, IncompleteLastLineIsSkippedWithAWarning) {
  const fs::path dir = scratch_dir("report_torn");
  const std::string whole = read_file(handmade(dir));
  write_file(dir / "hand.jsonl", whole + record("z9", "top", "success", 1, 1.0).substr(0, 40));
  const Report r = build_report({(dir / "hand.jsonl").string()});
  EXPECT_EQ(r.records, 8u);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("incomplete last line"), std::string::npos);
}

TEST(Report, RecordWithoutRequiredFieldNamesFileLineAndField) {
  const fs::path dir = scratch_dir("report_field");
  json j = json::parse(record("k", "top", "success", 1, 1.0));
  j.erase("policy");
  write_file(dir / "r.jsonl", record("a", "top", "success", 1, 1.0) + "\n" + j.dump() + "\n");
  try {
    build_report({(dir / "r.jsonl").string()});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("r.jsonl:2: policy"), std::string::npos) << e.what();
  }
}

TEST(Report, SweepValuesAreSeparateRowsInNumericOrder) {
  const fs::path dir = scratch_dir("report_sweep");
  write_file(
      dir / "s.jsonl",
      record("x1", "semantic", "success", 3, 1.0, "", R"({"planner.alpha": "1"})") + "\n" +
          record("x2", "semantic", "abort", 15, 1.0, "", R"({"planner.alpha": "0.5"})") + "\n" +
          record("x3", "semantic", "success", 5, 1.0, "", R"({"planner.alpha": "0"})") + "\n" +
          record("x4", "semantic", "success", 7, 1.0, "", R"({"planner.alpha": "0.5"})") + "\n");
  const Report r = build_report({(dir / "s.jsonl").string()});
  ASSERT_EQ(r.groups.size(), 3u);
  EXPECT_EQ(r.groups[0].sweep[0].second, "0");
  EXPECT_EQ(r.groups[1].sweep[0].second, "0.5");
  EXPECT_EQ(r.groups[2].sweep[0].second, "1");
  EXPECT_EQ(r.groups[1].trials, 2u);
  EXPECT_DOUBLE_EQ(r.groups[1].views.mean, 11.0);
  EXPECT_NE(report_markdown(r).find("| Method | planner.alpha |"), std::string::npos);
}

TEST(Report, WritesTablesAndPlotsAndSkipsCoverageWithoutMetrics) {
  const fs::path dir = scratch_dir("report_files");
  const Report r = build_report({handmade(dir).string()});
  const auto files = write_report(r, (dir / "out").string());
  EXPECT_EQ(files.size(), 4u);
  for (const char* png : {"outcomes.png", "views.png"}) {
    const cv::Mat img = cv::imread((dir / "out" / png).string());
    ASSERT_FALSE(img.empty()) << png;
    EXPECT_GT(img.cols, 400);
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "coverage.png"));
  EXPECT_EQ(read_file(dir / "out" / "report.csv"), report_csv(r));
}

TEST(Report, PlotsStayBoundedForManyGroupsAndLongNames) {
  const fs::path dir = scratch_dir("report_big");
  std::string lines;
  const std::string long_name(5000, 'p');
  for (int i = 0; i < 500; ++i)
    lines +=
        record("k" + std::to_string(i), long_name + std::to_string(i), "success", 1, 1.0) + "\n";
  write_file(dir / "big.jsonl", lines);
  const Report r = build_report({(dir / "big.jsonl").string()});
  ASSERT_EQ(r.groups.size(), 500u);
  write_report(r, (dir / "out").string());
  for (const char* png : {"outcomes.png", "views.png"}) {
    const cv::Mat img = cv::imread((dir / "out" / png).string());
    ASSERT_FALSE(img.empty()) << png;
    EXPECT_LT(img.cols, 1600) << png;
    EXPECT_LT(img.rows, 2400) << png;
  }
  // The tables keep every group.
  EXPECT_NE(report_csv(r).find(long_name + "499"), std::string::npos);
}

TEST(Report, CoverageCurveCarriesFinishedTrialsForward) {
  const fs::path dir = scratch_dir("report_coverage");
  auto with_coverage = [](const std::string& key, std::vector<double> cov) {
    json j = json::parse(record(key, "semantic", "success", static_cast<int>(cov.size()), 1.0));
    for (double c : cov)
      j["view_records"].push_back({{"view", 1}, {"metrics", {{"target_coverage", c}}}});
    return j.dump();
  };
  write_file(dir / "c.jsonl",
             with_coverage("c1", {0.2, 0.6}) + "\n" + with_coverage("c2", {0.4, 0.5, 0.9}) + "\n");
  const Report r = build_report({(dir / "c.jsonl").string()});
  ASSERT_EQ(r.groups.size(), 1u);
  ASSERT_EQ(r.groups[0].coverage.size(), 3u);
  EXPECT_NEAR(r.groups[0].coverage[0], 0.3, 1e-12);
  EXPECT_NEAR(r.groups[0].coverage[1], 0.55, 1e-12);
  EXPECT_NEAR(r.groups[0].coverage[2], 0.75, 1e-12);  // c1 ended at 0.6
  write_report(r, (dir / "out").string());
  EXPECT_FALSE(cv::imread((dir / "out" / "coverage.png").string()).empty());
}

TEST(Report, CliPrintsTheMarkdownTable) {
  const fs::path dir = scratch_dir("report_cli");
  const test::CommandResult r =
      test::run_cli("report " + handmade(dir).string() + " --out " + (dir / "o").string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("| top | 50.0 |"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "o" / "report.md"));
}

}  // namespace
}  // namespace nbvgrasp::experiment
