// Shared by the validation tests: run a case into a temporary run directory and load what it
// leaves (summary.json, timeseries.csv, the last frame).
#pragma once
#include <omp.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "cases/params.hpp"
#include "commands/run.hpp"
#include "core/interpolate.hpp"
#include "io/csv.hpp"
#include "io/vtu_reader.hpp"
#include "solver/solver.hpp"

namespace granmps::testing {

namespace fs = std::filesystem;

inline const fs::path kSourceDir = GRANMPS_SOURCE_DIR;
// Copies of ../shared/reference (the project's reference data: Martin & Moyce 1952), kept in the
// repository so that a clone tests on its own; a test checks that they equal the originals
// where those are present.
inline const fs::path kReferenceDir = kSourceDir / "tests" / "data";
inline const fs::path kSharedReferenceDir = kSourceDir / ".." / "shared" / "reference";

inline std::string slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

using Table = CsvTable;  // io/csv.hpp

inline double gravity_magnitude(const CaseParams& p) {
  double g2 = 0.0;
  for (double c : p.numbers("gravity.vector")) g2 += c * c;
  return std::sqrt(g2);
}

// Runs a shell command line; returns its exit status and output (stdout and stderr).
inline std::pair<int, std::string> shell(const std::string& command) {
  const std::string line = command + " 2>&1";
  FILE* p = ::popen(line.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run " + command);
  std::string out;
  char buf[4096];
  while (const std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = ::pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// Mean velocity along x of the material particles of a frame, m/s.
inline double mean_velocity(const VtuFrame& f) {
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < f.points.size(); ++i)
    if (f.scalars.at("kind")[i] == 0.0) {
      sum += f.vectors.at("velocity")[i][0];
      ++n;
    }
  return n > 0 ? sum / n : 0.0;
}

// The rows of a layer that stays on its lattice (an incline): each row's mean height and mean
// velocity along x, from the base up; rows are l0 apart from y = l0/2.
inline std::vector<std::pair<double, double>> row_profile(const VtuFrame& f, double l0) {
  std::map<long, std::pair<double, double>> sum;  // row -> (sum y, sum u)
  std::map<long, int> count;
  for (std::size_t i = 0; i < f.points.size(); ++i) {
    if (f.scalars.at("kind")[i] != 0.0) continue;
    const long row = std::lround(f.points[i][1] / l0 - 0.5);
    sum[row].first += f.points[i][1];
    sum[row].second += f.vectors.at("velocity")[i][0];
    ++count[row];
  }
  std::vector<std::pair<double, double>> rows;
  for (const auto& [row, s] : sum) rows.emplace_back(s.first / count[row], s.second / count[row]);
  return rows;
}

// What a run leaves behind, loaded into memory.
struct RunOutput {
  nlohmann::json summary;
  std::string failure;  // StepFailure message, empty if the run completed
  std::string series_text;
  Table series;
  VtuFrame last_frame;
  std::vector<VtuFrame> late_frames;            // the frames at or after frames_from (run_and_load)
  std::map<std::string, std::string> profiles;  // profiles/*.csv by file name
  Table regimes;                                // regimes.csv, where the run wrote it
  double wall_s = 0.0;
};

// The one way these tests run a case: into a fresh temporary run directory, then load
// summary.json, timeseries.csv, the last frame of frames.pvd and the frames at or after
// frames_from (s). The directory is removed afterwards unless GRANMPS_KEEP_RUNS is set (to look
// at a failing run in ParaView). threads > 0 sets the OpenMP thread count for this run only; 0
// keeps OMP_NUM_THREADS.
inline RunOutput run_and_load(const CaseParams& params, const std::string& tag, int threads = 0,
                              double frames_from = std::numeric_limits<double>::infinity()) {
  const fs::path dir =
      fs::temp_directory_path() / fmt::format("granmps_validation_{}_{}", tag, ::getpid());
  RunOptions opt;
  opt.out_dir = dir;
  opt.quiet = true;
  opt.force = true;
  opt.threads = threads;
  const int threads_before = omp_get_max_threads();  // run_case sets it for the whole process
  RunOutput out;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    run_case(params, opt);
  } catch (const StepFailure& e) {
    out.failure = e.what();  // summary.json and the frames so far are still written
  }
  omp_set_num_threads(threads_before);
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.summary = nlohmann::json::parse(slurp(dir / "summary.json"));
  out.series_text = slurp(dir / "timeseries.csv");
  out.series = parse_csv(out.series_text, (dir / "timeseries.csv").string());
  const auto frames = read_pvd(dir / "frames.pvd");
  if (frames.empty()) throw std::runtime_error((dir / "frames.pvd").string() + ": no frames");
  out.last_frame = read_vtu(dir / frames.back().second);
  for (const auto& [t, file] : frames)
    if (t >= frames_from) out.late_frames.push_back(read_vtu(dir / file));
  if (fs::exists(dir / "regimes.csv")) out.regimes = read_csv(dir / "regimes.csv");
  if (fs::exists(dir / "profiles"))
    for (const auto& e : fs::directory_iterator(dir / "profiles"))
      out.profiles[e.path().filename().string()] = slurp(e.path());
  if (std::getenv("GRANMPS_KEEP_RUNS")) {
    std::printf("  run directory kept: %s\n", dir.string().c_str());
  } else {
    fs::remove_all(dir);
  }
  std::printf("  %s: %s, %lld steps, %lld particles, %lld thread(s), %.1f s wall\n", tag.c_str(),
              out.summary.value("status", "?").c_str(), out.summary.value("steps", -1LL),
              out.summary.value("particles", -1LL), out.summary.value("threads", -1LL), out.wall_s);
  return out;
}

}  // namespace granmps::testing
