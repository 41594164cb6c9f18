#include "io/vtu_reader.hpp"

#include "io/atomic_file.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include <fmt/format.h>

namespace granmps {

// The appended blocks are copied straight into host arrays, as write_vtu wrote them.
static_assert(std::endian::native == std::endian::little,
              "VTU reader assumes a little-endian host");

namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const fs::path& file, std::string_view what) {
  throw std::runtime_error(fmt::format("{}: {}", file.string(), what));
}

// Undoes xml_escape.
std::string xml_unescape(const fs::path& file, std::string_view s) {
  static constexpr std::pair<std::string_view, char> entities[] = {
      {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    if (s[i] != '&') {
      out += s[i++];
      continue;
    }
    bool known = false;
    for (const auto& [entity, c] : entities) {
      if (s.substr(i, entity.size()) == entity) {
        out += c;
        i += entity.size();
        known = true;
        break;
      }
    }
    if (!known) fail(file, fmt::format("unknown XML entity in \"{}\"", s));
  }
  return out;
}

// One XML tag: name is "/Name" for a closing tag.
struct Tag {
  std::string name;
  std::map<std::string, std::string> attributes;

  std::optional<std::string> get(const std::string& key) const {
    const auto it = attributes.find(key);
    if (it == attributes.end()) return std::nullopt;
    return it->second;
  }
};

bool is_space(char c) {
  return c == ' ' || c == '\n' || c == '\r' || c == '\t';
}

// The tags of an XML text in order; the text between tags and the <?xml ...?> declaration are
// skipped, which is all the structure the files we write have.
std::vector<Tag> scan_tags(const fs::path& file, std::string_view text) {
  std::vector<Tag> tags;
  std::size_t pos = 0;
  while ((pos = text.find('<', pos)) != std::string_view::npos) {
    const std::size_t end = text.find('>', pos);
    if (end == std::string_view::npos) fail(file, "unterminated XML tag");
    std::string_view body = text.substr(pos + 1, end - pos - 1);
    pos = end + 1;
    if (body.starts_with('?')) continue;
    if (body.ends_with('/')) body.remove_suffix(1);
    Tag tag;
    std::size_t i = 0;
    while (i < body.size() && !is_space(body[i])) ++i;
    tag.name = std::string(body.substr(0, i));
    if (tag.name.empty()) fail(file, "empty XML tag");
    while (true) {
      while (i < body.size() && is_space(body[i])) ++i;
      if (i == body.size()) break;
      const std::size_t eq = body.find('=', i);
      if (eq == std::string_view::npos || eq + 1 >= body.size() || body[eq + 1] != '"')
        fail(file, fmt::format("malformed attribute in <{}>", tag.name));
      const std::size_t close = body.find('"', eq + 2);
      if (close == std::string_view::npos)
        fail(file, fmt::format("unterminated attribute in <{}>", tag.name));
      tag.attributes[std::string(body.substr(i, eq - i))] =
          xml_unescape(file, body.substr(eq + 2, close - eq - 2));
      i = close + 1;
    }
    tags.push_back(std::move(tag));
  }
  return tags;
}

std::string required(const fs::path& file, const Tag& tag, const std::string& key) {
  auto v = tag.get(key);
  if (!v) fail(file, fmt::format("<{}> has no {} attribute", tag.name, key));
  return *v;
}

template <typename T>
T parse_number(const fs::path& file, const std::string& s, std::string_view what) {
  T v{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || end != s.data() + s.size())
    fail(file, fmt::format("{} \"{}\" is not a valid number", what, s));
  return v;
}

void expect_attribute(const fs::path& file, const Tag& tag, const std::string& key,
                      std::string_view value) {
  if (required(file, tag, key) != value)
    fail(file, fmt::format("<{}> {} is \"{}\", expected \"{}\"", tag.name, key,
                           required(file, tag, key), value));
}

enum class Section { none, field_data, point_data, points, cells };

struct ArrayInfo {
  Section section;
  std::string type;
  std::string name;
  std::size_t components;
  std::size_t tuples;
  std::uint64_t offset;
};

std::size_t type_size(const fs::path& file, const std::string& type) {
  if (type == "Float64" || type == "Int64") return 8;
  if (type == "Int32") return 4;
  if (type == "UInt8") return 1;
  fail(file, fmt::format("unsupported DataArray type {}", type));
}

// The arrays write_vtu lays out, with the section each one is in, and the point count.
std::pair<std::vector<ArrayInfo>, std::size_t> parse_header(const fs::path& file,
                                                            std::string_view header,
                                                            std::size_t text_size) {
  std::vector<ArrayInfo> arrays;
  std::optional<std::size_t> points;
  bool vtk_file = false;
  Section section = Section::none;
  const auto open_section = [&](const Tag& t, Section s) {
    if (section != Section::none) fail(file, fmt::format("<{}> inside another section", t.name));
    section = s;
  };
  for (const Tag& t : scan_tags(file, header)) {
    if (t.name == "VTKFile") {
      expect_attribute(file, t, "type", "UnstructuredGrid");
      expect_attribute(file, t, "byte_order", "LittleEndian");
      expect_attribute(file, t, "header_type", "UInt64");
      vtk_file = true;
    } else if (t.name == "Piece") {
      if (points) fail(file, "more than one <Piece>");
      points =
          parse_number<std::size_t>(file, required(file, t, "NumberOfPoints"), "NumberOfPoints");
    } else if (t.name == "FieldData") {
      open_section(t, Section::field_data);
    } else if (t.name == "PointData") {
      open_section(t, Section::point_data);
    } else if (t.name == "Points") {
      open_section(t, Section::points);
    } else if (t.name == "Cells") {
      open_section(t, Section::cells);
    } else if (t.name == "/FieldData" || t.name == "/PointData" || t.name == "/Points" ||
               t.name == "/Cells") {
      section = Section::none;
    } else if (t.name == "DataArray") {
      if (section == Section::none) fail(file, "<DataArray> outside any section");
      expect_attribute(file, t, "format", "appended");
      ArrayInfo a{
          section,
          required(file, t, "type"),
          required(file, t, "Name"),
          parse_number<std::size_t>(file, required(file, t, "NumberOfComponents"),
                                    "NumberOfComponents"),
          parse_number<std::size_t>(file, required(file, t, "NumberOfTuples"), "NumberOfTuples"),
          parse_number<std::uint64_t>(file, required(file, t, "offset"), "offset")};
      type_size(file, a.type);
      // Every tuple takes at least one byte of the file, which also keeps the byte counts
      // computed from these numbers far from overflow.
      if (a.components < 1 || a.components > 3 || a.tuples > text_size)
        fail(file, fmt::format("array {} has an impossible shape", a.name));
      arrays.push_back(std::move(a));
    }
  }
  if (!vtk_file) fail(file, "no <VTKFile> element");
  if (!points) fail(file, "no <Piece> element");
  return {std::move(arrays), *points};
}

// The <entry> tags of a file that lists others (a .pvd's data sets, a .pvtu's pieces): a
// VTKFile of type `container` whose one <container> element, opened and closed, holds them.
std::vector<Tag> listed(const fs::path& file, std::string_view text, const std::string& container,
                        const std::string& entry) {
  std::vector<Tag> entries;
  bool open = false, closed = false;
  for (Tag& t : scan_tags(file, text)) {
    if (t.name == "VTKFile") {
      expect_attribute(file, t, "type", container);
    } else if (t.name == container) {
      open = true;
    } else if (t.name == "/" + container) {
      closed = true;
    } else if (t.name == entry) {
      if (!open || closed) fail(file, fmt::format("<{}> outside <{}>", entry, container));
      entries.push_back(std::move(t));
    }
  }
  if (!open) fail(file, fmt::format("no <{}> element", container));
  if (!closed) fail(file, fmt::format("truncated: no </{}>", container));
  return entries;
}

}  // namespace

VtuFrame read_vtu(const fs::path& file) {
  const std::string text = read_file(file);
  const std::string_view appended_tag = "<AppendedData encoding=\"raw\">";
  const std::size_t tag = text.find(appended_tag);
  if (tag == std::string::npos) fail(file, "no raw <AppendedData> section (truncated?)");
  // The appended data starts after the '_' that follows the tag.
  std::size_t base = tag + appended_tag.size();
  while (base < text.size() && is_space(text[base])) ++base;
  if (base == text.size() || text[base] != '_') fail(file, "no '_' before the appended data");
  ++base;

  const auto [arrays, n] = parse_header(file, std::string_view(text).substr(0, tag), text.size());

  VtuFrame frame;
  bool have_time = false, have_points = false;
  std::size_t data_end = base;
  for (const ArrayInfo& a : arrays) {
    const std::size_t elem = type_size(file, a.type);
    const std::uint64_t expected = std::uint64_t{elem} * a.components * a.tuples;
    if (a.offset > text.size() - base || text.size() - base - a.offset < sizeof(std::uint64_t))
      fail(file, fmt::format("truncated: array {} starts past the end of the file", a.name));
    const std::size_t at = base + static_cast<std::size_t>(a.offset);
    std::uint64_t bytes = 0;
    std::memcpy(&bytes, text.data() + at, sizeof bytes);
    if (bytes != expected)
      fail(file,
           fmt::format("array {} holds {} bytes, its shape needs {}", a.name, bytes, expected));
    const std::size_t begin = at + sizeof bytes;
    if (text.size() - begin < bytes)
      fail(file, fmt::format("truncated: array {} needs {} bytes, {} are left", a.name, bytes,
                             text.size() - begin));
    data_end = std::max(data_end, begin + static_cast<std::size_t>(bytes));
    const char* src = text.data() + begin;

    // memcpy into an empty vector's data() would pass it a null pointer.
    const auto copy = [&](auto& v) {
      if (bytes > 0) std::memcpy(v.data(), src, bytes);
    };
    const auto doubles = [&]() {
      std::vector<double> v(a.components * a.tuples);
      copy(v);
      return v;
    };
    const auto triples = [&]() {
      std::vector<std::array<double, 3>> v(a.tuples);
      copy(v);
      return v;
    };
    const auto shape_is = [&](std::string_view type, std::size_t components, std::size_t tuples) {
      return a.type == type && a.components == components && a.tuples == tuples;
    };
    // std::array<double, 3> is three packed doubles, so a block copies into it directly.
    static_assert(sizeof(std::array<double, 3>) == 3 * sizeof(double));

    switch (a.section) {
      case Section::field_data:
        if (a.name != "TimeValue" || !shape_is("Float64", 1, 1))
          fail(file, fmt::format("unexpected field data array {}", a.name));
        frame.time = doubles()[0];
        have_time = true;
        break;
      case Section::points:
        if (!shape_is("Float64", 3, n)) fail(file, "Points are not Float64 x 3 per point");
        frame.points = triples();
        have_points = true;
        break;
      case Section::point_data:
        if (frame.scalars.contains(a.name) || frame.vectors.contains(a.name))
          fail(file, fmt::format("point data array {} appears twice", a.name));
        if (shape_is("Float64", 1, n)) {
          frame.scalars[a.name] = doubles();
        } else if (shape_is("Float64", 3, n)) {
          frame.vectors[a.name] = triples();
        } else if (shape_is("Int32", 1, n)) {
          std::vector<std::int32_t> v(n);
          copy(v);
          frame.scalars[a.name] = std::vector<double>(v.begin(), v.end());
        } else {
          fail(file, fmt::format("point data array {} is {} x {} for {} tuples", a.name, a.type,
                                 a.components, a.tuples));
        }
        break;
      case Section::cells:  // vertex cells carry nothing the points do not
      case Section::none:
        break;
    }
  }
  if (!have_time) fail(file, "no TimeValue field data");
  if (!have_points) fail(file, "no Points");
  // A file cut just after the last block is still incomplete.
  const std::size_t close = text.find("</AppendedData>", data_end);
  if (close == std::string::npos || text.find("</VTKFile>", close) == std::string::npos)
    fail(file, "truncated: no </AppendedData></VTKFile> after the data");
  return frame;
}

VtuFrame read_frame(const fs::path& file) {
  if (file.extension() != ".pvtu") return read_vtu(file);
  std::vector<std::string> pieces;
  for (const Tag& t : listed(file, read_file(file), "PUnstructuredGrid", "Piece"))
    pieces.push_back(required(file, t, "Source"));
  if (pieces.empty()) fail(file, "lists no <Piece>");
  VtuFrame whole;
  for (std::size_t k = 0; k < pieces.size(); ++k) {
    const fs::path piece_file = file.parent_path() / pieces[k];
    VtuFrame piece = read_vtu(piece_file);
    if (k == 0) {
      whole = std::move(piece);
      continue;
    }
    const auto mismatch = [&](std::string_view what) {
      fail(file, fmt::format("piece {} ({}) {} piece 0's", k, piece_file.string(), what));
    };
    if (piece.time != whole.time) mismatch("has another TimeValue than");
    const auto same_names = [](const auto& a, const auto& b) {
      return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                        [](const auto& x, const auto& y) { return x.first == y.first; });
    };
    if (!same_names(piece.scalars, whole.scalars) || !same_names(piece.vectors, whole.vectors))
      mismatch("holds other point data arrays than");
    whole.points.insert(whole.points.end(), piece.points.begin(), piece.points.end());
    for (auto& [name, v] : whole.scalars) {
      const auto& add = piece.scalars.at(name);
      v.insert(v.end(), add.begin(), add.end());
    }
    for (auto& [name, v] : whole.vectors) {
      const auto& add = piece.vectors.at(name);
      v.insert(v.end(), add.begin(), add.end());
    }
  }
  return whole;
}

std::vector<std::pair<double, std::string>> read_pvd(const fs::path& file) {
  std::vector<std::pair<double, std::string>> entries;
  for (const Tag& t : listed(file, read_file(file), "Collection", "DataSet"))
    entries.emplace_back(parse_number<double>(file, required(file, t, "timestep"), "timestep"),
                         required(file, t, "file"));
  return entries;
}

}  // namespace granmps
