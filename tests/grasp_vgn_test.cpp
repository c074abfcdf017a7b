// Tests of the `vgn` detector: VGN's ConvNet on LibTorch against PyTorch, the post-processing
// against an independent numpy/scipy reference, the conversion to our grasp frame, and the errors
// for bad weight files. The references in tests/data/vgn/ come from tests/data/vgn/make_fixture.py
// (python3-torch, python3-scipy), run once; these tests need neither. The network tests skip in a
// build without LibTorch; the post-processing and frame tests always run.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/grasp/vgn_detector.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::grasp {
namespace {

using Eigen::Vector3d;

const std::string kFixtures = NBVGRASP_VGN_FIXTURE_DIR;
constexpr int kN = 40;
constexpr std::size_t kVoxels = kN * kN * kN;
// make_fixture.py keeps the network outputs at every kSampleStride-th voxel (C order).
constexpr std::size_t kSampleStride = 17;

const Config& config() {
  static const Config c;
  return c;
}

// The generator both sides share (make_fixture.py, lcg_uniform): 32-bit LCG, 24-bit uniform in
// [0, 1), exact in float32.
std::vector<float> lcg_uniform(std::uint32_t seed, std::size_t count) {
  std::vector<float> out(count);
  std::uint32_t s = seed;
  for (float& v : out) {
    s = s * 1664525u + 1013904223u;
    v = static_cast<float>(s >> 8) / 16777216.0f;
  }
  return out;
}

// A real map: the occluded-soup-can YCB scene seen from six views (as in grasp_test).
const perception::TsdfVolume& real_tsdf() {
  static const perception::TsdfVolume tsdf = [] {
    const ObjectCatalog catalog =
        ObjectCatalog::load(std::string(NBVGRASP_TEST_DATA_DIR) + "/objects/catalog.json");
    const sim::Scene scene = sim::load_scene(
        std::string(NBVGRASP_TEST_DATA_DIR) + "/scenes/occluded_soup_can.json", catalog);
    const sim::RgbdRenderer renderer(scene, catalog);
    perception::TsdfVolume t(config());
    const auto& cam = config().camera;
    for (const auto& [az, el] : {std::pair{180.0, 40.0},
                                 {120.0, 60.0},
                                 {240.0, 60.0},
                                 {0.0, 90.0},
                                 {300.0, 45.0},
                                 {30.0, 45.0}}) {
      const Pose T =
          hemisphere_view(config().workspace.center(), 0.45, deg_to_rad(az), deg_to_rad(el));
      const sim::RgbdFrame f = renderer.render(T, cam.intrinsics, cam.near, cam.far,
                                               sim::RenderChannels::kDepthInstance);
      t.integrate(f.depth, f.intrinsics, T, config().tsdf.max_depth);
    }
    return t;
  }();
  return tsdf;
}

// The committed real grid (written once from real_tsdf() by the test below), so that the network
// references stay valid when the TSDF code changes.
std::vector<float> committed_real_grid() {
  std::vector<std::size_t> shape;
  auto grid = read_npy<float>(kFixtures + "/real_grid.npy", &shape);
  EXPECT_EQ(shape, (std::vector<std::size_t>{kN, kN, kN}));
  return grid;
}

std::vector<float> random_grid() { return lcg_uniform(1u, kVoxels); }

// The synthetic network outputs of the post-processing test (make_fixture.py, same order).
VgnVolumes synthetic_outputs() {
  VgnVolumes v;
  v.resolution = kN;
  v.quality = lcg_uniform(2u, kVoxels);
  v.rotation = lcg_uniform(3u, 4 * kVoxels);
  for (float& r : v.rotation) r -= 0.5f;
  v.width = lcg_uniform(4u, kVoxels);
  for (float& w : v.width) w *= 12.0f;
  return v;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

#define SKIP_WITHOUT_TORCH()                                        \
  do {                                                              \
    if (!vgn_available()) GTEST_SKIP() << "built without LibTorch"; \
  } while (0)

// -------------------------------------------------------------------------------------------------
// Fixture provenance: NBVGRASP_VGN_FIXTURE_OUT=dir writes dir/real_grid.npy for make_fixture.py.

TEST(VgnFixture, CommittedRealGridIsAVgnGrid) {
  if (const char* out = std::getenv("NBVGRASP_VGN_FIXTURE_OUT"))
    real_tsdf().write_vgn_npy(std::string(out) + "/real_grid.npy");
  const std::vector<float> grid = committed_real_grid();
  std::size_t band = 0;
  for (float v : grid) {
    ASSERT_TRUE(v == 0.0f || (v >= 0.01f && v <= 0.99f)) << v;
    band += v > 0.0f;
  }
  EXPECT_GT(band, 1000u);  // a real scene: thousands of narrow-band voxels
}

// -------------------------------------------------------------------------------------------------
// Network against PyTorch.

class VgnForward : public ::testing::TestWithParam<const char*> {};

TEST_P(VgnForward, MatchesPyTorchWithin1e5) {
  SKIP_WITHOUT_TORCH();
  const std::string which = GetParam();
  const VgnNetwork net(kFixtures + "/weights.pt");
  const std::vector<float> grid =
      which == std::string("random") ? random_grid() : committed_real_grid();
  const VgnVolumes out = net.forward(grid);
  ASSERT_EQ(out.resolution, kN);
  std::vector<std::size_t> shape;
  const auto ref = read_npy<float>(kFixtures + "/forward_" + which + ".npy", &shape);
  const std::size_t samples = (kVoxels + kSampleStride - 1) / kSampleStride;
  ASSERT_EQ(shape, (std::vector<std::size_t>{6, samples}));
  double max_diff = 0.0;
  for (std::size_t s = 0; s < samples; ++s) {
    const std::size_t i = s * kSampleStride;
    const float mine[6] = {out.quality[i],
                           out.rotation[i],
                           out.rotation[kVoxels + i],
                           out.rotation[2 * kVoxels + i],
                           out.rotation[3 * kVoxels + i],
                           out.width[i]};
    for (int c = 0; c < 6; ++c)
      max_diff = std::max(max_diff, static_cast<double>(std::abs(mine[c] - ref[c * samples + s])));
  }
  RecordProperty("max_abs_diff", std::to_string(max_diff));
  std::printf("[ vgn ] %s grid: max |C++ - PyTorch| = %.3g over %zu voxels x 6 channels\n",
              which.c_str(), max_diff, samples);
  EXPECT_LE(max_diff, 1e-5);
  for (std::size_t i = 0; i < kVoxels; i += 97) {
    EXPECT_NEAR(out.quaternion(i).norm(), 1.0f, 1e-5f);
    EXPECT_GT(out.quality[i], 0.0f);
    EXPECT_LT(out.quality[i], 1.0f);
  }
}

INSTANTIATE_TEST_SUITE_P(Grids, VgnForward, ::testing::Values("random", "real"));

TEST(VgnNetwork, HasVgnsParameterCount) {
  SKIP_WITHOUT_TORCH();
  // Encoder 2016 + 13856 + 55360, decoder 110656 + 55328 + 64016, heads 2001 + 8004 + 2001.
  EXPECT_EQ(VgnNetwork(kFixtures + "/weights.pt").parameter_count(), 313238u);
}

TEST(VgnNetwork, RejectsAGridThatIsNotACube) {
  SKIP_WITHOUT_TORCH();
  const VgnNetwork net(kFixtures + "/weights.pt");
  EXPECT_THROW(net.forward(std::vector<float>(1000 + 1, 0.0f)), InputError);
}

// -------------------------------------------------------------------------------------------------
// Bad weight files: the error names the file and, where one is at fault, the tensor.

TEST(VgnWeights, MissingFileIsNamed) {
  SKIP_WITHOUT_TORCH();
  const std::string path = "/nonexistent/vgn_conv.pt";
  EXPECT_THROW(VgnNetwork{path}, NotFoundError);
  EXPECT_NE(error_of([&] { VgnNetwork{path}; }).find(path), std::string::npos);
}

TEST(VgnWeights, TruncatedFileIsNamedWithTheConverter) {
  SKIP_WITHOUT_TORCH();
  std::ifstream in(kFixtures + "/weights.pt", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string path = ::testing::TempDir() + "/vgn_truncated.pt";
  std::ofstream(path, std::ios::binary).write(bytes.data(), bytes.size() / 2);
  const std::string e = error_of([&] { VgnNetwork{path}; });
  EXPECT_NE(e.find(path), std::string::npos) << e;
  EXPECT_NE(e.find("convert_vgn_weights.py"), std::string::npos) << e;
  EXPECT_THROW(VgnNetwork{path}, InputError);
}

TEST(VgnWeights, OrderedDictStateDictAsksForConversion) {
  SKIP_WITHOUT_TORCH();
  const std::string path = kFixtures + "/ordered_dict.pth";
  const std::string e = error_of([&] { VgnNetwork{path}; });
  EXPECT_NE(e.find(path), std::string::npos) << e;
  EXPECT_NE(e.find("OrderedDict"), std::string::npos) << e;
  EXPECT_NE(e.find("convert_vgn_weights.py"), std::string::npos) << e;
}

TEST(VgnWeights, WrongShapeNamesTheTensorAndBothShapes) {
  SKIP_WITHOUT_TORCH();
  const std::string e = error_of([&] { VgnNetwork{kFixtures + "/wrong_shape.pt"}; });
  EXPECT_NE(e.find("wrong_shape.pt"), std::string::npos) << e;
  EXPECT_NE(e.find("'encoder.conv1.weight'"), std::string::npos) << e;
  EXPECT_NE(e.find("[8, 1, 5, 5, 5]"), std::string::npos) << e;
  EXPECT_NE(e.find("[16, 1, 5, 5, 5]"), std::string::npos) << e;
}

TEST(VgnWeights, MissingTensorIsNamed) {
  SKIP_WITHOUT_TORCH();
  const std::string e = error_of([&] { VgnNetwork{kFixtures + "/missing_tensor.pt"}; });
  EXPECT_NE(e.find("missing_tensor.pt"), std::string::npos) << e;
  EXPECT_NE(e.find("'encoder.conv2.weight'"), std::string::npos) << e;
  EXPECT_NE(e.find("missing"), std::string::npos) << e;
}

TEST(VgnWeights, ExtraTensorIsNamed) {
  SKIP_WITHOUT_TORCH();
  const std::string e = error_of([&] { VgnNetwork{kFixtures + "/extra_tensor.pt"}; });
  EXPECT_NE(e.find("extra_tensor.pt"), std::string::npos) << e;
  EXPECT_NE(e.find("'decoder.conv4.weight'"), std::string::npos) << e;
}

// The converter on what VGN publishes, a legacy-format OrderedDict (needs python3-torch: skipped
// when /usr/bin/python3 cannot import torch).
TEST(VgnWeights, ConverterTurnsALegacyOrderedDictIntoTheSameNetwork) {
  SKIP_WITHOUT_TORCH();
  if (std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "/usr/bin/python3 cannot import torch (python3-torch)";
  const std::string dir = ::testing::TempDir();
  const std::string legacy = dir + "/vgn_legacy.pth", converted = dir + "/vgn_converted.pt";
  const std::string make_legacy =
      "/usr/bin/python3 -c \"import collections, torch; "
      "d = torch.load('" +
      kFixtures +
      "/weights.pt'); "
      "torch.save(collections.OrderedDict(('module.' + k, v) for k, v in d.items()), '" +
      legacy + "', _use_new_zipfile_serialization=False)\"";
  ASSERT_EQ(std::system(make_legacy.c_str()), 0) << make_legacy;
  EXPECT_THROW(VgnNetwork{legacy}, InputError);  // LibTorch cannot read it directly
  const std::string convert = "/usr/bin/python3 " NBVGRASP_SOURCE_DIR
                              "/scripts/convert_vgn_weights.py " +
                              legacy + " " + converted + " >/dev/null";
  ASSERT_EQ(std::system(convert.c_str()), 0) << convert;
  const std::vector<float> grid = committed_real_grid();
  const VgnVolumes a = VgnNetwork(converted).forward(grid);
  const VgnVolumes b = VgnNetwork(kFixtures + "/weights.pt").forward(grid);
  EXPECT_EQ(a.quality, b.quality);
  EXPECT_EQ(a.rotation, b.rotation);
  EXPECT_EQ(a.width, b.width);
  // A file that is not VGN's: the converter names the tensor and fails.
  const std::string bad =
      "/usr/bin/python3 " NBVGRASP_SOURCE_DIR "/scripts/convert_vgn_weights.py " + kFixtures +
      "/wrong_shape.pt " + dir + "/vgn_bad.pt 2>&1 | grep -q encoder.conv1.weight";
  EXPECT_EQ(std::system(bad.c_str()), 0) << bad;
}

// -------------------------------------------------------------------------------------------------
// Post-processing against make_fixture.py's numpy/scipy reference (no LibTorch needed).

VgnOptions reference_options() {
  VgnOptions o;
  o.quality_threshold =
      0.6;  // make_fixture.py PROCESS_THRESHOLD: smoothed noise rarely reaches 0.9
  return o;
}

TEST(VgnPostprocess, ProcessedQualityMatchesScipy) {
  const VgnVolumes processed =
      vgn_process(committed_real_grid(), synthetic_outputs(), reference_options());
  std::vector<std::size_t> shape;
  const auto index = read_npy<std::int32_t>(kFixtures + "/process_index.npy", &shape);
  const auto value = read_npy<float>(kFixtures + "/process_value.npy", &shape);
  ASSERT_EQ(index.size(), value.size());
  std::vector<float> ref(kVoxels, 0.0f);
  for (std::size_t k = 0; k < index.size(); ++k) ref.at(index[k]) = value[k];
  double max_diff = 0.0;
  for (std::size_t i = 0; i < kVoxels; ++i) {
    ASSERT_EQ(processed.quality[i] == 0.0f, ref[i] == 0.0f) << "mask differs at voxel " << i;
    max_diff = std::max(max_diff, static_cast<double>(std::abs(processed.quality[i] - ref[i])));
  }
  std::printf("[ vgn ] process(): %zu voxels kept, max |C++ - scipy| = %.3g\n", index.size(),
              max_diff);
  EXPECT_LE(max_diff, 1e-7);
  EXPECT_GT(index.size(), 500u);  // the band of a real scene, not an empty mask
}

TEST(VgnPostprocess, SelectedGraspsMatchScipy) {
  const VgnOptions options = reference_options();
  const VgnVolumes processed = vgn_process(committed_real_grid(), synthetic_outputs(), options);
  const std::vector<VgnVoxelGrasp> mine = vgn_select(processed, options);
  std::vector<std::size_t> shape;
  const auto ref = read_npy<double>(kFixtures + "/select_reference.npy", &shape);
  ASSERT_EQ(shape.size(), 2u);
  ASSERT_EQ(shape[1], 9u);  // i, j, k, quality, qx, qy, qz, qw, width (voxels)
  ASSERT_EQ(mine.size(), shape[0]);
  EXPECT_GE(mine.size(), 10u);
  for (std::size_t g = 0; g < mine.size(); ++g) {
    const double* r = &ref[g * 9];
    EXPECT_EQ(mine[g].index,
              VoxelIndex(static_cast<int>(r[0]), static_cast<int>(r[1]), static_cast<int>(r[2])));
    EXPECT_NEAR(mine[g].quality, r[3], 1e-7);
    for (int c = 0; c < 4; ++c) EXPECT_EQ(mine[g].quaternion[c], static_cast<float>(r[4 + c]));
    EXPECT_EQ(mine[g].width_voxels, static_cast<float>(r[8]));
    EXPECT_GE(mine[g].quality, options.quality_threshold);
    EXPECT_GE(mine[g].width_voxels, options.min_width_voxels);
    EXPECT_LE(mine[g].width_voxels, options.max_width_voxels);
  }
}

// -------------------------------------------------------------------------------------------------
// Grasp frame: a hand-made volume with one peak.

// A top-down grasp closing along world -y: VGN's rotation of pi about x, quaternion (1, 0, 0, 0).
VgnVolumes one_peak(const VoxelIndex& peak, float peak_quality, float width_voxels) {
  VgnVolumes v = VgnVolumes::zeros(kN);
  const GridSpec& grid = config().grid();
  for (std::size_t i = 0; i < kVoxels; ++i) {
    v.rotation[i] = 1.0f;  // qx; qy = qz = qw = 0
    v.width[i] = width_voxels;
    const VoxelIndex idx = grid.unlinear(i);
    // A Gaussian bump, so that it survives the smoothing.
    const double d2 = (idx - peak).cast<double>().squaredNorm();
    v.quality[i] = static_cast<float>(peak_quality * std::exp(-d2 / (2.0 * 5.0 * 5.0)));
  }
  return v;
}

TEST(VgnFrame, OnePeakGivesTheExpectedPoseInOurFrame) {
  const VoxelIndex peak(22, 17, 9);
  const float width_voxels = 6.0f;
  const std::vector<float> free_space(kVoxels, 0.9f);  // observed free everywhere: no mask
  const VgnOptions options;
  const VgnVolumes processed = vgn_process(free_space, one_peak(peak, 1.0f, width_voxels), options);
  const std::vector<VgnVoxelGrasp> voxel_grasps = vgn_select(processed, options);
  ASSERT_EQ(voxel_grasps.size(), 1u);
  EXPECT_EQ(voxel_grasps[0].index, peak);
  EXPECT_GT(voxel_grasps[0].quality, 0.9f);

  const GridSpec& grid = config().grid();
  const Grasp g = vgn_to_grasp(voxel_grasps[0], grid, options);
  // VGN's frame origin: grid origin + index * voxel (vgn grasp.py from_voxel_coordinates); ours is
  // 0.0384 m further along the approach (world -z here).
  const Vector3d p_vgn = grid.origin() + peak.cast<double>() * grid.voxel_size();
  EXPECT_TRUE(g.position().isApprox(p_vgn + Vector3d(0, 0, -0.0384), 1e-12))
      << g.position().transpose();
  EXPECT_TRUE(g.approach().isApprox(Vector3d(0, 0, -1), 1e-12));
  EXPECT_TRUE(g.closing().isApprox(Vector3d(0, -1, 0), 1e-12));
  EXPECT_TRUE(g.pose.linear().col(0).isApprox(Vector3d(1, 0, 0), 1e-12));
  EXPECT_DOUBLE_EQ(g.width, 6.0 * grid.voxel_size());
  EXPECT_DOUBLE_EQ(g.quality, static_cast<double>(voxel_grasps[0].quality));

  // Our voxel centre and VGN's own frame are options.
  VgnOptions centred = options;
  centred.position_offset_voxels = 0.5;
  centred.frame_offset = 0.0;
  EXPECT_TRUE(vgn_to_grasp(voxel_grasps[0], grid, centred)
                  .position()
                  .isApprox(grid.voxel_center(peak), 1e-12));
}

TEST(VgnFrame, SideGraspQuaternionMapsToApproachAndClosing) {
  // Rotation of +90 deg about world y: grasp z (approach) = world +x, y (closing) = world +y.
  VgnVoxelGrasp vg;
  vg.index = VoxelIndex(10, 20, 12);
  const Eigen::Quaternionf q(
      Eigen::AngleAxisf(static_cast<float>(std::acos(-1.0) / 2), Eigen::Vector3f::UnitY()));
  vg.quaternion = Eigen::Vector4f(q.x(), q.y(), q.z(), q.w());
  vg.width_voxels = 4.0f;
  vg.quality = 0.95f;
  const Grasp g = vgn_to_grasp(vg, config().grid(), VgnOptions());
  EXPECT_TRUE(g.approach().isApprox(Vector3d(1, 0, 0), 1e-6));
  EXPECT_TRUE(g.closing().isApprox(Vector3d(0, 1, 0), 1e-6));
  const Vector3d p_vgn =
      config().grid().origin() + Vector3d(10, 20, 12) * config().grid().voxel_size();
  EXPECT_TRUE(g.position().isApprox(p_vgn + Vector3d(0.0384, 0, 0), 1e-6));
}

TEST(VgnFrame, MaterialAndWidthLimitsRemoveThePeak) {
  const VoxelIndex peak(20, 20, 20);
  const VgnOptions options;
  // All observed material: no voxel is within two steps of free space.
  EXPECT_TRUE(vgn_select(vgn_process(std::vector<float>(kVoxels, 0.3f), one_peak(peak, 1.0f, 6.0f),
                                     options),
                         options)
                  .empty());
  // Unobserved voxels (0) next to free space stay valid; two steps away they do not.
  std::vector<float> grid(kVoxels, 0.0f);
  const GridSpec& spec = config().grid();
  grid[spec.linear(VoxelIndex(20, 20, 22))] = 0.9f;  // free two voxels above the peak
  EXPECT_EQ(vgn_select(vgn_process(grid, one_peak(peak, 1.0f, 6.0f), options), options).size(), 1u);
  grid[spec.linear(VoxelIndex(20, 20, 21))] = 0.3f;  // material between them: the peak is cut off
  const auto around = vgn_select(vgn_process(grid, one_peak(peak, 1.0f, 6.0f), options), options);
  EXPECT_EQ(around.size(), 4u);  // the four voxels beside the material voxel, two steps from free
  for (const auto& g : around) {
    EXPECT_NE(g.index, peak);
    EXPECT_EQ((g.index - VoxelIndex(20, 20, 22)).cwiseAbs().sum(), 2) << g.index.transpose();
    EXPECT_EQ(g.index.z(), 21);
  }
  // Widths outside [1.33, 9.33] voxels.
  const std::vector<float> free_space(kVoxels, 0.9f);
  EXPECT_TRUE(
      vgn_select(vgn_process(free_space, one_peak(peak, 1.0f, 1.2f), options), options).empty());
  EXPECT_TRUE(
      vgn_select(vgn_process(free_space, one_peak(peak, 1.0f, 9.5f), options), options).empty());
}

TEST(VgnFrame, ProcessRejectsMismatchedVolumes) {
  EXPECT_THROW(vgn_process(std::vector<float>(10), VgnVolumes::zeros(kN), VgnOptions()),
               InputError);
  VgnOptions bad;
  bad.quality_threshold = 1.5;
  EXPECT_THROW(bad.validate(), ConfigError);
}

// -------------------------------------------------------------------------------------------------
// Detector and registry.

TEST(VgnDetector, RegistryCreatesVgnFromConfigAndDetects) {
  SKIP_WITHOUT_TORCH();
  register_builtin_grasp_detectors();
  Config c;
  apply_override(&c, "grasp.detector=vgn");
  apply_override(&c, "grasp.vgn_model=" + kFixtures + "/weights.pt");
  EXPECT_EQ(c.grasp.vgn_model, kFixtures + "/weights.pt");
  auto det = make_grasp_detector(c.grasp.detector, c.grasp);
  EXPECT_EQ(det->name(), "vgn");
  const auto* vgn = dynamic_cast<const VgnDetector*>(det.get());
  ASSERT_NE(vgn, nullptr);
  EXPECT_DOUBLE_EQ(vgn->options().quality_threshold, c.grasp.quality_threshold);

  const std::vector<Grasp> grasps = det->detect(real_tsdf());
  EXPECT_FALSE(grasps.empty());  // the fixture's heads are biased to predict keepable grasps
  const auto bounds = real_tsdf().grid().bounds();
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    const Grasp& g = grasps[i];
    if (i > 0) {
      EXPECT_GE(grasps[i - 1].quality, g.quality);
    }
    EXPECT_GE(g.quality, c.grasp.quality_threshold);
    EXPECT_LE(g.quality, 1.0);
    EXPECT_TRUE(g.pose.linear().isUnitary(1e-9));
    EXPECT_TRUE(bounds.contains(g.position() - 0.0384 * g.approach()));
    EXPECT_GE(g.width, 1.33 * 0.0075 - 1e-9);
    EXPECT_LE(g.width, 9.33 * 0.0075 + 1e-9);
  }
}

TEST(VgnDetector, RegistryWithoutAModelExplains) {
  register_builtin_grasp_detectors();
  GraspConfig g;
  g.detector = "vgn";
  const std::string e = error_of([&] { make_grasp_detector("vgn", g); });
  if (vgn_available()) {
    EXPECT_NE(e.find("grasp.vgn_model"), std::string::npos) << e;
    g.vgn_model = "/nonexistent/vgn_conv.pt";
    EXPECT_NE(error_of([&] { make_grasp_detector("vgn", g); }).find("/nonexistent/vgn_conv.pt"),
              std::string::npos);
  } else {
    EXPECT_NE(e.find("LibTorch"), std::string::npos) << e;
  }
  EXPECT_THROW(make_grasp_detector("vgn", g), NotFoundError);
}

TEST(VgnConfig, ModelPathParsesPrintsAndMayBeEmpty) {
  const Config c = parse_config("grasp:\n  detector: vgn\n  vgn_model: /data/vgn conv.pt\n");
  EXPECT_EQ(c.grasp.vgn_model, "/data/vgn conv.pt");
  EXPECT_EQ(parse_config(to_yaml(c)).grasp.vgn_model, "/data/vgn conv.pt");
  EXPECT_EQ(parse_config("grasp:\n  vgn_model:\n").grasp.vgn_model, "");
  EXPECT_EQ(Config().grasp.vgn_model, "");
  EXPECT_EQ(parse_config(to_yaml(Config())).grasp.vgn_model, "");
}

}  // namespace
}  // namespace nbvgrasp::grasp
