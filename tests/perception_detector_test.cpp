// Detectors: registry, oracle, the seeded noisy model's statistics, the files format and its
// errors.

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/perception/detector.hpp"

namespace nbvgrasp {
namespace {

using perception::Detection;
using perception::Observation;

constexpr int kW = 64, kH = 48;

// Synthetic instance image: background, a table band and object i as a block of `pixels[i]` pixels.
Observation scene(const std::vector<int>& pixels, const std::vector<std::string>& classes) {
  Observation obs;
  obs.intrinsics = PinholeIntrinsics().scaled(0.1);
  obs.depth = DepthImage(kW, kH, 0.5f);
  obs.instance = InstanceImage(kW, kH, 0);
  for (int u = 0; u < kW; ++u) obs.instance.at(u, kH - 1) = 1;  // table row
  obs.instance_classes = {"background", "table"};
  std::size_t next = 0;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    obs.instance_classes.push_back(classes[i]);
    for (int p = 0; p < pixels[i]; ++p, ++next)
      obs.instance.data[next] = static_cast<std::uint16_t>(2 + i);
  }
  return obs;
}

std::size_t mask_count(const Mask& m) {
  std::size_t c = 0;
  for (auto v : m.data) c += v != 0;
  return c;
}

class Detectors : public ::testing::Test {
 protected:
  void SetUp() override { perception::register_builtin_detectors(); }
};

TEST_F(Detectors, RegistryListsBuiltinsAndRejectsUnknown) {
  const auto names = perception::detector_names();
  for (const char* n : {"oracle", "noisy", "files"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  try {
    perception::make_detector("yolo", DetectorConfig(), 0);
    FAIL() << "expected NotFoundError";
  } catch (const NotFoundError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("yolo"), std::string::npos);
    EXPECT_NE(msg.find("oracle"), std::string::npos);
    EXPECT_NE(msg.find("noisy"), std::string::npos);
  }
  EXPECT_EQ(perception::make_detector("noisy", DetectorConfig(), 1)->name(), "noisy");
}

TEST_F(Detectors, OracleReturnsEveryVisibleInstanceOfTheClass) {
  const Observation obs = scene({100, 50, 0, 30}, {"mug", "bowl", "mug", "mug"});
  auto det = perception::make_detector("oracle", DetectorConfig(), 0);
  const auto out = det->detect(obs, "mug");
  ASSERT_EQ(out.size(), 2u);  // the third mug is not visible
  EXPECT_EQ(out[0].class_name, "mug");
  EXPECT_EQ(out[0].confidence, 1.0);
  EXPECT_EQ(mask_count(out[0].mask), 100u);
  EXPECT_EQ(mask_count(out[1].mask), 30u);
  for (std::size_t i = 0; i < obs.instance.data.size(); ++i)
    EXPECT_EQ(out[0].mask.data[i] != 0, obs.instance.data[i] == 2);
  EXPECT_TRUE(det->detect(obs, "table").empty());  // the table is not an object
  EXPECT_TRUE(det->detect(obs, "spoon").empty());
}

TEST_F(Detectors, OracleRejectsMissingGroundTruth) {
  auto det = perception::make_detector("oracle", DetectorConfig(), 0);
  Observation obs = scene({10}, {"mug"});
  obs.instance_classes.resize(2);
  EXPECT_THROW(det->detect(obs, "mug"), InputError);
  obs.instance = InstanceImage();
  EXPECT_THROW(det->detect(obs, "mug"), InputError);
}

TEST_F(Detectors, NoisyConfidenceStatisticsMatchTheModel) {
  DetectorConfig c;
  c.min_visible_pixels = 150;
  c.full_confidence_pixels = 3000;
  c.confidence_noise = 0.05;
  c.false_positive_rate = 0.0;
  auto det = perception::make_detector("noisy", c, 42);
  const Observation obs = scene({750}, {"mug"});
  const int trials = 4000;
  double sum = 0, sum2 = 0;
  for (int t = 0; t < trials; ++t) {
    const auto out = det->detect(obs, "mug");
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(mask_count(out[0].mask), 750u);
    sum += out[0].confidence;
    sum2 += out[0].confidence * out[0].confidence;
  }
  const double mean = sum / trials, sd = std::sqrt(sum2 / trials - mean * mean);
  EXPECT_NEAR(mean, std::sqrt(750.0 / 3000.0), 4 * 0.05 / std::sqrt(trials));
  EXPECT_NEAR(sd, 0.05, 0.005);
}

TEST_F(Detectors, NoisyConfidenceSaturatesAndIsClamped) {
  DetectorConfig c;
  c.confidence_noise = 0.1;
  c.false_positive_rate = 0.0;
  auto det = perception::make_detector("noisy", c, 3);
  const Observation obs = scene({3000}, {"mug"});  // fully visible: 1 + noise, clamped to [0, 1]
  int at_one = 0;
  for (int t = 0; t < 2000; ++t) {
    const double conf = det->detect(obs, "mug").at(0).confidence;
    EXPECT_LE(conf, 1.0);
    EXPECT_GE(conf, 0.0);
    at_one += conf == 1.0;
  }
  EXPECT_NEAR(at_one / 2000.0, 0.5, 0.05);  // half the noise draws are positive
}

TEST_F(Detectors, NoisyMissesBelowMinVisiblePixels) {
  DetectorConfig c;
  c.min_visible_pixels = 150;
  c.false_positive_rate = 1.0;
  auto det = perception::make_detector("noisy", c, 5);
  const Observation obs = scene({149, 149}, {"mug", "bowl"});
  for (int t = 0; t < 200; ++t) EXPECT_TRUE(det->detect(obs, "mug").empty());
  const Observation seen = scene({150}, {"mug"});
  EXPECT_EQ(det->detect(seen, "mug").size(), 1u);
}

TEST_F(Detectors, NoisyFalsePositiveStatisticsMatchTheModel) {
  DetectorConfig c;
  c.false_positive_rate = 0.1;
  c.false_positive_confidence = 0.25;
  c.false_positive_spread = 0.08;
  auto det = perception::make_detector("noisy", c, 11);
  const Observation obs = scene({500}, {"bowl"});  // no target visible
  const int trials = 10000;
  int fp = 0;
  double sum = 0, sum2 = 0;
  for (int t = 0; t < trials; ++t)
    for (const Detection& d : det->detect(obs, "mug")) {
      EXPECT_EQ(d.class_name, "mug");  // reported as the prompted class
      EXPECT_EQ(mask_count(d.mask), 500u);
      ++fp;
      sum += d.confidence;
      sum2 += d.confidence * d.confidence;
    }
  const double p = 0.1, sigma = std::sqrt(trials * p * (1 - p));
  EXPECT_NEAR(fp, trials * p, 4 * sigma);
  const double mean = sum / fp, sd = std::sqrt(sum2 / fp - mean * mean);
  EXPECT_NEAR(mean, 0.25, 4 * 0.08 / std::sqrt(fp));
  EXPECT_NEAR(sd, 0.08, 0.01);
}

TEST_F(Detectors, NoisyIsDeterministicPerSeed) {
  const Observation obs = scene({800, 400}, {"mug", "bowl"});
  auto run = [&](std::uint64_t seed) {
    auto det = perception::make_detector("noisy", DetectorConfig(), seed);
    std::vector<double> conf;
    for (int t = 0; t < 50; ++t)
      for (const Detection& d : det->detect(obs, "mug")) conf.push_back(d.confidence);
    return conf;
  };
  EXPECT_EQ(run(1), run(1));
  EXPECT_NE(run(1), run(2));
}

TEST_F(Detectors, NoisyRejectsBadParameters) {
  DetectorConfig c;
  c.false_positive_rate = 1.5;
  EXPECT_THROW(perception::make_detector("noisy", c, 0), ConfigError);
  c = DetectorConfig();
  c.full_confidence_pixels = 0;
  EXPECT_THROW(perception::make_detector("noisy", c, 0), ConfigError);
  c = DetectorConfig();
  c.confidence_noise = -0.1;
  EXPECT_THROW(perception::make_detector("noisy", c, 0), ConfigError);
}

class FilesDetector : public Detectors {
 protected:
  void SetUp() override {
    Detectors::SetUp();
    dir_ =
        std::filesystem::temp_directory_path() / ("nbvgrasp_files_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    cv::Mat m(kH, kW, CV_8UC1, cv::Scalar(0));
    m(cv::Rect(10, 5, 20, 10)).setTo(255);
    cv::imwrite((dir_ / "m0.png").string(), m);
    cv::imwrite((dir_ / "small.png").string(), cv::Mat(10, 10, CV_8UC1, cv::Scalar(255)));
    obs_.depth = DepthImage(kW, kH, 0.5f);
    obs_.frame_path = (dir_ / "frame_000").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void write(const std::string& text) {
    std::ofstream(obs_.frame_path + ".detections.json") << text;
  }
  // The InputError message of detect(), or "" when it does not throw.
  std::string error_of(const std::string& json) {
    write(json);
    auto det = perception::make_detector("files", DetectorConfig(), 0);
    try {
      det->detect(obs_, "mug");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }

  std::filesystem::path dir_;
  Observation obs_;
};

TEST_F(FilesDetector, ReadsDetectionsOfThePromptedClass) {
  write(R"([{"class": "mug", "confidence": 0.8, "mask": "m0.png"},
            {"class": "bowl", "confidence": 0.9, "mask": "m0.png"},
            {"class": "mug", "confidence": 0.2, "mask": "m0.png"}])");
  auto det = perception::make_detector("files", DetectorConfig(), 0);
  const auto out = det->detect(obs_, "mug");
  ASSERT_EQ(out.size(), 2u);
  EXPECT_DOUBLE_EQ(out[0].confidence, 0.8);
  EXPECT_DOUBLE_EQ(out[1].confidence, 0.2);
  EXPECT_EQ(mask_count(out[0].mask), 200u);
  EXPECT_EQ(out[0].mask.at(10, 5), 1);
  EXPECT_EQ(out[0].mask.at(9, 5), 0);
  write("[]");
  EXPECT_TRUE(det->detect(obs_, "mug").empty());
}

TEST_F(FilesDetector, MalformedFilesNameFileAndField) {
  const std::string file = "frame_000.detections.json";
  struct Case {
    std::string json, expect;
  };
  const Case cases[] = {
      {"[{\"class\": \"mug\",", "not valid JSON"},
      {"{\"class\": \"mug\"}", "JSON array"},
      {"[{\"confidence\": 0.5, \"mask\": \"m0.png\"}]", "'class'"},
      {"[{\"class\": \"mug\", \"confidence\": \"high\", \"mask\": \"m0.png\"}]", "'confidence'"},
      {"[{\"class\": \"mug\", \"confidence\": 1.5, \"mask\": \"m0.png\"}]", "'confidence'"},
      {"[{\"class\": \"mug\", \"confidence\": 0.5}]", "'mask'"},
      {"[{\"class\": \"mug\", \"confidence\": 0.5, \"mask\": \"missing.png\"}]", "missing.png"},
      {"[{\"class\": \"mug\", \"confidence\": 0.5, \"mask\": \"small.png\"}]", "10x10"},
      {"[{\"class\": \"mug\", \"confidence\": 0.5, \"mask\": \"m0.png\", \"score\": 1}]",
       "'score'"},
      {"[42]", "detection 0"},
  };
  for (const Case& c : cases) {
    const std::string msg = error_of(c.json);
    EXPECT_NE(msg.find(file), std::string::npos) << c.json << " -> " << msg;
    EXPECT_NE(msg.find(c.expect), std::string::npos) << c.json << " -> " << msg;
  }
}

TEST_F(FilesDetector, MissingFileOrFramePathIsAnError) {
  auto det = perception::make_detector("files", DetectorConfig(), 0);
  EXPECT_THROW(det->detect(obs_, "mug"), InputError);  // no JSON written
  obs_.frame_path.clear();
  EXPECT_THROW(det->detect(obs_, "mug"), InputError);
}

}  // namespace
}  // namespace nbvgrasp
