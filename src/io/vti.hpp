// VTK XML image data (.vti) for ParaView: the fields of a regular grid (analysis/grid_fields.hpp)
// as point data on the grid's nodes.
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace granmps {

// A regular grid of nodes origin + (i, j, k) * spacing, counts[a] nodes along axis a (a 2D grid
// has counts[2] = 1); the nodes are numbered x fastest, then y, then z, as VTK numbers them.
struct ImageGrid {
  std::array<double, 3> origin{};   // m
  std::array<double, 3> spacing{};  // m
  std::array<int, 3> counts{1, 1, 1};

  std::size_t nodes() const {
    return static_cast<std::size_t>(counts[0]) * static_cast<std::size_t>(counts[1]) *
           static_cast<std::size_t>(counts[2]);
  }
};

// One point-data array: `components` values per node (1, or 3 for a vector), from exactly one of
// `reals` (Float64) or `bytes` (UInt8, a mask).
struct ImageArray {
  std::string name;
  int components = 1;
  const std::vector<double>* reals = nullptr;
  const std::vector<std::uint8_t>* bytes = nullptr;
};

// Writes the arrays as PointData of an ImageData piece, in raw appended binary (header_type
// UInt64, little endian; the layout of write_vtu), with FieldData "TimeValue" = time in seconds.
// The first one-component Float64 array is the active scalar, the first three-component one the
// active vector. Written atomically; throws std::runtime_error naming the file on I/O failure and
// std::logic_error on an array whose size is not components * nodes.
void write_vti(const std::filesystem::path& file, const ImageGrid& grid, double time,
               const std::vector<ImageArray>& arrays);

}  // namespace granmps
