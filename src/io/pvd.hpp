// ParaView collection (.pvd) listing the VTU snapshots of a run with their times, so that the
// time axis in ParaView is physical time rather than the file index.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace granmps {

class PvdSeries {
 public:
  explicit PvdSeries(std::filesystem::path pvd_file);

  // Records a snapshot (vtu_relative_name is relative to the .pvd's directory) and rewrites the
  // whole .pvd atomically, so that the file on disk is always complete and current. Throws
  // std::runtime_error naming the file on I/O failure.
  void add(double time, const std::string& vtu_relative_name);

  // The snapshots recorded so far, for a checkpoint; restore() sets them back (without writing).
  std::vector<double> times() const;
  std::vector<std::string> files() const;
  void restore(const std::vector<double>& times, const std::vector<std::string>& files);

 private:
  struct Entry {
    double time;
    std::string file;
  };
  std::filesystem::path pvd_file_;
  std::vector<Entry> entries_;
};

}  // namespace granmps
