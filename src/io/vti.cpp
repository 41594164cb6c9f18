#include "io/vti.hpp"

#include <fmt/format.h>
#include <stdexcept>

#include "io/atomic_file.hpp"
#include "io/vtk_appended.hpp"

namespace granmps {

void write_vti(const std::filesystem::path& file, const ImageGrid& grid, double time,
               const std::vector<ImageArray>& arrays) {
  const std::size_t n = grid.nodes();
  vtk::AppendedArrays appended;
  const std::string time_xml = appended.add<double>("TimeValue", 1, 1, [time](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(&time), sizeof time);
  });
  std::string point_data, scalars, vectors;
  for (const ImageArray& a : arrays) {
    const std::size_t size = a.reals ? a.reals->size() : a.bytes ? a.bytes->size() : 0;
    if ((a.reals == nullptr) == (a.bytes == nullptr) ||
        size != n * static_cast<std::size_t>(a.components))
      throw std::logic_error(fmt::format("{}: array {} has {} values for {} nodes x {}",
                                         file.string(), a.name, size, n, a.components));
    if (a.reals) {
      if (a.components == 1 && scalars.empty()) scalars = a.name;
      if (a.components == 3 && vectors.empty()) vectors = a.name;
      point_data += appended.add<double>(a.name, a.components, n,
                                         [v = a.reals](std::ostream& o) { vtk::write_raw(o, *v); });
    } else {
      point_data += appended.add<std::uint8_t>(
          a.name, a.components, n, [v = a.bytes](std::ostream& o) { vtk::write_raw(o, *v); });
    }
  }
  const std::string extent =
      fmt::format("0 {} 0 {} 0 {}", grid.counts[0] - 1, grid.counts[1] - 1, grid.counts[2] - 1);
  // {} writes each coordinate in the shortest form that reads back to the same double.
  const std::string header = fmt::format(
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n"
      "<ImageData WholeExtent=\"{}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\">\n"
      "<FieldData>\n{}</FieldData>\n"
      "<Piece Extent=\"{}\">\n"
      "<PointData Scalars=\"{}\" Vectors=\"{}\">\n{}</PointData>\n"
      "<CellData>\n</CellData>\n"
      "</Piece>\n"
      "</ImageData>\n"
      "<AppendedData encoding=\"raw\">\n_",
      extent, grid.origin[0], grid.origin[1], grid.origin[2], grid.spacing[0], grid.spacing[1],
      grid.spacing[2], time_xml, extent, xml_escape(scalars), xml_escape(vectors), point_data);
  write_file_atomically(file, [&](std::ostream& out) {
    out << header;
    appended.write(out);
    out << "\n</AppendedData>\n</VTKFile>\n";
  });
}

}  // namespace granmps
