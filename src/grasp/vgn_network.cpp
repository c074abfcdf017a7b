// VGN's ConvNet on LibTorch. The only translation unit that includes LibTorch headers (they cost
// about a minute of compile time); without LibTorch it compiles to a stub that explains how to get
// the detector. Architecture: vgn/src/vgn/networks.py (ConvNet, Encoder, Decoder).
#include "nbvgrasp/grasp/vgn_detector.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "nbvgrasp/core/errors.hpp"

#if NBVGRASP_HAVE_TORCH
#include <torch/torch.h>
#endif

namespace nbvgrasp::grasp {

#if NBVGRASP_HAVE_TORCH

namespace {

// One Conv3d of networks.py: name prefix, channels, kernel, stride (padding is kernel / 2).
struct ConvSpec {
  const char* name;
  int64_t in, out, kernel, stride;
};

// ConvNet(): Encoder(1, [16, 32, 64], [5, 3, 3]) with stride 2, Decoder(64, [64, 32, 16],
// [3, 3, 5]), and the three 5^3 heads.
constexpr ConvSpec kLayers[] = {
    {"encoder.conv1", 1, 16, 5, 2},  {"encoder.conv2", 16, 32, 3, 2},
    {"encoder.conv3", 32, 64, 3, 2}, {"decoder.conv1", 64, 64, 3, 1},
    {"decoder.conv2", 64, 32, 3, 1}, {"decoder.conv3", 32, 16, 5, 1},
    {"conv_qual", 16, 1, 5, 1},      {"conv_rot", 16, 4, 5, 1},
    {"conv_width", 16, 1, 5, 1},
};
constexpr int kLayerCount = sizeof(kLayers) / sizeof(kLayers[0]);

std::string shape_text(c10::IntArrayRef sizes) {
  std::ostringstream os;
  os << "[";
  for (std::size_t i = 0; i < sizes.size(); ++i) os << (i ? ", " : "") << sizes[i];
  return os.str() + "]";
}

// c10 messages carry a C++ backtrace; a person needs the first line only.
std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

std::string convert_hint(const std::string& path) {
  return "convert VGN's state_dict with: /usr/bin/python3 scripts/convert_vgn_weights.py " + path +
         " vgn_conv.pt (docs/GRASPING.md)";
}

InputError ordered_dict_error(const std::string& path) {
  return InputError(
      "VGN weights '" + path +
      "': an OrderedDict state_dict, which LibTorch 1.13 cannot read: " + convert_hint(path));
}

}  // namespace

struct VgnNetwork::Impl {
  torch::Tensor weight[kLayerCount];
  torch::Tensor bias[kLayerCount];

  torch::Tensor conv(const torch::Tensor& x, int layer) const {
    const ConvSpec& s = kLayers[layer];
    return torch::conv3d(x, weight[layer], bias[layer], s.stride, s.kernel / 2);
  }
};

VgnNetwork::VgnNetwork(const std::string& path, int num_threads) : impl_(std::make_unique<Impl>()) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw NotFoundError("VGN weights '" + path + "' not found or not readable (grasp.vgn_model)");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  c10::IValue value;
  try {
    value = torch::pickle_load(bytes);
  } catch (const c10::Error& e) {
    // LibTorch's unpickler turns a collections.OrderedDict (what torch.save(net.state_dict())
    // writes) into None and then fails to fill it.
    if (std::string(e.what_without_backtrace()).find("GenericDict but got None") !=
        std::string::npos)
      throw ordered_dict_error(path);
    throw InputError(
        "VGN weights '" + path + "': LibTorch cannot read the file (" +
        first_line(e.what_without_backtrace()) +
        "); a truncated download, or a .pth in PyTorch's legacy format: " + convert_hint(path));
  } catch (const std::exception& e) {
    throw InputError("VGN weights '" + path + "': LibTorch cannot read the file (" +
                     first_line(e.what()) + "): " + convert_hint(path));
  }
  // An empty OrderedDict unpickles as None; the converter saves a plain dict.
  if (value.isNone()) throw ordered_dict_error(path);
  if (!value.isGenericDict())
    throw InputError("VGN weights '" + path + "': expected a dict of tensors, got " +
                     value.tagKind() + ": " + convert_hint(path));
  const c10::Dict<c10::IValue, c10::IValue> dict = value.toGenericDict();

  // Names first: a tensor VGN's ConvNet does not have means another architecture.
  std::string extra;
  for (const auto& entry : dict) {
    const std::string key = entry.key().isString() ? entry.key().toStringRef() : "<non-string key>";
    bool known = false;
    for (const ConvSpec& s : kLayers)
      known =
          known || key == std::string(s.name) + ".weight" || key == std::string(s.name) + ".bias";
    if (!known) extra += (extra.empty() ? "'" : ", '") + key + "'";
  }
  if (!extra.empty())
    throw InputError("VGN weights '" + path + "': unexpected tensor(s) " + extra +
                     "; not VGN's ConvNet (vgn networks.py)?");
  for (int layer = 0; layer < kLayerCount; ++layer) {
    const ConvSpec& s = kLayers[layer];
    const std::vector<int64_t> shapes[2] = {{s.out, s.in, s.kernel, s.kernel, s.kernel}, {s.out}};
    for (int part = 0; part < 2; ++part) {
      const std::string name = std::string(s.name) + (part == 0 ? ".weight" : ".bias");
      const auto it = dict.find(c10::IValue(name));
      if (it == dict.end())
        throw InputError("VGN weights '" + path + "': tensor '" + name + "' (shape " +
                         shape_text(shapes[part]) +
                         ") is missing; not a state_dict of VGN's ConvNet (vgn networks.py)?");
      if (!it->value().isTensor())
        throw InputError("VGN weights '" + path + "': '" + name + "' is not a tensor");
      torch::Tensor t = it->value().toTensor();
      if (t.sizes() != c10::IntArrayRef(shapes[part]))
        throw InputError("VGN weights '" + path + "': tensor '" + name + "' has shape " +
                         shape_text(t.sizes()) + ", expected " + shape_text(shapes[part]) +
                         " (VGN's ConvNet, vgn networks.py)");
      if (!t.is_floating_point())
        throw InputError("VGN weights '" + path + "': tensor '" + name + "' is not floating point");
      (part == 0 ? impl_->weight[layer] : impl_->bias[layer]) =
          t.to(torch::kCPU, torch::kFloat32).contiguous();
    }
  }
  if (num_threads > 0) torch::set_num_threads(num_threads);
}

VgnNetwork::~VgnNetwork() = default;
VgnNetwork::VgnNetwork(VgnNetwork&&) noexcept = default;
VgnNetwork& VgnNetwork::operator=(VgnNetwork&&) noexcept = default;

std::size_t VgnNetwork::parameter_count() const {
  std::size_t count = 0;
  for (int i = 0; i < kLayerCount; ++i)
    count += static_cast<std::size_t>(impl_->weight[i].numel() + impl_->bias[i].numel());
  return count;
}

VgnVolumes VgnNetwork::forward(const std::vector<float>& grid) const {
  const int n = static_cast<int>(std::lround(std::cbrt(static_cast<double>(grid.size()))));
  if (n < 8 || static_cast<std::size_t>(n) * n * n != grid.size())
    throw InputError(
        "VgnNetwork::forward: expected a cubic grid of n^3 values (n >= 8, VGN: 40), got " +
        std::to_string(grid.size()) + " values");
  torch::InferenceMode guard;
  const Impl& net = *impl_;
  // from_blob does not copy; the convolutions only read their input.
  const torch::Tensor input =
      torch::from_blob(const_cast<float*>(grid.data()), {1, 1, n, n, n}, torch::kFloat32);
  namespace F = torch::nn::functional;
  auto upsample = [](const torch::Tensor& x, const torch::Tensor& like) {
    return F::interpolate(
        x, F::InterpolateFuncOptions()
               .size(std::vector<int64_t>(like.sizes().begin() + 2, like.sizes().end()))
               .mode(torch::kNearest));
  };
  // Encoder; the decoder upsamples back to the encoder's sizes (10, 20, 40 for VGN's 40^3, where
  // networks.py writes the numbers).
  const torch::Tensor e1 = torch::relu(net.conv(input, 0));
  const torch::Tensor e2 = torch::relu(net.conv(e1, 1));
  torch::Tensor x = torch::relu(net.conv(e2, 2));
  x = torch::relu(net.conv(x, 3));
  x = upsample(x, e2);
  x = torch::relu(net.conv(x, 4));
  x = upsample(x, e1);
  x = torch::relu(net.conv(x, 5));
  x = upsample(x, input);
  const torch::Tensor quality = torch::sigmoid(net.conv(x, 6)).contiguous();
  const torch::Tensor rotation =
      F::normalize(net.conv(x, 7), F::NormalizeFuncOptions().dim(1)).contiguous();
  const torch::Tensor width = net.conv(x, 8).contiguous();

  VgnVolumes out;
  out.resolution = n;
  const std::size_t m = grid.size();
  out.quality.assign(quality.data_ptr<float>(), quality.data_ptr<float>() + m);
  out.rotation.assign(rotation.data_ptr<float>(), rotation.data_ptr<float>() + 4 * m);
  out.width.assign(width.data_ptr<float>(), width.data_ptr<float>() + m);
  return out;
}

bool vgn_available() { return true; }

#else  // !NBVGRASP_HAVE_TORCH

struct VgnNetwork::Impl {};

VgnNetwork::VgnNetwork(const std::string& path, int) {
  throw NotFoundError("cannot load VGN weights '" + path +
                      "': nbvgrasp was built without LibTorch; install libtorch-dev "
                      "(scripts/install-deps.sh) and configure with -DNBVGRASP_WITH_TORCH=ON");
}
VgnNetwork::~VgnNetwork() = default;
VgnNetwork::VgnNetwork(VgnNetwork&&) noexcept = default;
VgnNetwork& VgnNetwork::operator=(VgnNetwork&&) noexcept = default;
std::size_t VgnNetwork::parameter_count() const { return 0; }
VgnVolumes VgnNetwork::forward(const std::vector<float>&) const { return {}; }
bool vgn_available() { return false; }

#endif

}  // namespace nbvgrasp::grasp
