// Bad-input regressions of every user-fed loader (docs/RELIABILITY.md). Each case here was found by
// a libFuzzer target of tests/fuzz or is one of the bad-input classes (truncated, wrong
// types, NaN/inf, huge sizes, empty or non-manifold meshes). A loader must reject bad input with an
// nbvgrasp error naming the file and the field or line, never crash, hang or allocate without
// bound.

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "nbvgrasp/calib/calibration_io.hpp"
#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/triangle_mesh.hpp"
#include "nbvgrasp/eval/mesh_preparation.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/records/report.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
namespace {

namespace fs = std::filesystem;

fs::path scratch_dir() {
  static const fs::path dir = [] {
    const fs::path d =
        fs::temp_directory_path() / ("nbvgrasp_loader_robustness_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

std::string write_file(const std::string& name, const std::string& bytes) {
  const fs::path p = scratch_dir() / name;
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return p.string();
}

template <class T>
std::string le_bytes(T value) {
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &value, sizeof(T));
  return s;
}

// Runs `load`, expects an nbvgrasp error of type E whose message contains every one of `parts`.
template <class E = InputError>
void expect_rejected(const std::function<void()>& load, const std::vector<std::string>& parts) {
  try {
    load();
  } catch (const E& e) {
    const std::string msg = e.what();
    for (const auto& part : parts)
      EXPECT_NE(msg.find(part), std::string::npos) << "'" << part << "' not in: " << msg;
    return;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw a non-nbvgrasp or unexpected exception: " << e.what();
    return;
  }
  ADD_FAILURE() << "accepted bad input";
}

// ---- PLY -------------------------------------------------------------------------------------

std::string binary_tetra_header(const std::string& index_type, std::size_t vertices = 4,
                                std::size_t faces = 4) {
  return "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
         std::to_string(faces) + "\nproperty list uchar " + index_type +
         " vertex_indices\nend_header\n";
}

std::string tetra_vertices() {
  std::string s;
  const double v[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const auto& p : v)
    for (double x : p) s += le_bytes(x);
  return s;
}

std::string uint_face(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  return le_bytes<std::uint8_t>(3) + le_bytes(a) + le_bytes(b) + le_bytes(c);
}

TEST(PlyLoader, AcceptsAValidBinaryTetrahedron) {
  const std::string path =
      write_file("ok.ply", binary_tetra_header("uint") + tetra_vertices() + uint_face(0, 2, 1) +
                               uint_face(0, 1, 3) + uint_face(0, 3, 2) + uint_face(1, 2, 3));
  const TriangleMesh mesh = read_ply(path);
  EXPECT_EQ(mesh.vertices.size(), 4u);
  EXPECT_EQ(mesh.faces.size(), 4u);
  EXPECT_TRUE(analyze_topology(mesh).valid());
}

// libFuzzer finding (fuzz_mesh_ply, first seconds): a uint32 index above INT_MAX was cast to int
// (undefined behaviour, UBSan float-cast-overflow).
TEST(PlyLoader, RejectsAnIndexBeyondIntBeforeTheCast) {
  const std::string path =
      write_file("big_index.ply", binary_tetra_header("uint", 4, 1) + tetra_vertices() +
                                      uint_face(0, 4278190080u, 1));
  expect_rejected([&] { read_ply(path); }, {"big_index.ply", "face 0", "vertex_indices"});
}

TEST(PlyLoader, RejectsANanOrFractionalFloatIndex) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty double x\n"
      "property double y\nproperty double z\nelement face 1\n"
      "property list uchar float vertex_indices\nend_header\n";
  for (float bad : {std::nanf(""), 1.5f, -1.0f, 1e30f}) {
    const std::string path =
        write_file("float_index.ply", header + tetra_vertices() + le_bytes<std::uint8_t>(3) +
                                          le_bytes(0.0f) + le_bytes(bad) + le_bytes(2.0f));
    expect_rejected([&] { read_ply(path); }, {"float_index.ply", "face 0"});
  }
}

// A header announcing 50 million vertices used to reserve 1.2 GB before reading a single one.
TEST(PlyLoader, RejectsAHugeAnnouncedCountWithoutAllocating) {
  const std::string path =
      write_file("huge.ply", binary_tetra_header("int", 50'000'000, 1) + tetra_vertices());
  expect_rejected([&] { read_ply(path); }, {"huge.ply", "more elements than the file holds"});
}

TEST(PlyLoader, RejectsACountBeyondTheLimitOrNotANumber) {
  for (const std::string count : {"50000001", "abc", "-4", "4x", "1e3", "99999999999999999999"}) {
    const std::string path =
        write_file("count.ply", "ply\nformat ascii 1.0\nelement vertex " + count +
                                    "\nproperty float x\nend_header\n");
    expect_rejected([&] { read_ply(path); }, {"count.ply", "element"});
  }
}

TEST(PlyLoader, RejectsATruncatedBody) {
  const std::string full = binary_tetra_header("uint") + tetra_vertices() + uint_face(0, 2, 1) +
                           uint_face(0, 1, 3) + uint_face(0, 3, 2) + uint_face(1, 2, 3);
  for (std::size_t cut : {full.size() - 1, full.size() - 13, full.size() - 60}) {
    const std::string path = write_file("truncated.ply", full.substr(0, cut));
    expect_rejected([&] { read_ply(path); }, {"truncated.ply"});
  }
  const std::string header_only =
      write_file("no_end.ply", "ply\nformat ascii 1.0\nelement vertex 3\n");
  expect_rejected([&] { read_ply(header_only); }, {"no_end.ply", "end_header"});
}

TEST(PlyLoader, RejectsNonFiniteVertices) {
  std::string verts = tetra_vertices();
  const double inf = std::numeric_limits<double>::infinity();
  std::memcpy(verts.data() + 8 * 4, &inf, 8);  // vertex 1, x
  const std::string path =
      write_file("inf.ply", binary_tetra_header("uint", 4, 1) + verts + uint_face(0, 1, 2));
  expect_rejected([&] { read_ply(path); }, {"inf.ply", "vertex 1", "not finite"});
  const std::string ascii = write_file("nan_ascii.ply",
                                       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                       "property float y\nproperty float z\nelement face 1\n"
                                       "property list uchar int vertex_indices\nend_header\n"
                                       "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n");
  expect_rejected([&] { read_ply(ascii); }, {"nan_ascii.ply"});
}

TEST(PlyLoader, RejectsAnEmptyMesh) {
  const std::string path =
      write_file("empty.ply", binary_tetra_header("uint", 4, 0) + tetra_vertices());
  expect_rejected([&] { read_ply(path); }, {"empty.ply", "no faces"});
  const std::string nothing = write_file("nothing.ply", "");
  expect_rejected([&] { read_ply(nothing); }, {"nothing.ply"});
}

TEST(PlyLoader, RejectsAPropertyWithoutAName) {
  const std::string path = write_file("noname.ply",
                                      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float\n"
                                      "end_header\n0\n");
  expect_rejected([&] { read_ply(path); }, {"noname.ply", "property"});
}

// ---- OBJ -------------------------------------------------------------------------------------

const char* kTetraObj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";

TEST(ObjLoader, RejectsIndexZeroAndIndicesBeforeTheFirstVertexWithTheLine) {
  for (const std::string face :
       {"f 0 1 2\n", "f -5 -1 -2\n", "f 1 2 99999999999\n", "f 1 2 -99999999999\n"}) {
    const std::string path =
        write_file("bad_index.obj", std::string(kTetraObj) + "# face\n" + face);
    expect_rejected([&] { read_obj(path); }, {"bad_index.obj:6", "face index"});
  }
}

TEST(ObjLoader, RejectsGarbageIndicesAndShortVertices) {
  const std::string garbage = write_file("garbage.obj", std::string(kTetraObj) + "f 1 2x 3\n");
  expect_rejected([&] { read_obj(garbage); }, {"garbage.obj:5", "bad face index '2x'"});
  const std::string short_v = write_file("short.obj", "v 0 0\n");
  expect_rejected([&] { read_obj(short_v); }, {"short.obj:1", "vertex needs 3 numbers"});
  const std::string nan_v = write_file("nan.obj", "v 0 nan 0\n");
  expect_rejected([&] { read_obj(nan_v); }, {"nan.obj:1"});
  const std::string overflow = write_file("overflow.obj", "v 0 1e999 0\n");
  expect_rejected([&] { read_obj(overflow); }, {"overflow.obj:1"});
}

TEST(ObjLoader, RejectsAForwardIndexThatNeverAppearsAndAnEmptyFile) {
  const std::string path = write_file("forward.obj", std::string(kTetraObj) + "f 1 2 9\n");
  expect_rejected([&] { read_obj(path); }, {"forward.obj", "refers to vertex 8"});
  const std::string empty = write_file("empty.obj", "# nothing\n");
  expect_rejected([&] { read_obj(empty); }, {"empty.obj", "no faces"});
}

// Non-manifold meshes load (they are valid files) and are reported by the topology check that
// `objects check` and the catalog preparation apply.
TEST(ObjLoader, NonManifoldMeshLoadsAndIsReportedByTheTopologyCheck) {
  const std::string path =
      write_file("fin.obj", std::string(kTetraObj) + "v 1 1 1\n" +
                                "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\nf 2 3 5\n");
  const TriangleMesh mesh = read_obj(path);
  const MeshTopology topo = analyze_topology(mesh);
  EXPECT_FALSE(topo.valid());
  EXPECT_GT(topo.nonmanifold_edges, 0u);
  EXPECT_FALSE(topo.describe().empty());
}

// ---- NumPy grids (`eval --map`) ---------------------------------------------------------------

std::string npy_file(const std::string& shape, std::size_t data_bytes) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + shape + "), }";
  header += std::string(63 - (10 + header.size()) % 64, ' ') + "\n";
  const auto len = static_cast<std::uint16_t>(header.size());
  return std::string("\x93NUMPY\x01\x00", 8) + le_bytes(len) + header +
         std::string(data_bytes, '\0');
}

TEST(NpyLoader, AcceptsAValidGridAndRejectsATruncatedOne) {
  std::vector<std::size_t> shape;
  EXPECT_EQ(read_npy<float>(write_file("ok.npy", npy_file("2, 3, 4", 96)), &shape).size(), 24u);
  EXPECT_EQ(shape, (std::vector<std::size_t>{2, 3, 4}));
  expect_rejected(
      [&] { read_npy<float>(write_file("short.npy", npy_file("2, 3, 4", 95)), &shape); },
      {"short.npy", "truncated"});
}

// Found by reading the loader: (2^32, 2^32, 1) wrapped the element count around to 0 and passed
// the size check, so the caller got an empty array with a huge shape; a large valid shape was
// allocated (up to 8 GiB) before the data was found missing.
TEST(NpyLoader, RejectsShapesThatOverflowOrExceedTheFile) {
  std::vector<std::size_t> shape;
  expect_rejected(
      [&] {
        read_npy<float>(write_file("wrap.npy", npy_file("4294967296, 4294967296, 1", 0)), &shape);
      },
      {"wrap.npy", "too large"});
  expect_rejected(
      [&] { read_npy<float>(write_file("big.npy", npy_file("1024, 1024, 1024", 16)), &shape); },
      {"big.npy", "truncated", "4294967296 bytes"});
  for (const std::string bad : {"abc, 2", "99999999999999999999, 1", "-1, 2"})
    expect_rejected([&] { read_npy<float>(write_file("dim.npy", npy_file(bad, 0)), &shape); },
                    {"dim.npy", "bad dimension"});
}

// ---- scene JSON ------------------------------------------------------------------------------

const ObjectCatalog& catalog() {
  static const ObjectCatalog c = ObjectCatalog::load(default_data_dir() + "/objects/catalog.json");
  return c;
}

std::string scene_with_position(const std::string& position) {
  return R"({"objects": [{"id": "013_apple", "pose": {"position": )" + position +
         R"(, "quaternion": [0, 0, 0, 1]}}]})";
}

TEST(SceneLoader, AcceptsAMinimalScene) {
  const std::string path = write_file("ok_scene.json", scene_with_position("[0.5, 0, 0.05]"));
  const sim::Scene s = sim::load_scene(path, catalog());
  EXPECT_EQ(s.objects.size(), 1u);
}

// libFuzzer finding (fuzz_scene, a seed): 1e400 made nlohmann::json throw out_of_range, which
// escaped as a non-nbvgrasp error (only parse_error was caught).
TEST(SceneLoader, NumberOverflowIsAnInputErrorNamingTheFile) {
  const std::string path =
      write_file("overflow_scene.json", scene_with_position("[0.5, 1e400, 0.05]"));
  expect_rejected([&] { sim::load_scene(path, catalog()); },
                  {"overflow_scene.json", "invalid JSON"});
}

TEST(SceneLoader, NanAndInfinityNameTheField) {
  for (const std::string bad : {"NaN", "Infinity", "-Infinity"}) {
    const std::string path =
        write_file("nan_scene.json", scene_with_position("[0.5, " + bad + ", 0.05]"));
    expect_rejected([&] { sim::load_scene(path, catalog()); },
                    {"nan_scene.json", "objects[0].pose.position[1]"});
  }
}

TEST(SceneLoader, RejectsDeepNestingWithoutRecursingIntoIt) {
  const std::string deep =
      "{\"format\": " + std::string(20000, '[') + std::string(20000, ']') + ", \"objects\": []}";
  const std::string path = write_file("deep_scene.json", deep);
  expect_rejected([&] { sim::load_scene(path, catalog()); }, {"deep_scene.json", "nested deeper"});
}

TEST(SceneLoader, RejectsTruncationAndWrongTypes) {
  const std::string full = scene_with_position("[0.5, 0, 0.05]");
  const std::string cut = write_file("cut_scene.json", full.substr(0, full.size() / 2));
  expect_rejected([&] { sim::load_scene(cut, catalog()); }, {"cut_scene.json", "invalid JSON"});
  const std::string wrong_id =
      write_file("id_scene.json", R"({"objects": [{"id": 13, "pose": {}}]})");
  expect_rejected([&] { sim::load_scene(wrong_id, catalog()); },
                  {"id_scene.json", "objects[0].id"});
  const std::string wrong_target =
      write_file("target_scene.json", R"({"objects": [], "target_index": "0"})");
  expect_rejected([&] { sim::load_scene(wrong_target, catalog()); },
                  {"target_scene.json", "target_index"});
  const std::string big_target =
      write_file("big_target.json", R"({"objects": [], "target_index": 1e18})");
  expect_rejected([&] { sim::load_scene(big_target, catalog()); },
                  {"big_target.json", "target_index"});
}

// Same bug class as the scene's, found by reading the other JSON loaders: catalog.json and the
// objects.json of `objects prepare` caught only parse_error.
TEST(CatalogLoaders, NumberOverflowIsAnInputErrorNamingTheFile) {
  fs::create_directories(scratch_dir() / "raw");
  const std::string catalog_path =
      write_file("catalog.json", R"({"objects": [{"id": "a", "mass": 1e400}]})");
  expect_rejected([&] { ObjectCatalog::load(catalog_path); }, {"catalog.json", "invalid JSON"});
  write_file("raw/objects.json", R"([{"id": "a", "mass_kg": 1e400}])");
  expect_rejected([&] { eval::read_raw_object_list((scratch_dir() / "raw").string()); },
                  {"objects.json", "invalid JSON"});
}

// ---- YAML configuration ----------------------------------------------------------------------

// Found while writing fuzz_config: a list used as a key made yaml-cpp throw TypedBadConversion (not
// an nbvgrasp error).
TEST(ConfigLoader, RejectsNonScalarKeys) {
  expect_rejected<ConfigError>([] { parse_config("? [a, b]\n: 1\n", "cfg.yaml"); },
                               {"cfg.yaml", "plain keys"});
  expect_rejected<ConfigError>([] { parse_config("planner:\n  ? {x: 1}\n  : 2\n", "cfg.yaml"); },
                               {"cfg.yaml", "planner", "plain keys"});
}

TEST(ConfigLoader, RejectsRepeatedKeysInsteadOfPickingOne) {
  expect_rejected<ConfigError>(
      [] { parse_config("planner:\n  alpha: 0.2\n  alpha: 0.9\n", "dup.yaml"); },
      {"dup.yaml", "planner.alpha", "twice", "line 3"});
  expect_rejected<ConfigError>(
      [] { parse_config("planner: {alpha: 0.2}\nplanner: {alpha: 0.9}\n", "dup.yaml"); },
      {"dup.yaml", "section 'planner'", "twice"});
}

TEST(ConfigLoader, RejectsNonFiniteWrongTypesAndTruncation) {
  expect_rejected<ConfigError>([] { parse_config("planner:\n  alpha: .nan\n", "c.yaml"); },
                               {"c.yaml", "planner.alpha", "finite"});
  expect_rejected<ConfigError>([] { parse_config("camera:\n  fx: .inf\n", "c.yaml"); },
                               {"c.yaml", "camera.fx"});
  expect_rejected<ConfigError>([] { parse_config("tsdf:\n  resolution: [40]\n", "c.yaml"); },
                               {"c.yaml", "tsdf.resolution", "integer"});
  expect_rejected<ConfigError>([] { parse_config("tsdf:\n  resolution: 99999999999\n", "c.yaml"); },
                               {"c.yaml", "tsdf.resolution"});
  expect_rejected<ConfigError>([] { parse_config("planner:\n  alpha: [0.5\n", "c.yaml"); },
                               {"c.yaml", "invalid YAML", "line"});
}

// Found by the fuzz_config round-trip invariant: to_yaml wrote strings unquoted, so "a: b", "x #y"
// or "~" did not read back (a --set of any key re-reads to_yaml's text, so it failed too).
TEST(ConfigLoader, ToYamlRoundTripsStringsThatNeedQuotes) {
  for (const std::string name : {"a: b", "x #y", "~", "null", "-dash", "[list]", "tab\there",
                                 "quote\"d", "back\\slash", "caf\xc3\xa9", "semantic"}) {
    Config c;
    c.planner.policy = name;
    const Config back = parse_config(to_yaml(c), "round trip");
    EXPECT_EQ(back.planner.policy, name);
    Config over = c;
    apply_override(&over, "planner.alpha=0.25");  // re-reads to_yaml of the whole configuration
    EXPECT_EQ(over.planner.policy, name);
  }
  EXPECT_NE(to_yaml(Config()).find("policy: semantic\n"),
            std::string::npos);  // plain names stay plain
}

TEST(ConfigLoader, RejectsDeepNesting) {
  const std::string deep =
      "planner:\n  alpha: " + std::string(10000, '[') + std::string(10000, ']') + "\n";
  expect_rejected<ConfigError>([&] { parse_config(deep, "deep.yaml"); }, {"deep.yaml"});
}

// ---- calibration recordings ------------------------------------------------------------------

const char* kCamera =
    "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [384.2, 0, "
    "319.5, 0, 384.2, "
    "236.4, 0, 0, 1]}\ndistortion_model: plumb_bob\ndistortion_coefficients: {rows: 1, cols: 5, "
    "data: [0, 0, 0, "
    "0, 0]}\n";

TEST(CalibLoaders, CameraYamlRejectsHugeImagesAndNonFiniteValues) {
  std::string huge = kCamera;
  huge.replace(huge.find("640"), 3, "2000000000");
  const std::string huge_path = write_file("camera_huge.yaml", huge);
  expect_rejected([&] { calib::load_camera_yaml(huge_path); }, {"camera_huge.yaml", "image size"});
  std::string nan = kCamera;
  nan.replace(nan.find("384.2"), 5, ".nan");
  const std::string nan_path = write_file("camera_nan.yaml", nan);
  expect_rejected([&] { calib::load_camera_yaml(nan_path); }, {"camera_nan.yaml", "fx"});
  const std::string cut_path = write_file("camera_cut.yaml", std::string(kCamera).substr(0, 60));
  expect_rejected([&] { calib::load_camera_yaml(cut_path); }, {"camera_cut.yaml"});
}

const char* kCalib =
    "format: nbvgrasp-camera-calibration-1\n"
    "T_flange_camera: {position: [0, 0, 0.06], quaternion_xyzw: [0, 0, 0, 1]}\n"
    "T_base_board: {position: [0.36, 0.1, 0], quaternion_xyzw: [1, 0, 0, 0]}\n"
    "intrinsics_refined: false\n";

// Found while writing fuzz_calib_yaml: `residuals: 5` made yaml-cpp throw BadSubscript out of
// load_camera_calibration.
TEST(CalibLoaders, CalibYamlRejectsAScalarWhereAMapBelongs) {
  const std::string ok =
      write_file("calib_ok.yaml", std::string(kCalib) + "residuals: {rms_px: 0.5}\n");
  EXPECT_DOUBLE_EQ(calib::load_camera_calibration(ok).rms_px, 0.5);
  const std::string bad = write_file("calib_bad.yaml", std::string(kCalib) + "residuals: 5\n");
  expect_rejected([&] { calib::load_camera_calibration(bad); }, {"calib_bad.yaml", "residuals"});
}

TEST(CalibLoaders, PosesCsvNamesTheLineOfNanTruncatedAndUnsafeRows) {
  const std::string header = "frame,x,y,z,qx,qy,qz,qw\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"000,0.5,nan,0.3,0,0,0,1\n", "not finite"},
      {"000,0.5,0,0.3,0,0,0,inf\n", "not finite"},
      {"000,0.5,0,0.3,0,0\n", "expected 8 comma-separated fields"},
      {"000,0.5,0,0.3,0,0,0,x1\n", "'x1' is not a number"},
      {"../x,0.5,0,0.3,0,0,0,1\n", "frame id"},
      {"000,0.5,0,0.3,0,0,0,2\n", "norm"},
  };
  for (const auto& [row, problem] : cases) {
    const std::string path = write_file("poses.csv", header + row);
    expect_rejected([&] { calib::load_poses_csv(path); }, {"poses.csv:2", problem});
  }
  const std::string dup =
      write_file("poses.csv", header + "000,0.5,0,0.3,0,0,0,1\n000,0.4,0,0.3,0,0,0,1\n");
  expect_rejected([&] { calib::load_poses_csv(dup); }, {"poses.csv:3", "duplicate frame id '000'"});
}

// ---- detection files -------------------------------------------------------------------------

// PNG with only a valid signature and IHDR of the given size (enough for the header check).
std::string png_header(std::uint32_t w, std::uint32_t h) {
  std::string s = "\x89PNG\r\n\x1a\n";
  s += std::string("\0\0\0\x0dIHDR", 8);
  for (std::uint32_t v : {w, h})
    for (int shift : {24, 16, 8, 0}) s += static_cast<char>((v >> shift) & 0xff);
  s += std::string("\x08\0\0\0\0", 5);
  return s;
}

TEST(DetectionsLoader, RejectsAHugeOrMissizedMaskBeforeDecodingIt) {
  write_file("huge_mask.png", png_header(100000, 100000));
  const std::string json =
      write_file("huge.detections.json",
                 R"([{"class": "apple", "confidence": 0.5, "mask": "huge_mask.png"}])");
  expect_rejected([&] { perception::read_detections_file(json, 0, 0); },
                  {"huge_mask.png", "at most"});
  expect_rejected([&] { perception::read_detections_file(json, 640, 480); },
                  {"huge.detections.json", "detection 0", "expected 640x480"});
}

TEST(DetectionsLoader, RejectsAMaskThatIsNotAPng) {
  write_file("not_png.png", "P5\n4 4\n255\n0123456789abcdef");
  const std::string json =
      write_file("notpng.detections.json",
                 R"([{"class": "apple", "confidence": 0.5, "mask": "not_png.png"}])");
  expect_rejected([&] { perception::read_detections_file(json, 4, 4); },
                  {"notpng.detections.json", "not a PNG"});
}

TEST(DetectionsLoader, RejectsWrongTypesAndTruncation) {
  const std::string conf = write_file(
      "conf.detections.json", R"([{"class": "apple", "confidence": "high", "mask": "m.png"}])");
  expect_rejected([&] { perception::read_detections_file(conf); },
                  {"conf.detections.json", "detection 0", "confidence"});
  const std::string cut = write_file("cut.detections.json", R"([{"class": "apple", "confid)");
  expect_rejected([&] { perception::read_detections_file(cut); },
                  {"cut.detections.json", "not valid JSON"});
  const std::string big = write_file(
      "big.detections.json", R"([{"class": "apple", "confidence": 1e400, "mask": "m.png"}])");
  expect_rejected([&] { perception::read_detections_file(big); }, {"big.detections.json"});
}

// ---- results JSONL (nbvgrasp report) ----------------------------------------------------------

// A record with the fields the report needs; `extra` goes first ("\"key\": \"k1\", ").
std::string record(const std::string& extra = "") {
  return "{" + extra +
         R"("policy": "random", "outcome": "success", "views": 2, "timing": {"search_time": 1.5}})";
}
const std::string kRecord = record(R"("key": "k1", )");

// Found while writing fuzz_results_jsonl: a non-string "experiment" (or key, backend, message, ...)
// made json::value() throw a json::type_error that named neither the file nor the field.
TEST(ReportLoader, RejectsNonStringOptionalFieldsNamingTheLine) {
  for (const std::string field :
       {"experiment", "key", "backend", "outcome_type", "message", "scene"}) {
    const std::string path = write_file(
        "typed.jsonl", record(R"("key": "k0", )") + "\n" + record("\"" + field + "\": 7, ") + "\n");
    expect_rejected([&] { records::build_report({path}); },
                    {"typed.jsonl:2", field, "expected a string"});
  }
}

TEST(ReportLoader, RejectsDeepNestingAndNamesTheLine) {
  const std::string deep = R"({"policy": "random", "outcome": "error", "sweep": {"a": )" +
                           std::string(5000, '[') + std::string(5000, ']') + "}}";
  const std::string path = write_file("deep.jsonl", deep + "\n" + kRecord + "\n");
  expect_rejected([&] { records::build_report({path}); }, {"deep.jsonl:1", "nested deeper"});
}

TEST(ReportLoader, TornLastLineIsSkippedAndAnInvalidMiddleLineNamed) {
  const std::string torn = write_file("torn.jsonl", kRecord + "\n" + kRecord.substr(0, 20));
  const records::Report r = records::build_report({torn});
  EXPECT_EQ(r.records, 1u);
  ASSERT_EQ(r.warnings.size(), 1u);
  const std::string bad = write_file("bad.jsonl", kRecord.substr(0, 20) + "\n" + kRecord + "\n");
  expect_rejected([&] { records::build_report({bad}); }, {"bad.jsonl:1"});
  const std::string missing =
      write_file("missing.jsonl", R"({"policy": "random", "outcome": "success"})"
                                  "\n");
  expect_rejected([&] { records::build_report({missing}); }, {"missing.jsonl:1", "views"});
}

}  // namespace
}  // namespace nbvgrasp
