#include "commands/run_state.hpp"

#include <algorithm>
#include <cstdint>

namespace granmps {

void LoopState::store(Checkpoint& c) const {
  c.reals["run/counters"] = {steps,         ppe_iterations, viscosity_iterations,
                             retried_steps, escaped,        neighbor_builds};
  c.reals["run/next_output"] = {next_output};
  c.reals["run/wall_seconds"] = {wall_seconds};
  c.reals["run/loop_seconds"] = {loop_seconds};
  c.ints["run/frame"] = {static_cast<std::int32_t>(frame)};
  c.ints["run/next_profile"] = {static_cast<std::int32_t>(next_profile)};
  c.ints["run/series_rows"] = {static_cast<std::int32_t>(series_rows)};
  c.reals["run/stop_time"] = {stop.peak, stop.stop};
  c.reals["run/phase_seconds"] = phase_seconds;
  c.reals["run/work"] = std::vector<double>(work.begin(), work.end());
}

void LoopState::load(const Checkpoint& c) {
  const auto& k = c.real_block("run/counters");
  if (k.size() != 6) throw CheckpointError(c.source.string() + ": malformed run counters");
  steps = k[0];
  ppe_iterations = k[1];
  viscosity_iterations = k[2];
  retried_steps = k[3];
  escaped = k[4];
  neighbor_builds = k[5];
  next_output = c.real("run/next_output");
  wall_seconds = c.real("run/wall_seconds");
  loop_seconds = c.real("run/loop_seconds");
  frame = c.integer("run/frame");
  next_profile = c.integer("run/next_profile");
  series_rows = c.integer("run/series_rows");
  const auto& k_stop = c.real_block("run/stop_time");
  if (k_stop.size() != 2) throw CheckpointError(c.source.string() + ": malformed stop time");
  stop.peak = k_stop[0];
  stop.stop = k_stop[1];
  phase_seconds = c.real_block("run/phase_seconds");
  if (phase_seconds.size() != phase_count + 2)
    throw CheckpointError(c.source.string() + ": malformed phase timings");
  const auto& w = c.real_block("run/work");
  if (w.size() != work.size()) throw CheckpointError(c.source.string() + ": malformed work");
  std::copy(w.begin(), w.end(), work.begin());
}

void add_work_summary(const LoopState& st, nlohmann::json& j) {
  if (st.steps <= 0) return;
  const auto& w = st.work;
  const auto share = [&](int k) { return w[k] > 0 ? w[k + 3] / w[k] : 0.0; };
  const auto phase = [&](int ph) { return st.phase_seconds[static_cast<std::size_t>(ph)]; };
  double loop = 0.0;
  for (int ph = 0; ph < phase_count; ++ph) loop += phase(ph);
  loop += phase(phase_count + 1);
  const double wall_time = (phase(phase_neighbors) + phase(phase_free_surface)) * share(1) +
                           (phase(phase_ppe_assembly) + phase(phase_ppe_solve)) * share(2) +
                           phase(phase_count + 1) * share(0);
  j["particles_mean"] = w[0] / st.steps;
  j["wall_particles_mean"] = w[3] / st.steps;
  j["neighbour_list_entries_mean"] = w[1] / st.steps;
  j["wall_neighbour_list_entries_mean"] = w[4] / st.steps;
  j["ppe_matrix_entries_mean"] = w[2] / st.steps;
  j["wall_ppe_matrix_entries_mean"] = w[5] / st.steps;
  j["walls_share"] = {
      {"particles", share(0)},
      {"neighbour_list_entries", share(1)},
      {"ppe_matrix_entries", share(2)},
      {"definition",
       "wall and dummy particles' share of the particles, of the neighbour-list entries (their "
       "own lists) and of the PPE matrix entries (their rows), over all steps; "
       "walls_time_share_estimate: of the steps' wall time, each phase's time times the walls' "
       "share of its work (lists for the search and the free surface, PPE entries for the PPE, "
       "particles for the backup; the other phases work on the material)"}};
  j["walls_time_share_estimate"] = loop > 0.0 ? wall_time / loop : 0.0;
}

void add_loop_summary(const LoopState& st, double loop_seconds, double simulated_seconds,
                      double material_particles, nlohmann::json& j) {
  j["steps"] = st.steps;
  j["retried_steps"] = st.retried_steps;
  j["escaped_particles"] = st.escaped;
  j["loop_wall_seconds"] = loop_seconds;
  // The particles vary where the walls follow the material: counted step by step.
  j["particle_steps_per_second"] = loop_seconds > 0 ? st.work[0] / loop_seconds : 0.0;
  add_work_summary(st, j);
  j["material_particle_steps_per_second"] =
      loop_seconds > 0 ? material_particles * st.steps / loop_seconds : 0.0;
  j["wall_seconds_per_simulated_second"] =
      simulated_seconds > 0 ? loop_seconds / simulated_seconds : 0.0;
  j["ppe_iterations_per_step"] = st.steps > 0 ? st.ppe_iterations / st.steps : 0.0;
  j["viscosity_iterations_per_step"] = st.steps > 0 ? st.viscosity_iterations / st.steps : 0.0;
  // Steps that built their neighbour lists (numerics.neighbor_lists), on process 0.
  j["neighbor_builds"] = st.neighbor_builds;
  nlohmann::json phases;
  for (int ph = 0; ph < phase_count; ++ph)
    phases[phase_names[ph]] = st.phase_seconds[static_cast<std::size_t>(ph)];
  phases["output"] = st.phase_seconds[phase_count];
  phases["step_backup"] = st.phase_seconds[phase_count + 1];
  j["phase_wall_seconds"] = phases;
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (begin < s.size()) {
    const std::size_t end = s.find('\n', begin);
    out.push_back(s.substr(begin, end - begin));
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return out;
}

std::string join_lines(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + '\n';
  return s;
}

std::vector<std::string> series_columns(bool across_width, bool cylinder) {
  std::vector<std::string> columns = {"t_s",           "t_star",
                                      "dt_s",          "ppe_iterations",
                                      "ppe_residual",  "viscosity_iterations",
                                      "max_speed_m_s", "kinetic_energy",
                                      "front_m",       "tip_m",
                                      "height_m",      "surface_particles"};
  if (across_width)
    for (const char* c : {"front_mid_m", "front_wall_m", "height_mid_m", "height_wall_m"})
      columns.emplace_back(c);
  if (cylinder) columns.emplace_back("front_spread_m");
  return columns;
}

void add_flow_summary(const CaseInfo& info, int dimension, const FlowMeasures& fm,
                      const StopTime& stop, nlohmann::json& j) {
  const double t_ref = info.H0 > 0.0 ? std::sqrt(info.H0 / info.gravity) : 1.0;
  j["front_m"] = fm.front;
  j["tip_m"] = fm.tip;
  if (info.front_thickness > 0.0) {
    j["front_thickness_m"] = info.front_thickness;
    j["front_definition"] =
        "front_m: the furthest point where the surface h(x) is at least front_thickness_m "
        "high; tip_m: the leading edge of the deposit's furthest particle (docs/method.md, "
        "Quantities)";
    j["front_interpolated_below_spacing"] =
        info.front_thickness > 0.0 && info.front_thickness < info.spacing;
  }
  j["height_m"] = fm.height;
  if (info.cylinder) {
    j["shape"] = "cylinder";
    j["quarter"] = info.quarter;
    j["R0_m"] = info.L0;
    j["front_spread_m"] = fm.front_spread;
    j["cylinder_definition"] =
        "front_m: the front radius from the axis, the mean over the azimuthal sectors of "
        "their fronts (front_spread_m: their standard deviation); runout = (R_inf - R0)/R0; "
        "height_m on the axis (docs/method.md, Quantities)";
  }
  if (dimension == 3 && info.width > 0.0 && !info.cylinder) {
    j["width_m"] = info.width;
    j["front_mid_m"] = fm.front_mid;
    j["front_wall_m"] = fm.front_wall;
    j["height_mid_m"] = fm.height_mid;
    j["height_wall_m"] = fm.height_wall;
    j["across_width_definition"] =
        "3D: front_m and height_m are those of the surface averaged over strips one spacing "
        "wide across the width; _mid_m in the middle strip, _wall_m in the strips beside the "
        "side walls (docs/method.md, Quantities)";
  }
  j["kinetic_energy"] = fm.kinetic_energy;
  j["kinetic_energy_unit"] = dimension == 2 ? "J/m" : "J";
  j["max_speed_m_s"] = fm.max_speed;
  if (info.type == "tank") {
    j["column_width_m"] = info.L0;
    j["column_height_m"] = info.H0;
  }
  if (info.type == "column") {
    j["aspect_ratio"] = info.aspect_ratio;
    j["L0_m"] = info.L0;
    j["H0_m"] = info.H0;
    j["symmetric"] = info.symmetric;
    j["runout"] = (fm.front - info.L0) / info.L0;
    j["tip_runout"] = (fm.tip - info.L0) / info.L0;
    j["final_height_m"] = fm.height;
    j["final_height_over_L0"] = fm.height / info.L0;
    const double ts = stop.stop;
    j["stop_time_s"] = std::isnan(ts) ? nlohmann::json(nullptr) : nlohmann::json(ts);
    j["stop_time_star"] = std::isnan(ts) ? nlohmann::json(nullptr) : nlohmann::json(ts / t_ref);
    j["time_unit_s"] = t_ref;
  }
}

}  // namespace granmps
