#include "analysis/grid_output.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "io/csv.hpp"
#include "io/vti.hpp"

namespace granmps {

namespace {

// More nodes than this is a grid spacing mistaken for a particle's: some 200 bytes a node.
constexpr double max_grid_nodes = 2e7;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

bool case_writes_grid(const CaseParams& p) {
  if (p.given("grid.write")) return p.boolean("grid.write");
  const std::string& type = p.string("case.type");
  return p.integer("case.dimension") == 2 && (type == "column" || type == "incline");
}

std::string kernel_width_warning(double w, double l0) {
  const double k = w / l0;
  if (std::abs(k - std::round(k)) <= 1e-9 * std::max(1.0, k) && std::round(k) >= 1.0) return "";
  return fmt::format(
      "grid.kernel_width = {:.4g} m is not a whole number of spacings (l0 = {:.4g} m): the grid "
      "reproduces a lattice's constant and linear fields only to within the kernel's aliasing, "
      "not exactly (docs/method.md, Fields on a grid)",
      w, l0);
}

template <int D>
GridSpec<D> case_grid(const CaseParams& p, const CaseInfo& info, const ParticleSet<D>& ps,
                      double density, bool periodic_x) {
  const double l0 = info.spacing;
  GridSpec<D> g;
  g.spacing = p.given("grid.spacing") ? p.number("grid.spacing") : 2.0 * l0;
  // w = h by default: the node sums of the kernel are then exact (grid_fields.hpp), so the grid
  // integrates the density to the mass and its bilinear interpolation misses no detail of the
  // fields finer than the nodes; PIV's windows of twice the vector spacing (50% overlap) smooth
  // alike.
  g.kernel_width = p.given("grid.kernel_width") ? p.number("grid.kernel_width") : g.spacing;
  g.material_density = density;
  g.particle_mass = density;
  for (int a = 0; a < D; ++a) g.particle_mass *= l0;
  const double h = g.spacing, w = g.kernel_width;
  const double length = info.domain_x_hi - info.domain_x_lo;
  g.origin[0] = info.domain_x_lo;
  if (periodic_x) {
    g.period_x = length;
    if (length < 4.0 * w)
      p.fail("grid.kernel_width",
             fmt::format("the kernel's support 4 w exceeds the periodic length {:.4g} m", length));
    g.count[0] = std::max(1, static_cast<int>(std::ceil(length / h - 1e-9)));
  } else {
    g.count[0] = static_cast<int>(std::floor(length / h + 1e-9)) + 1;
  }
  // The walls: the tank's ends (none where x wraps), the floor, the side walls in 3D.
  g.wall_lo[0] = info.domain_x_lo;
  g.wall_hi[0] = info.domain_x_hi;
  g.has_wall_lo[0] = g.has_wall_hi[0] = !periodic_x;
  g.has_wall_lo[1] = true;
  if constexpr (D == 3) {
    g.wall_hi[2] = info.width;
    g.has_wall_lo[2] = g.has_wall_hi[2] = true;
  }
  double top = 0.0;
  const auto& x = ps.position();
  const auto& kind = ps.kind();
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (is_fluid(kind[i])) top = std::max(top, x[i][1] + 0.5 * l0);
  g.count[1] = static_cast<int>(std::ceil((top + 2.0 * w) / h - 1e-9)) + 1;
  if constexpr (D == 3) g.count[2] = static_cast<int>(std::floor(info.width / h + 1e-9)) + 1;
  if (static_cast<double>(g.nodes()) > max_grid_nodes)
    p.fail("grid.spacing", fmt::format("the grid would have {:.3g} nodes (at most {:.0g})",
                                       static_cast<double>(g.nodes()), max_grid_nodes));
  return g;
}

template <int D>
std::vector<std::string> grid_csv_columns() {
  std::vector<std::string> c = {"x_m", "y_m"};
  if constexpr (D == 3) c.emplace_back("z_m");
  for (const char* v : {"u_m_s", "v_m_s", "w_m_s"}) {
    if (c.size() == static_cast<std::size_t>(2 * D)) break;
    c.emplace_back(v);
  }
  for (const char* f : {"speed_m_s", "p_Pa", "tau_xy_Pa", "shear_rate_1_s", "I", "mu",
                        "solid_fraction", "fill", "density_kg_m3"})
    c.emplace_back(f);
  return c;
}

template <int D>
void write_grid_csv(const std::filesystem::path& file, const GridSpec<D>& g,
                    const GridFields<D>& f) {
  const std::vector<std::string> columns = grid_csv_columns<D>();
  std::vector<double> values;
  values.reserve(g.nodes() * columns.size());
  for (std::size_t n = 0; n < g.nodes(); ++n) {
    const Vec<D> X = g.node(n);
    for (int a = 0; a < D; ++a) values.push_back(X[a]);
    for (int a = 0; a < D; ++a) values.push_back(f.velocity[n][a]);
    for (const auto* v : {&f.speed, &f.pressure, &f.tau_xy, &f.shear_rate, &f.I, &f.mu,
                          &f.solid_fraction, &f.fill, &f.density})
      values.push_back((*v)[n]);
  }
  write_csv(file, columns, values);
}

template <int D>
void write_grid_vti(const std::filesystem::path& file, const GridSpec<D>& g, const GridFields<D>& f,
                    double time) {
  ImageGrid image;
  for (int a = 0; a < 3; ++a) image.spacing[static_cast<std::size_t>(a)] = g.spacing;
  for (int a = 0; a < D; ++a) {
    image.origin[static_cast<std::size_t>(a)] = g.origin[a];
    image.counts[static_cast<std::size_t>(a)] = g.count[a];
  }
  std::vector<double> velocity(3 * g.nodes(), 0.0);
  for (std::size_t n = 0; n < g.nodes(); ++n)
    for (int a = 0; a < D; ++a) velocity[3 * n + static_cast<std::size_t>(a)] = f.velocity[n][a];
  write_vti(file, image, time,
            {{"speed", 1, &f.speed, nullptr},
             {"velocity", 3, &velocity, nullptr},
             {"pressure", 1, &f.pressure, nullptr},
             {"tau_xy", 1, &f.tau_xy, nullptr},
             {"shear_rate", 1, &f.shear_rate, nullptr},
             {"I", 1, &f.I, nullptr},
             {"mu", 1, &f.mu, nullptr},
             {"solid_fraction", 1, &f.solid_fraction, nullptr},
             {"fill", 1, &f.fill, nullptr},
             {"density", 1, &f.density, nullptr},
             {"material", 1, nullptr, &f.material}});
}

template <int D>
GridSeries<D>::GridSeries(GridSpec<D> spec, double time_window, std::filesystem::path run_dir)
    : spec_(std::move(spec)),
      window_(time_window),
      dir_(std::move(run_dir)),
      pvd_(dir_ / "grid.pvd") {}

template <int D>
void GridSeries<D>::open(const Checkpoint* resume) {
  std::filesystem::create_directories(dir_ / "grid");
  if (!resume || !resume->reals.count("grid/pvd_times")) return;
  std::vector<std::string> files;
  std::string names = resume->text("grid/pvd_files");
  for (std::size_t b = 0, e; b < names.size(); b = e + 1) {
    e = names.find('\n', b);
    if (e == std::string::npos) e = names.size();
    files.push_back(names.substr(b, e - b));
  }
  pvd_.restore(resume->real_block("grid/pvd_times"), files);
  const auto& state = resume->real_block("grid/state");
  const auto& sums = resume->real_block("grid/window_sums");
  if (state.size() == 2) seconds_ = state[1];
  // A partial window of the same grid goes on; of another one (a changed key), it starts again.
  if (state.size() == 2 && sums.size() == spec_.nodes() * grid_sums_per_node<D>) {
    weight_ = state[0];
    sums_ = sums;
  }
}

template <int D>
void GridSeries<D>::after_step(const ParticleSet<D>& ps, double t, double dt, double t_out) {
  if (!in_window(t, t_out)) return;
  const auto t0 = std::chrono::steady_clock::now();
  const double weight = std::min(dt, t - (t_out - window_));
  coarse_grain(ps, spec_, scratch_);
  if (sums_.size() != scratch_.size()) sums_.assign(scratch_.size(), 0.0);
  for (std::size_t k = 0; k < sums_.size(); ++k) sums_[k] += weight * scratch_[k];
  weight_ += weight;
  seconds_ += seconds_since(t0);
}

template <int D>
void GridSeries<D>::write_frame(const ParticleSet<D>& ps, double t, long frame) {
  const auto t0 = std::chrono::steady_clock::now();
  GridFields<D> f;
  if (weight_ > 0.0) {
    f = grid_fields(spec_, sums_, weight_);
  } else {
    coarse_grain(ps, spec_, scratch_);
    f = grid_fields(spec_, scratch_, 1.0);
  }
  sums_.assign(sums_.size(), 0.0);
  weight_ = 0.0;
  const std::string name = fmt::format("grid/grid_{:05d}", frame);
  write_grid_vti(dir_ / (name + ".vti"), spec_, f, t);
  write_grid_csv(dir_ / (name + ".csv"), spec_, f);
  pvd_.add(t, name + ".vti");
  seconds_ += seconds_since(t0);
}

template <int D>
void GridSeries<D>::store(Checkpoint& c) const {
  c.reals["grid/pvd_times"] = pvd_.times();
  std::string names;
  for (const auto& f : pvd_.files()) names += f + '\n';
  c.texts["grid/pvd_files"] = names;
  c.reals["grid/state"] = {weight_, seconds_};
  c.reals["grid/window_sums"] = sums_;
}

template <int D>
void GridSeries<D>::summarize(nlohmann::json& j) const {
  nlohmann::json g;
  g["spacing_m"] = spec_.spacing;
  g["kernel_width_m"] = spec_.kernel_width;
  g["kernel"] = "cubic B-spline, phi(r) = prod_a B3(r_a / w) / w, support +-2 w";
  g["time_window_s"] = window_;
  g["origin_m"] = std::vector<double>(spec_.origin.v, spec_.origin.v + D);
  g["nodes"] = std::vector<int>(spec_.count.begin(), spec_.count.end());
  g["material_fill"] = grid_material_fill;
  g["wall_seconds"] = seconds_;
  j["grid"] = g;
}

template <int D>
std::optional<GridSeries<D>> case_grid_series(const CaseParams& p, const CaseInfo& info,
                                              const ParticleSet<D>& ps, double density,
                                              bool periodic_x,
                                              const std::filesystem::path& run_dir) {
  if (!case_writes_grid(p)) return std::nullopt;
  return GridSeries<D>(case_grid(p, info, ps, density, periodic_x), p.number("grid.time_window"),
                       run_dir);
}

template GridSpec<2> case_grid<2>(const CaseParams&, const CaseInfo&, const ParticleSet<2>&, double,
                                  bool);
template GridSpec<3> case_grid<3>(const CaseParams&, const CaseInfo&, const ParticleSet<3>&, double,
                                  bool);
template std::vector<std::string> grid_csv_columns<2>();
template std::vector<std::string> grid_csv_columns<3>();
template void write_grid_csv<2>(const std::filesystem::path&, const GridSpec<2>&,
                                const GridFields<2>&);
template void write_grid_csv<3>(const std::filesystem::path&, const GridSpec<3>&,
                                const GridFields<3>&);
template void write_grid_vti<2>(const std::filesystem::path&, const GridSpec<2>&,
                                const GridFields<2>&, double);
template void write_grid_vti<3>(const std::filesystem::path&, const GridSpec<3>&,
                                const GridFields<3>&, double);
template class GridSeries<2>;
template class GridSeries<3>;
template std::optional<GridSeries<2>> case_grid_series<2>(const CaseParams&, const CaseInfo&,
                                                          const ParticleSet<2>&, double, bool,
                                                          const std::filesystem::path&);
template std::optional<GridSeries<3>> case_grid_series<3>(const CaseParams&, const CaseInfo&,
                                                          const ParticleSet<3>&, double, bool,
                                                          const std::filesystem::path&);

}  // namespace granmps
