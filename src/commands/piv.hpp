// `granmps piv RUN_DIR_OR_GRID_CSV --piv FILE.csv [--time T | --frame K] [--json]`: a run's grid
// velocity (grid/grid_NNNNN.csv, analysis/grid_output.hpp) against a PIV field (x, y, u, v in m
// and m/s), interpolated multilinearly at the PIV points, over the points where both exist.
#pragma once
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace granmps {

// A PIV or grid file that cannot be compared (malformed, missing, no overlap); the message names
// the file and, for a malformed row, its line and column.
class PivError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A PIV field: one vector per point.
struct PivField {
  std::vector<double> x, y, u, v;  // m, m/s
};

// Reads a PIV CSV: a header naming the columns x, y, u, v (in any order, no others), then one
// row of finite numbers per vector; blank lines and lines starting with '#' are skipped.
PivField parse_piv_csv(const std::string& text, const std::string& origin);
PivField read_piv_csv(const std::filesystem::path& file);

struct PivComparison {
  std::string grid_file, piv_file;
  double time = std::nan("");  // the grid frame's time, s (NaN: a grid CSV given as such)
  long frame = -1;             // -1: not known
  bool three_d = false;        // a 3D run: compared on its mid-width plane
  double z_plane = 0.0;        // m
  std::size_t points = 0;      // PIV vectors in the file
  std::size_t overlap = 0;     // of them, inside the grid with material at every cell node
  double rms_u = 0.0, rms_v = 0.0, rms_vector = 0.0;      // m/s: u - u_piv, v - v_piv, |u - u_piv|
  double max_difference = 0.0, max_x = 0.0, max_y = 0.0;  // the largest |u - u_piv|, m/s, at m

  nlohmann::json to_json() const;
  std::string to_text() const;
};

// Compares the grid CSV with the PIV field: the grid's velocity, multilinear between its nodes
// (in 3D on the plane midway between its first and last z, interpolated between the node planes
// either side), at each PIV point inside the grid whose cell has material (finite u and v) at
// every node the interpolation weighs (all four or eight inside a cell; on a face or at a node,
// those on it). Throws PivError when no point is in that overlap.
PivComparison compare_piv(const std::filesystem::path& grid_csv, const PivField& piv);

struct PivOptions {
  std::string run;  // a run directory (its grid.pvd) or a grid CSV
  std::string piv_file;
  std::optional<double> time;  // the frame nearest this time (s); with neither, the last frame
  std::optional<long> frame;
  bool json = false;
};

// The command: resolves the grid file, compares, prints the text or the JSON; returns the exit
// code (0). Throws PivError for bad input.
int run_piv(const PivOptions& options);

}  // namespace granmps
