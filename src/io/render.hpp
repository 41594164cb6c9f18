// Pictures of the particles without ParaView: one PNG per frame, coloured by a field, with a
// colour bar, a length scale and the time, and an MP4 of a whole run when ffmpeg is available.
#pragma once
#include <array>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "io/vtu_reader.hpp"

namespace granmps {

// A field that can colour the fluid particles.
struct RenderField {
  std::string name;   // as on the command line: speed, pressure, ...
  std::string label;  // for the colour bar
  std::string unit;   // "-" for a dimensionless field
  bool log_scale;     // colour by log10 (viscosities span decades)
  // A fixed colour range where fixed_hi > fixed_lo (the regimes' codes), else robust_range's.
  double fixed_lo = 0.0, fixed_hi = 0.0;
};

// speed, pressure, tau_xy, shear_rate, I, mu, eta, phi, regime (analysis/regimes.hpp: 1
// quasi-static, 2 flowing, 3 free fall).
const std::vector<RenderField>& render_fields();

// The field called name; throws std::invalid_argument listing the valid names if there is none.
const RenderField& render_field(const std::string& name);

// The colour range of a field, in field units (not log10 for a log-scale field).
struct ColourRange {
  double min;
  double max;
};

// The field's fixed range where it has one; else the 1st to 99th percentile of the field over
// the fluid particles, so that a few spikes (MPS pressure) do not wash out the picture; empty if
// no fluid particle has a value on the colour axis (none at all, or none positive for a log
// scale). Throws std::runtime_error if the frame lacks the field or the particle kinds.
std::optional<ColourRange> robust_range(const VtuFrame& frame, const RenderField& field);

// What a picture shows. A 2D frame is one whose points all have z = 0 (write_vtu pads them).
enum class RenderView {
  side,       // the x-y plane; a 3D frame projected along z
  mid_width,  // 3D only: the x-y plane, the particles within half a spacing of the mid-plane of
              // the fluid's z-extent (midway between the side walls of a channel)
  top,        // 3D only: the x-z plane seen from above, x to the right and z up the picture; the
              // fluid coloured by its deposit height y + spacing/2, the walls in grey
};

// "side", "mid-width", "top": the names on the command line, in the order of RenderView.
const std::vector<std::string>& render_view_names();

// The view called name; throws std::invalid_argument listing the valid names if there is none.
RenderView render_view(const std::string& name);

struct RenderOptions {
  std::string field = "speed";  // not used by the top view, which shows the deposit height
  RenderView picture = RenderView::side;
  // Fixed range for a series, so that a movie does not flicker, in the units of the colouring
  // (m for the top view); empty: the frame's robust_range, or 0 to the highest deposit for top.
  std::optional<ColourRange> range;
  // The region shown, m, in the picture's two coordinates: {x_min, y_min, x_max, y_max}, or
  // {x_min, z_min, x_max, z_max} for the top view; empty: the drawn particles' bounding box.
  std::optional<std::array<double, 4>> view;
  double time_unit_s = 0.0;  // sqrt(H0/g); when > 0 the time is also given in these units
  double spacing_m = 0.0;    // particle spacing, for the disc size; <= 0: estimated
  int width_px = 1200;       // at least 720 (room for the bars); even, like the height, for H.264
  bool show_dummy = true;    // dummy particles in light grey; walls are always drawn in grey
  std::string title;         // e.g. the case name; empty: the field label only
};

// The particles that options.picture draws, in drawing order: the dummies (when show_dummy; never
// in the top view), the walls, then the fluid, in ascending z for side and mid-width (the
// particles nearest a viewer on the +z side end on top) and in ascending y for top (the highest
// particle at each place is the one seen). The spacing is options.spacing_m, or estimated when
// that is <= 0. Throws std::invalid_argument for mid-width or top of a 2D frame, and
// std::runtime_error if the frame lacks the particle kinds or, for mid-width, has no fluid.
std::vector<std::size_t> particles_in_view(const VtuFrame& frame, const RenderOptions& options);

// Draws the frame as options.picture says to a PNG. Throws std::invalid_argument for an unknown
// field or for mid-width or top of a 2D frame, std::runtime_error naming the file if the frame
// lacks the field or the PNG cannot be written.
void render_frame_png(const VtuFrame& frame, const RenderOptions& options,
                      const std::filesystem::path& png);

// The colour range and the region (m, in the view's two coordinates) that a frame is drawn with
// when options give neither: what a series takes the union of. Throws as render_frame_png.
struct FrameExtent {
  std::optional<ColourRange> range;
  std::array<double, 4> region{};
};
FrameExtent frame_extent(const VtuFrame& frame, const RenderOptions& options);

// (render_series.cpp) Renders every frame of run_dir/frames.pvd as the view says to
// run_dir/pictures/STEM_NNNNN.png, STEM being <field> (side), <field>_mid-width or height_top, with
// one colour range and view for the whole series and replacing the pictures of an earlier render of
// that stem; then, if ffmpeg is on PATH, encodes run_dir/pictures/STEM.mp4 (otherwise says on
// stderr that the movie was skipped). Reads time_unit_s, spacing_m and the case name from
// summary.json when present. Returns 0; 1 (the usage exit code) for a missing run directory, an
// unknown field, a field other than the default with the top view, mid-width or top of a 2D run, or
// a run without frames; 4 (the I/O exit code) when a file cannot be read or written or ffmpeg
// fails; the message is on stderr. quiet drops the progress lines, not the errors or the note on a
// skipped movie.
int render_run(const std::filesystem::path& run_dir, const std::string& field, RenderView view,
               bool quiet);

}  // namespace granmps
