#include "io/pvd.hpp"

#include <iterator>
#include <utility>

#include <fmt/format.h>

#include "io/atomic_file.hpp"
#include "io/vtu.hpp"

namespace granmps {

PvdSeries::PvdSeries(std::filesystem::path pvd_file) : pvd_file_(std::move(pvd_file)) {}

std::vector<double> PvdSeries::times() const {
  std::vector<double> t;
  for (const auto& e : entries_) t.push_back(e.time);
  return t;
}

std::vector<std::string> PvdSeries::files() const {
  std::vector<std::string> f;
  for (const auto& e : entries_) f.push_back(e.file);
  return f;
}

void PvdSeries::restore(const std::vector<double>& times, const std::vector<std::string>& files) {
  entries_.clear();
  for (std::size_t i = 0; i < times.size() && i < files.size(); ++i)
    entries_.push_back(Entry{times[i], files[i]});
}

void PvdSeries::add(double time, const std::string& vtu_relative_name) {
  entries_.push_back(Entry{time, vtu_relative_name});
  std::string text =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
      "<Collection>\n";
  // {} is the shortest representation that reads back to the same double.
  for (const auto& e : entries_)
    fmt::format_to(std::back_inserter(text),
                   "<DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>\n", e.time,
                   xml_escape(e.file));
  text += "</Collection>\n</VTKFile>\n";
  write_text_atomically(pvd_file_, text);
}

}  // namespace granmps
