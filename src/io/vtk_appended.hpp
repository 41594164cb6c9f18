// The raw appended binary blocks of the VTK XML writers (io/vtu.cpp, io/vti.cpp): each DataArray
// element carries the offset of its block, the blocks follow the XML as "<UInt64 bytes><data>".
#pragma once
#include <bit>
#include <cstdint>
#include <functional>
#include <ostream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <fmt/format.h>

#include "core/vec.hpp"
#include "io/vtu.hpp"

namespace granmps::vtk {

// The raw appended bytes are the host's memory layout, declared as little endian in the header.
static_assert(std::endian::native == std::endian::little,
              "the VTK writers assume a little-endian host");

template <typename T>
void write_raw(std::ostream& out, const std::vector<T>& v) {
  out.write(reinterpret_cast<const char*>(v.data()),
            static_cast<std::streamsize>(v.size() * sizeof(T)));
}

// VTK vectors always have 3 components, so 2D vectors get z = 0.
template <int D>
std::vector<double> padded_to_3(const std::vector<Vec<D>>& v) {
  std::vector<double> out(3 * v.size(), 0.0);
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int a = 0; a < D; ++a) out[3 * i + static_cast<std::size_t>(a)] = v[i][a];
  return out;
}

template <typename T>
constexpr std::string_view vtk_type() {
  if constexpr (std::is_same_v<T, double>) {
    return "Float64";
  } else if constexpr (std::is_same_v<T, std::int64_t>) {
    return "Int64";
  } else if constexpr (std::is_same_v<T, std::int32_t>) {
    return "Int32";
  } else {
    static_assert(std::is_same_v<T, std::uint8_t>, "no VTK type for this element type");
    return "UInt8";
  }
}

// One appended block: its size is known up front so that every offset can go into the XML
// header before any data is written, without holding all the blocks in memory at once.
struct Block {
  std::uint64_t bytes;
  std::function<void(std::ostream&)> write;
};

class AppendedArrays {
 public:
  // Returns the DataArray element (one line) and queues its block of tuples x components T.
  template <typename T>
  std::string add(std::string_view name, int components, std::size_t tuples,
                  std::function<void(std::ostream&)> write) {
    const auto bytes =
        static_cast<std::uint64_t>(sizeof(T) * tuples) * static_cast<std::uint64_t>(components);
    std::string xml = fmt::format(R"(<DataArray type="{}" Name="{}" NumberOfComponents="{}" )"
                                  R"(NumberOfTuples="{}" format="appended" offset="{}"/>)"
                                  "\n",
                                  vtk_type<T>(), xml_escape(name), components, tuples, offset_);
    offset_ += sizeof(std::uint64_t) + bytes;
    blocks_.push_back(Block{bytes, std::move(write)});
    return xml;
  }

  void write(std::ostream& out) const {
    for (const auto& b : blocks_) {
      out.write(reinterpret_cast<const char*>(&b.bytes), sizeof b.bytes);
      b.write(out);
    }
  }

 private:
  std::uint64_t offset_ = 0;
  std::vector<Block> blocks_;
};

}  // namespace granmps::vtk
