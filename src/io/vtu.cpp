#include "io/vtu.hpp"

#include <cstdint>
#include <ostream>
#include <vector>

#include <fmt/format.h>

#include "io/atomic_file.hpp"
#include "io/vtk_appended.hpp"

namespace granmps {

namespace {

using vtk::AppendedArrays;
using vtk::padded_to_3;
using vtk::write_raw;

constexpr std::uint8_t vtk_vertex = 1;  // VTK cell type id

// first, first + 1, ..., first + n - 1
std::vector<std::int64_t> counting(std::size_t n, std::int64_t first) {
  std::vector<std::int64_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = first + static_cast<std::int64_t>(i);
  return v;
}

}  // namespace

std::string xml_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

namespace {

// Calls scalar(field), vector(field) and integer(field) for every field that a frame holds as
// point data (Output::yes; the positions are the Points), in the order of the file.
template <int D, typename Scalar, typename Vector, typename Integer>
void for_each_point_field(const ParticleSet<D>& ps, Scalar&& scalar, Vector&& vector,
                          Integer&& integer) {
  for (const auto& f : ps.scalars())
    if (f.output == Output::yes) scalar(f);
  for (const auto& f : ps.vectors())
    if (f.output == Output::yes && &f.data != &ps.position()) vector(f);
  for (const auto& f : ps.ints())
    if (f.output == Output::yes) integer(f);
}

}  // namespace

template <int D>
void write_vtu(const std::filesystem::path& file, const ParticleSet<D>& ps, double time) {
  const std::size_t n = ps.size();
  AppendedArrays arrays;

  const std::string time_xml = arrays.add<double>("TimeValue", 1, 1, [time](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(&time), sizeof time);
  });

  std::string point_data;
  for_each_point_field(
      ps,
      [&](const auto& f) {
        point_data +=
            arrays.add<double>(f.name, 1, n, [&f](std::ostream& out) { write_raw(out, f.data); });
      },
      [&](const auto& f) {
        point_data += arrays.add<double>(
            f.name, 3, n, [&f](std::ostream& out) { write_raw(out, padded_to_3(f.data)); });
      },
      [&](const auto& f) {
        point_data += arrays.add<std::int32_t>(f.name, 1, n,
                                               [&f](std::ostream& out) { write_raw(out, f.data); });
      });

  const std::string points_xml = arrays.add<double>(
      "Points", 3, n, [&ps](std::ostream& out) { write_raw(out, padded_to_3(ps.position())); });
  // One vertex cell per particle: cell i is point i and ends at offset i + 1.
  std::string cells_xml = arrays.add<std::int64_t>(
      "connectivity", 1, n, [n](std::ostream& out) { write_raw(out, counting(n, 0)); });
  cells_xml += arrays.add<std::int64_t>("offsets", 1, n,
                                        [n](std::ostream& out) { write_raw(out, counting(n, 1)); });
  cells_xml += arrays.add<std::uint8_t>("types", 1, n, [n](std::ostream& out) {
    write_raw(out, std::vector<std::uint8_t>(n, vtk_vertex));
  });

  const std::string header = fmt::format(
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n"
      "<UnstructuredGrid>\n"
      "<FieldData>\n{}</FieldData>\n"
      "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">\n"
      "<PointData>\n{}</PointData>\n"
      "<Points>\n{}</Points>\n"
      "<Cells>\n{}</Cells>\n"
      "</Piece>\n"
      "</UnstructuredGrid>\n"
      "<AppendedData encoding=\"raw\">\n_",
      time_xml, n, n, point_data, points_xml, cells_xml);

  write_file_atomically(file, [&](std::ostream& out) {
    out << header;
    arrays.write(out);
    out << "\n</AppendedData>\n</VTKFile>\n";
  });
}

template <int D>
void write_pvtu(const std::filesystem::path& file, const ParticleSet<D>& ps,
                const std::vector<std::string>& pieces) {
  std::string point_data;
  const auto declare = [&](const std::string& name, const char* type, int components) {
    point_data += fmt::format("<PDataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"/>\n",
                              type, xml_escape(name), components);
  };
  for_each_point_field(
      ps, [&](const auto& f) { declare(f.name, "Float64", 1); },
      [&](const auto& f) { declare(f.name, "Float64", 3); },
      [&](const auto& f) { declare(f.name, "Int32", 1); });
  std::string sources;
  for (const auto& p : pieces) sources += fmt::format("<Piece Source=\"{}\"/>\n", xml_escape(p));
  const std::string text = fmt::format(
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n"
      "<PUnstructuredGrid GhostLevel=\"0\">\n"
      "<PPointData>\n{}</PPointData>\n"
      "<PPoints>\n<PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n</PPoints>\n"
      "{}</PUnstructuredGrid>\n"
      "</VTKFile>\n",
      point_data, sources);
  write_text_atomically(file, text);
}

template void write_vtu<2>(const std::filesystem::path&, const ParticleSet<2>&, double);
template void write_vtu<3>(const std::filesystem::path&, const ParticleSet<3>&, double);
template void write_pvtu<2>(const std::filesystem::path&, const ParticleSet<2>&,
                            const std::vector<std::string>&);
template void write_pvtu<3>(const std::filesystem::path&, const ParticleSet<3>&,
                            const std::vector<std::string>&);

}  // namespace granmps
