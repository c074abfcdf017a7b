#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace nbvgrasp {

/// Writes a C-order NumPy .npy (format 1.0) so Python users can np.load() grids and images.
/// Supported element types: float, double, uint8_t, uint16_t, int32_t. shape's product must equal
/// data.size(); throws InputError otherwise or when the file cannot be written.
template <class T>
void write_npy(const std::string& path, const std::vector<T>& data,
               const std::vector<std::size_t>& shape);

/// Reads a .npy written by write_npy (same dtype required); returns the shape in *shape.
template <class T>
std::vector<T> read_npy(const std::string& path, std::vector<std::size_t>* shape);

}  // namespace nbvgrasp
