// The outputs of the flow regimes of a run (analysis/regimes.hpp): the regime field of the
// frames, regimes.csv (each region's statistics at the time-series rows), interface/ (the
// static-flowing interface at the frames) and profiles/flowing_fit_t<t*>.csv (the flowing layer's
// straight-line fit on each section at the profile times).
#pragma once
#include <filesystem>
#include <optional>

#include "analysis/regimes.hpp"
#include "cases/builder.hpp"
#include "io/csv.hpp"

namespace granmps {

template <int D>
class RegimeOutputs {
 public:
  // Opens regimes.csv, or continues it after keep_rows rows (a restarted run). writes = false:
  // no file (a distributed run's processes but the writing one, which only advance()).
  RegimeOutputs(const CaseInfo& info, const Vec<D>& gravity, double density,
                const std::filesystem::path& run_dir, std::optional<std::size_t> keep_rows,
                bool writes = true);

  // Registers the averages that the classification reads, before a checkpoint is loaded.
  static void register_fields(ParticleSet<D>& particles) { register_regime_averages(particles); }
  // After each step of dt: the averages (advance_regime_averages).
  void advance(ParticleSet<D>& particles, double dt);
  // Sets the regime field; before any of the writers below at a time.
  void classify(ParticleSet<D>& particles) const;
  void row(const ParticleSet<D>& particles, double time);
  void interface(const ParticleSet<D>& particles, double time, long frame) const;
  void fits(const ParticleSet<D>& particles, double time) const;

  static std::vector<std::string> interface_columns();
  static std::vector<std::string> fit_columns();

 private:
  double t_star(double time) const { return time / t_ref_; }

  const CaseInfo& info_;
  Vec<D> gravity_;
  double density_, t_ref_;
  RegimeThresholds thresholds_;
  std::filesystem::path dir_;
  std::optional<CsvWriter> csv_;
  bool fresh_;  // no step averaged yet (a run from its start)
};

}  // namespace granmps

namespace granmps {

// `granmps regimes RUN_DIR`: each region's statistics from regimes.csv, averaged over the rows
// within window/2 of each t*, as a table (or JSON), with the seed's two findings checked: the
// free-falling top's mean |tau_xy| against the quasi-static core's, and the core's against the
// flowing layer's.
struct RegimeTableOptions {
  std::filesystem::path run_dir;
  std::vector<double> t_stars = {1.0, 2.0};
  double window = 0.1;  // in t* (time / sqrt(H0/g))
  bool json = false;
};

// Returns exit_ok; std::runtime_error naming the file where regimes.csv is missing or holds no
// row in a window.
int print_regime_table(const RegimeTableOptions& options);

}  // namespace granmps
