// Time series output (energies, front position, ...) as comma-separated values.
#pragma once
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace granmps {

// A CSV file read back: the header's names and a column of numbers for each; a cell that is not
// a number (a status word) reads as NaN; lines that start with '#' are comments.
struct CsvTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;

  std::size_t rows() const { return columns.empty() ? 0 : columns[0].size(); }
  bool has(const std::string& name) const;
  // Throws std::runtime_error naming the column where the table has none of that name.
  const std::vector<double>& operator[](const std::string& name) const;
};

// Parses CSV text; `origin` names it in the std::runtime_error of a ragged row or a cut number.
CsvTable parse_csv(const std::string& text, const std::string& origin);
// Reads and parses a CSV file (std::runtime_error naming it when it cannot be read).
CsvTable read_csv(const std::filesystem::path& file);

// Writes a whole table at once, atomically, in CsvWriter's format: the header, then the values
// row by row (values.size() a multiple of header.size()). For a table written as a whole (a
// frame's grid), where CsvWriter's flush per row would cost a system call a row. Throws as
// CsvWriter does.
void write_csv(const std::filesystem::path& file, const std::vector<std::string>& header,
               const std::vector<double>& values);

class CsvWriter {
 public:
  // Creates (truncates) the file and writes the header line. Throws std::runtime_error naming the
  // file if it cannot be written, std::logic_error if a column name holds a comma, quote or
  // line break (they would shift the columns).
  CsvWriter(std::filesystem::path file, const std::vector<std::string>& header);

  // Continues a file that this writer wrote before (a restarted run): keeps the header, which
  // must equal header, and the first keep_rows rows, drops the rest, and appends from there.
  static CsvWriter resume(std::filesystem::path file, const std::vector<std::string>& header,
                          std::size_t keep_rows);

  // Writes one row in full round-trip precision and flushes it, so that a killed run leaves only
  // complete rows. Throws std::logic_error if values.size() differs from the header's.
  void row(const std::vector<double>& values);

 private:
  CsvWriter(std::filesystem::path file, std::size_t columns);
  void check_stream() const;

  std::filesystem::path file_;
  std::ofstream out_;
  std::size_t columns_;
};

}  // namespace granmps
