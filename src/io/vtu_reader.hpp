// Reads back the VTU frames (and the .pvtu of their pieces) and the PVD series that write_vtu,
// write_pvtu and PvdSeries produce, for
// rendering and post-processing without ParaView. Only that format is accepted: raw appended
// binary, header_type UInt64, little endian, Float64 points and Float64 / Int32 point data.
#pragma once
#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace granmps {

struct VtuFrame {
  double time = 0.0;  // FieldData TimeValue, s
  std::vector<std::array<double, 3>> points;
  // One-component point data; Int32 arrays (kind, free_surface) are converted to double.
  std::map<std::string, std::vector<double>> scalars;
  std::map<std::string, std::vector<std::array<double, 3>>> vectors;
};

// Throws std::runtime_error naming the file if it cannot be read, is malformed or truncated,
// or holds a layout write_vtu does not produce.
VtuFrame read_vtu(const std::filesystem::path& file);

// A frame as the .pvd lists it: a .vtu (read_vtu), or a distributed run's .pvtu, whose pieces
// (each a .vtu, relative to the .pvtu's directory) are read and joined in the order listed.
// Throws std::runtime_error naming the file if it or a piece cannot be read, or the pieces
// disagree on the time or the arrays.
VtuFrame read_frame(const std::filesystem::path& file);

// The (time, file) entries of a .pvd collection in file order; each file is as written, i.e.
// relative to the .pvd's directory. Throws std::runtime_error naming the file if it cannot be
// read or is malformed.
std::vector<std::pair<double, std::string>> read_pvd(const std::filesystem::path& file);

}  // namespace granmps
