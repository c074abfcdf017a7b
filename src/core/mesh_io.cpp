#include "nbvgrasp/core/mesh_io.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp {
namespace {

// Guards against headers that announce absurd element counts before any allocation happens.
constexpr std::size_t kMaxElements = 50'000'000;

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

PlyType parse_type(const std::string& name, const std::string& path) {
  if (name == "char" || name == "int8") return PlyType::kInt8;
  if (name == "uchar" || name == "uint8") return PlyType::kUint8;
  if (name == "short" || name == "int16") return PlyType::kInt16;
  if (name == "ushort" || name == "uint16") return PlyType::kUint16;
  if (name == "int" || name == "int32") return PlyType::kInt32;
  if (name == "uint" || name == "uint32") return PlyType::kUint32;
  if (name == "float" || name == "float32") return PlyType::kFloat32;
  if (name == "double" || name == "float64") return PlyType::kFloat64;
  throw InputError(path + ": unknown PLY property type '" + name + "'");
}

std::size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

double read_binary(std::istream& in, PlyType t, const std::string& path) {
  char buf[8];
  in.read(buf, static_cast<std::streamsize>(type_size(t)));
  if (!in) throw InputError(path + ": PLY body is truncated");
  switch (t) {
    case PlyType::kInt8: {
      std::int8_t v;
      std::memcpy(&v, buf, 1);
      return v;
    }
    case PlyType::kUint8: {
      std::uint8_t v;
      std::memcpy(&v, buf, 1);
      return v;
    }
    case PlyType::kInt16: {
      std::int16_t v;
      std::memcpy(&v, buf, 2);
      return v;
    }
    case PlyType::kUint16: {
      std::uint16_t v;
      std::memcpy(&v, buf, 2);
      return v;
    }
    case PlyType::kInt32: {
      std::int32_t v;
      std::memcpy(&v, buf, 4);
      return v;
    }
    case PlyType::kUint32: {
      std::uint32_t v;
      std::memcpy(&v, buf, 4);
      return v;
    }
    case PlyType::kFloat32: {
      float v;
      std::memcpy(&v, buf, 4);
      return v;
    }
    case PlyType::kFloat64: {
      double v;
      std::memcpy(&v, buf, 8);
      return v;
    }
  }
  return 0;
}

double read_ascii(std::istream& in, const std::string& path) {
  double v;
  if (!(in >> v)) throw InputError(path + ": PLY body is truncated or has a non-numeric value");
  return v;
}

void add_polygon(TriangleMesh* mesh, const std::vector<int>& poly, const std::string& path,
                 std::size_t face_index) {
  if (poly.size() < 3)
    throw InputError(path + ": face " + std::to_string(face_index) + " has fewer than 3 vertices");
  for (std::size_t i = 1; i + 1 < poly.size(); ++i)
    mesh->faces.push_back({poly[0], poly[i], poly[i + 1]});
}

void check_indices(const TriangleMesh& mesh, const std::string& path) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (int i : mesh.faces[f])
      if (i < 0 || i >= n)
        throw InputError(path + ": face " + std::to_string(f) + " refers to vertex " +
                         std::to_string(i) + " but there are " + std::to_string(n) + " vertices");
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    if (!mesh.vertices[v].allFinite())
      throw InputError(path + ": vertex " + std::to_string(v) + " is not finite");
}

}  // namespace

TriangleMesh read_ply(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open mesh file");
  std::string line;
  std::getline(in, line);
  if (line.rfind("ply", 0) != 0) throw InputError(path + ": not a PLY file (missing 'ply' magic)");
  std::string format;
  std::vector<PlyElement> elements;
  while (true) {
    if (!std::getline(in, line)) throw InputError(path + ": PLY header has no end_header");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "end_header") break;
    if (word == "format") {
      ls >> format;
    } else if (word == "element") {
      PlyElement e;
      std::string count_text, rest;
      ls >> e.name >> count_text;
      const bool digits = !count_text.empty() && count_text.size() <= 12 &&
                          count_text.find_first_not_of("0123456789") == std::string::npos;
      if (!digits || (ls >> rest) || std::stoull(count_text) > kMaxElements)
        throw InputError(path + ": PLY header line '" + line +
                         "': expected 'element <name> <count>' with a count of 0.." +
                         std::to_string(kMaxElements));
      e.count = static_cast<std::size_t>(std::stoull(count_text));
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw InputError(path + ": PLY property before any element");
      PlyProperty p;
      std::string type;
      ls >> type;
      if (type == "list") {
        std::string ct, it;
        ls >> ct >> it >> p.name;
        if (p.name.empty())
          throw InputError(path + ": PLY header line '" + line +
                           "': expected 'property list <count type> <type> <name>'");
        p.is_list = true;
        p.count_type = parse_type(ct, path);
        p.type = parse_type(it, path);
      } else {
        p.type = parse_type(type, path);
        ls >> p.name;
        if (p.name.empty())
          throw InputError(path + ": PLY header line '" + line +
                           "': expected 'property <type> <name>'");
      }
      elements.back().properties.push_back(p);
    }
  }
  const bool binary = format == "binary_little_endian";
  if (!binary && format != "ascii")
    throw InputError(path + ": unsupported PLY format '" + format +
                     "' (ascii or binary_little_endian)");

  // Every element needs at least one byte per scalar (binary) or two characters per value (ASCII),
  // so a header announcing more elements than the body can hold is rejected before anything is
  // reserved.
  const std::streampos body_start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff body_bytes = in.tellg() - body_start;
  in.seekg(body_start);
  if (!in || body_bytes < 0) throw InputError(path + ": cannot read the PLY body");
  {
    double needed = 0;  // lower bound in bytes
    for (const auto& e : elements) {
      double per_row = 0;
      for (const auto& p : e.properties)
        per_row += binary ? static_cast<double>(type_size(p.is_list ? p.count_type : p.type)) : 2.0;
      needed += per_row * static_cast<double>(e.count);
    }
    if (needed > static_cast<double>(body_bytes) + 1)
      throw InputError(path +
                       ": PLY header announces more elements than the file holds (at least " +
                       std::to_string(static_cast<long long>(needed)) + " bytes needed, " +
                       std::to_string(body_bytes) + " present): truncated file?");
  }

  TriangleMesh mesh;
  for (const auto& e : elements) {
    auto read_value = [&](PlyType t) {
      return binary ? read_binary(in, t, path) : read_ascii(in, path);
    };
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, iface = -1;
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const auto& n = e.properties[i].name;
      if (n == "x") ix = static_cast<int>(i);
      if (n == "y") iy = static_cast<int>(i);
      if (n == "z") iz = static_cast<int>(i);
      if (n == "vertex_indices" || n == "vertex_index") iface = static_cast<int>(i);
    }
    if (is_vertex && (ix < 0 || iy < 0 || iz < 0))
      throw InputError(path + ": PLY vertex element lacks x, y or z");
    if (is_face && iface < 0) throw InputError(path + ": PLY face element lacks vertex_indices");
    if (is_vertex) mesh.vertices.reserve(e.count);
    if (is_face) mesh.faces.reserve(e.count);
    std::vector<int> poly;
    for (std::size_t r = 0; r < e.count; ++r) {
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < e.properties.size(); ++i) {
        const auto& p = e.properties[i];
        if (p.is_list) {
          const double n = read_value(p.count_type);
          if (!(n >= 0 && n <= 1000) || n != std::floor(n))
            throw InputError(path + ": " + e.name + " " + std::to_string(r) + ": PLY list of " +
                             std::to_string(n) + " entries (expected a whole number 0..1000)");
          poly.assign(static_cast<std::size_t>(n), 0);
          for (auto& idx : poly) {
            const double x = read_value(p.type);
            // Indices outside int (or fractional, NaN) are wrong, not just out of range: reject
            // before the cast.
            if (!(x >= 0 && x < 2147483647.0) || x != std::floor(x))
              throw InputError(path + ": " + e.name + " " + std::to_string(r) + ": property '" +
                               p.name + "' has the entry " + std::to_string(x) +
                               ", expected a vertex index 0..2^31-2");
            idx = static_cast<int>(x);
          }
          if (is_face && static_cast<int>(i) == iface) add_polygon(&mesh, poly, path, r);
        } else {
          const double x = read_value(p.type);
          if (is_vertex) {
            if (static_cast<int>(i) == ix) v.x() = x;
            if (static_cast<int>(i) == iy) v.y() = x;
            if (static_cast<int>(i) == iz) v.z() = x;
          }
        }
      }
      if (is_vertex) mesh.vertices.push_back(v);
    }
  }
  check_indices(mesh, path);
  if (mesh.faces.empty()) throw InputError(path + ": mesh has no faces");
  return mesh;
}

TriangleMesh read_obj(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open mesh file");
  TriangleMesh mesh;
  std::string line;
  std::size_t line_no = 0;
  std::vector<int> poly;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      Eigen::Vector3d v;
      if (!(ls >> v.x() >> v.y() >> v.z()))
        throw InputError(path + ":" + std::to_string(line_no) + ": vertex needs 3 numbers");
      mesh.vertices.push_back(v);
    } else if (tag == "f") {
      poly.clear();
      std::string item;
      while (ls >> item) {
        long long idx = 0;
        const std::string index_text = item.substr(0, item.find('/'));
        std::size_t used = 0;
        try {
          idx = std::stoll(index_text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != index_text.size())
          throw InputError(path + ":" + std::to_string(line_no) + ": bad face index '" + item +
                           "'");
        // 1-based (checked against the vertex count once the file is read); negative counts back
        // from the last vertex read so far; 0 is never valid.
        const long long n = static_cast<long long>(mesh.vertices.size());
        const long long resolved = idx > 0 ? idx - 1 : n + idx;
        if (idx == 0 || resolved < 0 || resolved >= 2147483647LL || (idx < 0 && resolved >= n))
          throw InputError(path + ":" + std::to_string(line_no) + ": face index " + index_text +
                           " does not name a vertex (" + std::to_string(n) +
                           " read so far; indices start at 1)");
        poly.push_back(static_cast<int>(resolved));
      }
      add_polygon(&mesh, poly, path + ":" + std::to_string(line_no), mesh.faces.size());
    }
  }
  check_indices(mesh, path);
  if (mesh.faces.empty()) throw InputError(path + ": mesh has no faces");
  return mesh;
}

TriangleMesh read_mesh(const std::string& path) {
  auto ends_with = [&](const char* ext) {
    const std::size_t n = std::strlen(ext);
    if (path.size() < n) return false;
    std::string tail = path.substr(path.size() - n);
    for (auto& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return tail == ext;
  };
  if (ends_with(".ply")) return read_ply(path);
  if (ends_with(".obj")) return read_obj(path);
  throw InputError(path + ": unsupported mesh format (expected .ply or .obj)");
}

void write_ply(const std::string& path, const TriangleMesh& mesh) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path + ": cannot open for writing");
  out << "ply\nformat binary_little_endian 1.0\ncomment written by nbvgrasp\n"
      << "element vertex " << mesh.vertices.size() << "\n"
      << "property double x\nproperty double y\nproperty double z\n"
      << "element face " << mesh.faces.size() << "\n"
      << "property list uchar int vertex_indices\nend_header\n";
  for (const auto& v : mesh.vertices)
    out.write(reinterpret_cast<const char*>(v.data()), 3 * sizeof(double));
  for (const auto& f : mesh.faces) {
    const std::uint8_t n = 3;
    out.write(reinterpret_cast<const char*>(&n), 1);
    const std::int32_t idx[3] = {f[0], f[1], f[2]};
    out.write(reinterpret_cast<const char*>(idx), sizeof(idx));
  }
  if (!out) throw InputError(path + ": write failed");
}

}  // namespace nbvgrasp

namespace nbvgrasp {

void write_point_cloud_ply(const std::string& path, const std::vector<Eigen::Vector3d>& points,
                           const std::vector<Eigen::Matrix<std::uint8_t, 3, 1>>& colors) {
  if (!colors.empty() && colors.size() != points.size())
    throw InputError(path + ": " + std::to_string(colors.size()) + " colours for " +
                     std::to_string(points.size()) + " points");
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path + ": cannot open for writing");
  out << "ply\nformat binary_little_endian 1.0\ncomment written by nbvgrasp\n"
      << "element vertex " << points.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n";
  if (!colors.empty()) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out << "end_header\n";
  for (std::size_t i = 0; i < points.size(); ++i) {
    const float p[3] = {static_cast<float>(points[i].x()), static_cast<float>(points[i].y()),
                        static_cast<float>(points[i].z())};
    out.write(reinterpret_cast<const char*>(p), sizeof(p));
    if (!colors.empty()) out.write(reinterpret_cast<const char*>(colors[i].data()), 3);
  }
  if (!out) throw InputError(path + ": write failed");
}

}  // namespace nbvgrasp
