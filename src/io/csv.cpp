#include "io/csv.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <fmt/compile.h>
#include <fmt/format.h>

#include "io/atomic_file.hpp"

namespace granmps {

namespace {

std::string header_line(const std::filesystem::path& file, const std::vector<std::string>& header) {
  std::string line;
  for (std::size_t c = 0; c < header.size(); ++c) {
    if (header[c].find_first_of(",\"\r\n") != std::string::npos)
      throw std::logic_error("CSV column name '" + header[c] + "' in " + file.string() +
                             " holds a comma, quote or line break");
    if (c > 0) line += ',';
    line += header[c];
  }
  return line + '\n';
}

}  // namespace

CsvWriter::CsvWriter(std::filesystem::path file, const std::vector<std::string>& header)
    : file_(std::move(file)), out_(file_, std::ios::trunc), columns_(header.size()) {
  if (!out_.is_open()) throw std::runtime_error("cannot open " + file_.string() + " for writing");
  out_ << header_line(file_, header) << std::flush;
  check_stream();
}

CsvWriter::CsvWriter(std::filesystem::path file, std::size_t columns)
    : file_(std::move(file)), out_(file_, std::ios::app), columns_(columns) {
  if (!out_.is_open()) throw std::runtime_error("cannot open " + file_.string() + " for writing");
}

CsvWriter CsvWriter::resume(std::filesystem::path file, const std::vector<std::string>& header,
                            std::size_t keep_rows) {
  std::ifstream in(file);
  if (!in.is_open()) throw std::runtime_error("cannot open " + file.string() + " to continue it");
  const std::string head = header_line(file, header);
  std::string line, kept;
  if (!std::getline(in, line) || line + '\n' != head)
    throw std::runtime_error(file.string() +
                             ": header differs from this run's; cannot continue it");
  kept = head;
  for (std::size_t r = 0; r < keep_rows; ++r) {
    if (!std::getline(in, line) || in.eof())  // a row without its line break is incomplete
      throw std::runtime_error(fmt::format(
          "{}: holds fewer than the {} rows the checkpoint recorded", file.string(), keep_rows));
    kept += line + '\n';
  }
  in.close();
  write_text_atomically(file, kept);
  return CsvWriter(std::move(file), header.size());
}

void CsvWriter::row(const std::vector<double>& values) {
  if (values.size() != columns_)
    throw std::logic_error(fmt::format("CSV row for {} has {} values, header has {}",
                                       file_.string(), values.size(), columns_));
  std::string line;
  // {} is the shortest representation that reads back to the same double.
  for (std::size_t c = 0; c < values.size(); ++c)
    fmt::format_to(std::back_inserter(line), "{}{}", c > 0 ? "," : "", values[c]);
  line += '\n';
  out_ << line << std::flush;
  check_stream();
}

void write_csv(const std::filesystem::path& file, const std::vector<std::string>& header,
               const std::vector<double>& values) {
  const std::size_t columns = header.size();
  if (columns == 0 || values.size() % columns != 0)
    throw std::logic_error(fmt::format("CSV table for {} has {} values for {} columns",
                                       file.string(), values.size(), columns));
  std::string text = header_line(file, header);
  text.reserve(text.size() + 24 * values.size());
  auto out = std::back_inserter(text);
  // As CsvWriter::row: {} is the shortest representation that reads back to the same double.
  for (std::size_t k = 0; k < values.size(); ++k) {
    out = fmt::format_to(out, FMT_COMPILE("{}"), values[k]);
    *out++ = (k + 1) % columns == 0 ? '\n' : ',';
  }
  write_text_atomically(file, text);
}

void CsvWriter::check_stream() const {
  if (!out_) throw std::runtime_error("cannot write " + file_.string());
}

bool CsvTable::has(const std::string& name) const {
  return std::find(names.begin(), names.end(), name) != names.end();
}

const std::vector<double>& CsvTable::operator[](const std::string& name) const {
  for (std::size_t c = 0; c < names.size(); ++c)
    if (names[c] == name) return columns[c];
  throw std::runtime_error("no column " + name);
}

CsvTable parse_csv(const std::string& text, const std::string& origin) {
  CsvTable t;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::istringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    if (line.back() == ',') cells.emplace_back();  // getline drops a last empty cell
    if (t.names.empty()) {
      t.names = cells;
      t.columns.resize(cells.size());
      continue;
    }
    if (cells.size() != t.names.size())
      throw std::runtime_error(origin + ": a row has " + std::to_string(cells.size()) +
                               " cells, the header " + std::to_string(t.names.size()));
    // A cell that is not a number (a status word) reads as NaN; a number must be whole.
    for (std::size_t c = 0; c < cells.size(); ++c) {
      std::size_t used = 0;
      double v = std::nan("");
      try {
        v = std::stod(cells[c], &used);
      } catch (const std::invalid_argument&) {
        used = cells[c].size();
      }
      if (used != cells[c].size())
        throw std::runtime_error(origin + ": cell '" + cells[c] + "' is a cut number");
      t.columns[c].push_back(v);
    }
  }
  return t;
}

CsvTable read_csv(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return parse_csv(s.str(), file.string());
}

}  // namespace granmps
