// Profiles that the seed paper compares with measurements: velocity and shear stress on vertical
// sections and along horizontal lines, and the free surface h(x).
#pragma once
#include <filesystem>

#include "cases/builder.hpp"
#include "core/particles.hpp"

namespace granmps {

// Writes profiles/section_x<x/L0>_t<t*>.csv (y_m, y_over_L0, u_m_s, v_m_s, tau_xy_Pa, p_Pa,
// particles) for every section of the case, and profiles/line_y<y/L0>_t<t*>.csv (x_m, x_over_L0,
// ...) for every line: bin averages over the particles within one spacing of the section or line,
// in bins one spacing wide. In 3D (with a width) they are taken at mid-width (within a spacing of
// it), and profiles/wall_section_x<x/L0>_t<t*>.csv adds each section beside the side walls
// (within a spacing of either) with their shear stress tau_wall_Pa where the walls slip. Where
// the particles carry a regime (analysis/regimes.hpp), each bin's share of quasi-static, flowing
// and free-falling particles follows (quasi_static_fraction, ...).
template <int D>
void write_profiles(const ParticleSet<D>& particles, const CaseInfo& info, double time,
                    const std::filesystem::path& run_dir);

// Writes the free surface h(x) of surface_profile (measures.hpp): the top of the material
// standing on the floor, in bins one spacing wide across the tank (x_m, h_m; bins with none are
// left out). In 3D (with a width) h_m is the mean across the width (WidthSurfaces), with h_mid_m
// and h_wall_m beside it.
template <int D>
void write_surface(const ParticleSet<D>& particles, const CaseInfo& info, double time,
                   const std::filesystem::path& file);

}  // namespace granmps
