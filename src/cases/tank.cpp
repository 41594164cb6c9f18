// Fluid blocks in a tank: hydrostatics, the dam break, a 3D box.
#include <fmt/format.h>
#include <algorithm>

#include "cases/case_type.hpp"
#include "cases/lattice.hpp"

namespace granmps {

namespace {

std::string block_key(int b, const char* leaf) {
  return fmt::format("block[{}].{}", b, leaf);
}

// Each block's ranges: [low, high] with high > low along x and y; returns the 3D width the blocks
// reach along z (0 where none gives a z range).
template <int D>
double check_block_ranges(const CaseParams& p) {
  double width = 0.0;
  for (int b = 0; b < p.blocks(); ++b) {
    for (const char* c : {"x", "y"}) {
      if (!p.settings.count(block_key(b, c)))
        p.fail(block_key(b, "x"), fmt::format("block {} has no {} range", b, c));
      const auto& r = p.numbers(block_key(b, c));
      if (r.size() != 2 || !(r[1] > r[0]))
        p.fail(block_key(b, c), "must be [low, high] with high > low");
    }
    if (D == 3 && p.settings.count(block_key(b, "z")))
      width = std::max(width, p.numbers(block_key(b, "z"))[1]);
  }
  return width;
}

// Block b's box inside a tank of x_hi along x and nz spacings along z.
template <int D>
std::pair<Vec<D>, Vec<D>> block_box(const CaseParams& p, int b, double x_hi, int nz, double l0) {
  const auto& rx = p.numbers(block_key(b, "x"));
  const auto& ry = p.numbers(block_key(b, "y"));
  if (rx[0] < -1e-12 || rx[1] > x_hi + 1e-12)
    p.fail(block_key(b, "x"), fmt::format("the block lies outside the tank (0 to {} m)", x_hi));
  if (ry[0] < -1e-12) p.fail(block_key(b, "y"), "the block lies below the tank floor (y = 0)");
  Vec<D> lo = Vec<D>::zero(), hi = Vec<D>::zero();
  lo[0] = rx[0];
  hi[0] = rx[1];
  lo[1] = ry[0];
  hi[1] = ry[1];
  if constexpr (D == 3) {
    lo[2] = 0.0;
    hi[2] = nz * l0;
    if (p.settings.count(block_key(b, "z"))) {
      const auto& rz = p.numbers(block_key(b, "z"));
      if (rz.size() != 2 || !(rz[1] > rz[0]) || rz[0] < -1e-12 || rz[1] > hi[2] + 1e-12)
        p.fail(block_key(b, "z"), "must be [low, high] inside the tank width");
      lo[2] = rz[0];
      hi[2] = rz[1];
    }
  }
  return {lo, hi};
}

template <int D>
CaseExtent build_tank(CaseBuild<D>& c) {
  const CaseParams& p = c.p;
  const double l0 = c.l0;
  CaseExtent e;
  const int nx = whole_spacings(p, "tank.length", p.number("tank.length"), l0);
  e.x_hi = nx * l0;
  double width = check_block_ranges<D>(p);
  if constexpr (D == 3) {
    if (p.given("tank.width")) width = p.number("tank.width");
    if (!(width > 0.0)) p.fail("tank.width", "a 3D tank needs a width (or blocks with z ranges)");
    e.nz = whole_spacings(p, "tank.width", width, l0);
  }
  std::vector<std::pair<Vec<D>, Vec<D>>> blocks_so_far;
  for (int b = 0; b < p.blocks(); ++b) {
    const auto [lo, hi] = block_box<D>(p, b, e.x_hi, e.nz, l0);
    // Two blocks that share a region would put two particles on each of its lattice sites.
    for (std::size_t other = 0; other < blocks_so_far.size(); ++other) {
      bool overlap = true;
      for (int d = 0; d < D; ++d)
        overlap = overlap && std::min(hi[d], blocks_so_far[other].second[d]) -
                                     std::max(lo[d], blocks_so_far[other].first[d]) >
                                 0.5 * l0;
      if (overlap) p.fail(block_key(b, "x"), fmt::format("the block overlaps block[{}]", other));
    }
    blocks_so_far.emplace_back(lo, hi);
    if (add_fluid_block(c.particles, lo, hi, 0.0, l0, c.rho_g) == 0)
      p.fail(block_key(b, "x"), "the block holds no particle at this spacing");
    e.top = std::max(e.top, hi[1]);
    if (b == 0) {
      c.info.L0 = hi[0] - lo[0];
      c.info.H0 = hi[1] - lo[1];
      c.info.aspect_ratio = c.info.H0 / c.info.L0;
    }
  }
  read_front_thickness(p, "tank", c.info);
  const double height = p.given("tank.height") ? p.number("tank.height") : 1.2 * e.top;
  add_tank_walls(c.settings, 0.0, nx, cells(height, l0), e.nz, p.boolean("tank.left_wall"),
                 p.boolean("tank.right_wall"), c.layers, c.wall_layers, l0);
  return e;
}

}  // namespace

const CaseType& tank_case() {
  static const CaseType type{
      .name = "tank",
      .doc = "fluid blocks in a tank, for hydrostatics and the dam break",
      .keys = {positive_key("tank.length", "m", std::nullopt,
                            "inner length of the tank along x (x = 0 at its back wall; for a "
                            "symmetric column the tank spans -length/2 to length/2)",
                            "tank: required; column: 12 L0 (symmetric: 24 L0) times max(1, "
                            "(a/5)^(2/3)), rounded up to whole spacings"),
               positive_key("tank.height", "m", std::nullopt, "height of the tank walls",
                            "1.2 times the highest fluid"),
               [] {
                 KeySpec k =
                     positive_key("tank.width", "m", std::nullopt, "inner width along z (3D only)",
                                  "tank: the largest z of the blocks; column and incline: "
                                  "required");
                 k.dimension = 3;
                 return k;
               }(),
               front_thickness_key("tank", "of the first block's length"),
               flag_key("tank.left_wall", true, "wall at the back (x = 0)"),
               flag_key("tank.right_wall", true, "wall at the far end (x = length)"),
               list_key("block[].x", "m", {}, -unbounded, unbounded,
                        "x range [x0, x1] of a fluid block"),
               list_key("block[].y", "m", {}, -unbounded, unbounded,
                        "y range [y0, y1] of a fluid block"),
               [] {
                 KeySpec k = list_key("block[].z", "m", {}, -unbounded, unbounded,
                                      "z range [z0, z1] of a fluid block (3D)", "the tank width");
                 k.dimension = 3;
                 return k;
               }()},
      .shared_keys = {},
      .required = {"tank.length"},
      .defaults = {},  // the operators of the key table: the dam break and hydrostatics used them
      .table_notes =
          {{"tank",
            "The tank around the fluid, for case.type = \"tank\" and \"column\"; an \"incline\" "
            "uses only `tank.width` (3D)."},
           {"block[]",
            "The fluid of a \"tank\" case, one `[[block]]` table per block (an array of tables). "
            "A block fills the lattice sites inside its ranges, with hydrostatic pressure below "
            "its top; the first block sets L0 and H0 of the analysis. `--set block[0].x=[0.0, "
            "0.2]` changes block 0 of the file."}},
      .check =
          [](const CaseParams& p) {
            if (p.blocks() == 0)
              p.fail("case.type", "a tank case needs at least one [[block]] of fluid");
          },
      .build2 = build_tank<2>,
      .build3 = build_tank<3>};
  return type;
}

}  // namespace granmps
