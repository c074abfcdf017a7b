#include "nbvgrasp/core/npy.hpp"

#include <cstring>
#include <fstream>
#include <sstream>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp {
namespace {

template <class T>
const char* dtype();
template <>
const char* dtype<float>() {
  return "<f4";
}
template <>
const char* dtype<double>() {
  return "<f8";
}
template <>
const char* dtype<std::uint8_t>() {
  return "|u1";
}
template <>
const char* dtype<std::uint16_t>() {
  return "<u2";
}
template <>
const char* dtype<std::int32_t>() {
  return "<i4";
}

}  // namespace

template <class T>
void write_npy(const std::string& path, const std::vector<T>& data,
               const std::vector<std::size_t>& shape) {
  std::size_t n = 1;
  for (auto s : shape) n *= s;
  if (n != data.size())
    throw InputError(path + ": npy shape has " + std::to_string(n) + " elements but data has " +
                     std::to_string(data.size()));
  std::ostringstream header;
  header << "{'descr': '" << dtype<T>() << "', 'fortran_order': False, 'shape': (";
  for (std::size_t i = 0; i < shape.size(); ++i)
    header << shape[i] << (shape.size() == 1 || i + 1 < shape.size() ? "," : "");
  header << "), }";
  std::string h = header.str();
  // Magic (6) + version (2) + length (2) + header, padded with spaces and a newline to 64 bytes.
  const std::size_t total = 10 + h.size() + 1;
  h.append((64 - total % 64) % 64, ' ');
  h.push_back('\n');
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path + ": cannot open for writing");
  out.write("\x93NUMPY\x01\x00", 8);
  const std::uint16_t len = static_cast<std::uint16_t>(h.size());
  out.write(reinterpret_cast<const char*>(&len), 2);
  out.write(h.data(), static_cast<std::streamsize>(h.size()));
  out.write(reinterpret_cast<const char*>(data.data()),
            static_cast<std::streamsize>(data.size() * sizeof(T)));
  if (!out) throw InputError(path + ": write failed");
}

template <class T>
std::vector<T> read_npy(const std::string& path, std::vector<std::size_t>* shape) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open .npy file");
  char magic[8];
  in.read(magic, 8);
  if (!in || std::memcmp(magic, "\x93NUMPY", 6) != 0 || magic[6] != 1)
    throw InputError(path + ": not a version 1 .npy file");
  std::uint16_t len = 0;
  in.read(reinterpret_cast<char*>(&len), 2);
  std::string h(len, '\0');
  in.read(h.data(), len);
  if (!in) throw InputError(path + ": truncated .npy header");
  if (h.find(dtype<T>()) == std::string::npos)
    throw InputError(path + ": unexpected dtype in " + h);
  if (h.find("'fortran_order': False") == std::string::npos)
    throw InputError(path + ": only C-order arrays are supported");
  const auto open = h.find('(', h.find("'shape'"));
  const auto close = h.find(')', open);
  if (open == std::string::npos || close == std::string::npos)
    throw InputError(path + ": no shape in header");
  shape->clear();
  std::stringstream ss(h.substr(open + 1, close - open - 1));
  std::string item;
  std::size_t n = 1;
  while (std::getline(ss, item, ',')) {
    if (item.find_first_not_of(' ') == std::string::npos) continue;
    long long v = -1;
    try {
      v = std::stoll(item);
    } catch (const std::exception&) {  // not a number, or beyond long long
    }
    if (v < 0 || v > (1LL << 32))
      throw InputError(path + ": bad dimension '" + item + "' in the shape");
    shape->push_back(static_cast<std::size_t>(v));
    // Checked before multiplying: (2^32, 2^32, ...) would wrap around to a small element count.
    constexpr std::size_t kMaxElements = std::size_t(1) << 31;
    if (v != 0 && n > kMaxElements / static_cast<std::size_t>(v))
      throw InputError(path + ": array too large");
    n *= static_cast<std::size_t>(v);
  }
  // The data must be in the file before it is allocated.
  const std::streampos data_start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff available = in.tellg() - data_start;
  in.seekg(data_start);
  if (!in || available < 0 || static_cast<std::size_t>(available) < n * sizeof(T))
    throw InputError(path + ": truncated .npy data (the shape needs " +
                     std::to_string(n * sizeof(T)) + " bytes, " + std::to_string(available) +
                     " present)");
  std::vector<T> data(n);
  in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(n * sizeof(T)));
  if (!in) throw InputError(path + ": truncated .npy data");
  return data;
}

#define NBVGRASP_NPY(T)                                                 \
  template void write_npy<T>(const std::string&, const std::vector<T>&, \
                             const std::vector<std::size_t>&);          \
  template std::vector<T> read_npy<T>(const std::string&, std::vector<std::size_t>*);
NBVGRASP_NPY(float)
NBVGRASP_NPY(double)
NBVGRASP_NPY(std::uint8_t)
NBVGRASP_NPY(std::uint16_t)
NBVGRASP_NPY(std::int32_t)
#undef NBVGRASP_NPY

}  // namespace nbvgrasp
