// What `granmps run` carries from step to step besides the particles and the solver's clock:
// counters, output schedule, the stop time and the phase timings. All of it goes into the
// checkpoint, so that a restarted run continues bit-identically.
#pragma once
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "analysis/measures.hpp"
#include "cases/builder.hpp"
#include "io/checkpoint.hpp"
#include "solver/solver.hpp"

namespace granmps {

// The stop time, followed step by step without keeping the history (memory stays flat on long
// runs): the first time after the kinetic-energy peak from which the energy stays below
// fraction * peak; NaN while it is still above.
struct StopTime {
  double fraction = 1e-3;
  double peak = -1.0;  // largest kinetic energy so far
  double stop = std::nan("");

  void add(double t, double ke) {
    if (ke > peak) {
      peak = ke;
      stop = std::nan("");
    } else if (ke >= fraction * peak) {
      stop = std::nan("");
    } else if (std::isnan(stop)) {
      stop = t;  // the first sample below after the last one above
    }
  }
};

struct LoopState {
  double steps = 0, ppe_iterations = 0, viscosity_iterations = 0, retried_steps = 0, escaped = 0,
         neighbor_builds = 0;
  double next_output = 0.0;   // s
  double wall_seconds = 0.0;  // before this invocation (a restarted run)
  double loop_seconds = 0.0;  // of the time loop, before this invocation
  long frame = 0, next_profile = 0, series_rows = 0;
  StopTime stop;
  // Wall s per solver phase, then output (frames, series, profiles, checkpoints) and the
  // per-step backup of the state for retries.
  std::vector<double> phase_seconds = std::vector<double>(phase_count + 2, 0.0);
  // Summed over the steps: StepStats::work (particles, list entries, PPE entries), then
  // StepStats::wall_work.
  std::array<double, 6> work{};

  // The "run/..." blocks of a checkpoint.
  void store(Checkpoint& c) const;
  // Throws CheckpointError when a block is missing or has the wrong size.
  void load(const Checkpoint& c);
};

// Adds to a summary the steps' work (LoopState::work) per step, and the walls' (wall and dummy
// particles') share of it: of the particles, of the neighbour-list entries (their own lists)
// and of the PPE matrix entries (their rows); and an estimate of their share of the loop's
// time: each phase's time times the share of its work done for the walls (the list share for
// the neighbour search and the free surface, the PPE share for its assembly and solve, the
// particle share for the state's backup; the other phases work on the material only).
void add_work_summary(const LoopState& st, nlohmann::json& summary);

// Adds to a summary the time loop's figures: its steps, retries and escaped particles, its wall
// time (loop_seconds) by phase, the speed in particle-steps and material particle-steps per
// second (material: the material particles, walls and dummies being cost, not work), the wall
// time per simulated second, the solves' iterations a step, the steps that built their lists,
// and add_work_summary's.
void add_loop_summary(const LoopState& st, double loop_seconds, double simulated_seconds,
                      double material_particles, nlohmann::json& summary);

// The lines of a checkpoint's text block (the frames' files), and back.
std::vector<std::string> split_lines(const std::string& s);
std::string join_lines(const std::vector<std::string>& v);

// The time series' columns; a 3D run adds the front and the height at mid-width and beside the
// side walls, a cylinder the spread of its front over the azimuth (FlowMeasures).
std::vector<std::string> series_columns(bool across_width, bool cylinder);

// Adds to a summary the flow's figures of a case in `dimension` D: the front, tip and height
// with their definitions, the kinetic energy and peak speed, and for a column the runout, the
// final height and the stop time (from stop, in s and in units of sqrt(H0/g)).
void add_flow_summary(const CaseInfo& info, int dimension, const FlowMeasures& fm,
                      const StopTime& stop, nlohmann::json& j);

}  // namespace granmps
