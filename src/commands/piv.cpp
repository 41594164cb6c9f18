#include "commands/piv.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/exit_codes.hpp"
#include "io/csv.hpp"
#include "io/vtu_reader.hpp"

namespace granmps {

namespace fs = std::filesystem;

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t b = 0;
  for (;;) {
    const auto e = line.find(',', b);
    cells.push_back(trim(line.substr(b, e == std::string::npos ? std::string::npos : e - b)));
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return cells;
}

// The grid of a grid CSV: its distinct coordinates along each axis and the node of each row.
struct GridTable {
  std::array<std::vector<double>, 3> axes;  // sorted distinct x, y, z (z: {0} in 2D)
  std::vector<double> u, v;                 // per node, x fastest
  int dimension = 2;

  std::size_t index(std::size_t i, std::size_t j, std::size_t k) const {
    return i + axes[0].size() * (j + axes[1].size() * k);
  }
};

GridTable read_grid(const fs::path& file) {
  CsvTable t;
  try {
    t = read_csv(file);
  } catch (const std::runtime_error& e) {
    throw PivError(e.what());
  }
  for (const char* c : {"x_m", "y_m", "u_m_s", "v_m_s"})
    if (!t.has(c))
      throw PivError(fmt::format(
          "{}: no column {}: not a grid CSV of granmps (grid/grid_NNNNN.csv)", file.string(), c));
  GridTable g;
  g.dimension = t.has("z_m") ? 3 : 2;
  const std::array<const char*, 3> names = {"x_m", "y_m", "z_m"};
  for (int a = 0; a < g.dimension; ++a) {
    auto c = t[names[static_cast<std::size_t>(a)]];
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
    g.axes[static_cast<std::size_t>(a)] = c;
  }
  if (g.dimension == 2) g.axes[2] = {0.0};
  const std::size_t nodes = g.axes[0].size() * g.axes[1].size() * g.axes[2].size();
  if (nodes != t.rows() || g.axes[0].size() < 2 || g.axes[1].size() < 2)
    throw PivError(fmt::format("{}: {} rows do not make a regular grid of at least 2 x 2 nodes",
                               file.string(), t.rows()));
  g.u.assign(nodes, std::nan(""));
  g.v.assign(nodes, std::nan(""));
  const auto at = [&](int a, double x) {
    const auto& ax = g.axes[static_cast<std::size_t>(a)];
    return static_cast<std::size_t>(std::lower_bound(ax.begin(), ax.end(), x) - ax.begin());
  };
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const std::size_t k = g.dimension == 3 ? at(2, t["z_m"][r]) : 0;
    g.u[g.index(at(0, t["x_m"][r]), at(1, t["y_m"][r]), k)] = t["u_m_s"][r];
    g.v[g.index(at(0, t["x_m"][r]), at(1, t["y_m"][r]), k)] = t["v_m_s"][r];
  }
  return g;
}

// The cell of x along an axis: the lower node and the fraction towards the next; false outside.
bool locate(const std::vector<double>& axis, double x, std::size_t& i, double& frac) {
  if (axis.size() < 2 || x < axis.front() || x > axis.back()) return false;
  i = static_cast<std::size_t>(std::upper_bound(axis.begin(), axis.end(), x) - axis.begin());
  i = std::min(std::max<std::size_t>(i, 1), axis.size() - 1) - 1;
  frac = (x - axis[i]) / (axis[i + 1] - axis[i]);
  return true;
}

// The grid file and its frame for the options: the run's grid.pvd entry nearest --time, the
// frame --frame, or the last one; or the CSV given.
fs::path grid_file(const PivOptions& o, double& time, long& frame) {
  const fs::path run = o.run;
  if (!fs::is_directory(run)) {
    if (o.time || o.frame)
      throw PivError(
          fmt::format("{}: --time and --frame choose a frame of a run directory; give "
                      "the run directory, or no --time/--frame with a grid CSV",
                      run.string()));
    if (!fs::exists(run)) throw PivError(run.string() + ": no such run directory or grid CSV");
    return run;
  }
  if (!fs::exists(run / "grid.pvd"))
    throw PivError(
        fmt::format("{}: no grid.pvd: the run wrote no grid (run it with "
                    "--set grid.write=true)",
                    run.string()));
  std::vector<std::pair<double, std::string>> entries;
  try {
    entries = read_pvd(run / "grid.pvd");
  } catch (const std::runtime_error& e) {
    throw PivError(e.what());
  }
  if (entries.empty()) throw PivError((run / "grid.pvd").string() + ": no frames");
  std::size_t pick = entries.size() - 1;
  if (o.frame) {
    const std::string want = fmt::format("grid/grid_{:05d}.vti", *o.frame);
    const auto it = std::find_if(entries.begin(), entries.end(),
                                 [&](const auto& e) { return e.second == want; });
    if (it == entries.end())
      throw PivError(fmt::format("{}: no frame {} (frames 0 to {})", (run / "grid.pvd").string(),
                                 *o.frame, entries.size() - 1));
    pick = static_cast<std::size_t>(it - entries.begin());
  } else if (o.time) {
    for (std::size_t k = 0; k < entries.size(); ++k)
      if (std::abs(entries[k].first - *o.time) < std::abs(entries[pick].first - *o.time)) pick = k;
  }
  time = entries[pick].first;
  const std::string vti = entries[pick].second;
  frame = std::strtol(vti.substr(vti.rfind('_') + 1).c_str(), nullptr, 10);
  return run / (vti.substr(0, vti.size() - 4) + ".csv");
}

}  // namespace

PivField parse_piv_csv(const std::string& text, const std::string& origin) {
  PivField f;
  std::istringstream in(text);
  std::string line;
  std::array<int, 4> column{-1, -1, -1, -1};  // of x, y, u, v
  const std::array<const char*, 4> names = {"x", "y", "u", "v"};
  std::size_t cells_per_row = 0;
  bool header = false;
  for (int number = 1; std::getline(in, line); ++number) {
    if (number == 1 && line.starts_with("\xEF\xBB\xBF")) line.erase(0, 3);  // a UTF-8 BOM
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::vector<std::string> cells = split_cells(t);
    if (!header) {
      for (std::size_t c = 0; c < cells.size(); ++c) {
        const auto it = std::find(names.begin(), names.end(), cells[c]);
        if (it == names.end())
          throw PivError(
              fmt::format("{}:{}: column {}: unknown column '{}' (the header names x, "
                          "y, u, v: m and m/s)",
                          origin, number, c + 1, cells[c]));
        int& slot = column[static_cast<std::size_t>(it - names.begin())];
        if (slot >= 0)
          throw PivError(
              fmt::format("{}:{}: column {}: '{}' named twice", origin, number, c + 1, cells[c]));
        slot = static_cast<int>(c);
      }
      for (std::size_t k = 0; k < names.size(); ++k)
        if (column[k] < 0)
          throw PivError(fmt::format("{}:{}: the header lacks column {} (it names x, y, u, v)",
                                     origin, number, names[k]));
      cells_per_row = cells.size();
      header = true;
      continue;
    }
    if (cells.size() != cells_per_row)
      throw PivError(fmt::format("{}:{}: {} cells, the header has {}", origin, number, cells.size(),
                                 cells_per_row));
    std::array<double, 4> value{};
    for (std::size_t k = 0; k < names.size(); ++k) {
      const auto c = static_cast<std::size_t>(column[k]);
      const std::string& cell = cells[c];
      char* end = nullptr;
      const double x = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end != cell.c_str() + cell.size())
        throw PivError(fmt::format("{}:{}: column {} ({}): '{}' is not a number", origin, number,
                                   c + 1, names[k], cell));
      if (!std::isfinite(x))
        throw PivError(
            fmt::format("{}:{}: column {} ({}): '{}' is not finite (leave masked "
                        "vectors out of the file)",
                        origin, number, c + 1, names[k], cell));
      value[k] = x;
    }
    f.x.push_back(value[0]);
    f.y.push_back(value[1]);
    f.u.push_back(value[2]);
    f.v.push_back(value[3]);
  }
  if (!header) throw PivError(origin + ": no header line (x, y, u, v)");
  if (f.x.empty()) throw PivError(origin + ": no PIV vectors after the header");
  return f;
}

PivField read_piv_csv(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw PivError(file.string() + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return parse_piv_csv(s.str(), file.string());
}

PivComparison compare_piv(const fs::path& grid_csv, const PivField& piv) {
  const GridTable g = read_grid(grid_csv);
  PivComparison c;
  c.grid_file = grid_csv.string();
  c.points = piv.x.size();
  c.three_d = g.dimension == 3;
  // 3D: the mid-width plane, between the node planes either side (one plane: that one).
  std::size_t k = 0;
  double tz = 0.0;
  bool across_z = false;
  if (c.three_d) {
    c.z_plane = 0.5 * (g.axes[2].front() + g.axes[2].back());
    across_z = locate(g.axes[2], c.z_plane, k, tz);
  }
  double su = 0.0, sv = 0.0;
  for (std::size_t p = 0; p < piv.x.size(); ++p) {
    std::size_t i = 0, j = 0;
    double tx = 0.0, ty = 0.0;
    if (!locate(g.axes[0], piv.x[p], i, tx) || !locate(g.axes[1], piv.y[p], j, ty)) continue;
    double u = 0.0, v = 0.0;
    bool material = true;
    for (int corner = 0; corner < (across_z ? 8 : 4); ++corner) {
      const std::size_t di = corner & 1, dj = (corner >> 1) & 1, dk = (corner >> 2) & 1;
      const double wz = across_z ? (dk ? tz : 1.0 - tz) : 1.0;
      const double w = (di ? tx : 1.0 - tx) * (dj ? ty : 1.0 - ty) * wz;
      if (w == 0.0) continue;  // a point on a cell's face or a node needs only the nodes it reads
      const std::size_t n = g.index(i + di, j + dj, k + dk);
      if (!std::isfinite(g.u[n]) || !std::isfinite(g.v[n])) {
        material = false;
        break;
      }
      u += w * g.u[n];
      v += w * g.v[n];
    }
    if (!material) continue;
    const double du = u - piv.u[p], dv = v - piv.v[p];
    const double d = std::hypot(du, dv);
    su += du * du;
    sv += dv * dv;
    if (c.overlap == 0 || d > c.max_difference) {
      c.max_difference = d;
      c.max_x = piv.x[p];
      c.max_y = piv.y[p];
    }
    ++c.overlap;
  }
  if (c.overlap == 0)
    throw PivError(fmt::format(
        "no PIV point lies in the overlap with {}: none of the {} points is inside the grid "
        "(x {:.4g} to {:.4g} m, y {:.4g} to {:.4g} m) with material at every node of its cell",
        grid_csv.string(), c.points, g.axes[0].front(), g.axes[0].back(), g.axes[1].front(),
        g.axes[1].back()));
  const double n = static_cast<double>(c.overlap);
  c.rms_u = std::sqrt(su / n);
  c.rms_v = std::sqrt(sv / n);
  c.rms_vector = std::sqrt((su + sv) / n);
  return c;
}

nlohmann::json PivComparison::to_json() const {
  nlohmann::json j;
  j["grid_file"] = grid_file;
  j["piv_file"] = piv_file;
  j["time_s"] = std::isnan(time) ? nlohmann::json(nullptr) : nlohmann::json(time);
  j["frame"] = frame >= 0 ? nlohmann::json(frame) : nlohmann::json(nullptr);
  if (three_d) j["z_plane_m"] = z_plane;
  j["piv_points"] = points;
  j["overlap_points"] = overlap;
  j["rms_u_difference_m_s"] = rms_u;
  j["rms_v_difference_m_s"] = rms_v;
  j["rms_vector_difference_m_s"] = rms_vector;
  j["max_vector_difference_m_s"] = max_difference;
  j["max_at_m"] = {max_x, max_y};
  j["definition"] =
      "differences are the run's grid velocity, multilinear between its nodes, less the PIV "
      "velocity, over the PIV points inside the grid whose cell has material at every node; "
      "vector: |u - u_piv|";
  return j;
}

std::string PivComparison::to_text() const {
  std::string s = fmt::format("granmps piv: {} against {}\n", grid_file, piv_file);
  if (frame >= 0) s += fmt::format("  grid frame {} at t = {:.6g} s\n", frame, time);
  if (three_d)
    s += fmt::format("  3D run: compared on the mid-width plane z = {:.6g} m\n", z_plane);
  s += fmt::format(
      "  PIV points: {}; in the overlap: {} (inside the grid, with material at the nodes they are "
      "interpolated from)\n",
      points, overlap);
  s += fmt::format("  RMS difference: u {:.4g} m/s, v {:.4g} m/s, |u - u_piv| {:.4g} m/s\n", rms_u,
                   rms_v, rms_vector);
  s += fmt::format("  largest |u - u_piv|: {:.4g} m/s at x = {:.6g} m, y = {:.6g} m\n",
                   max_difference, max_x, max_y);
  return s;
}

int run_piv(const PivOptions& o) {
  double time = std::nan("");
  long frame = -1;
  const fs::path grid = grid_file(o, time, frame);
  const PivField piv = read_piv_csv(o.piv_file);
  PivComparison c = compare_piv(grid, piv);
  c.piv_file = o.piv_file;
  c.time = time;
  c.frame = frame;
  if (o.json)
    fmt::print("{}\n", c.to_json().dump(2));
  else
    fmt::print("{}", c.to_text());
  return exit_ok;
}

}  // namespace granmps
