#include "io/render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string_view>

#include <cairo.h>
#include <fmt/format.h>

namespace granmps {

namespace fs = std::filesystem;

namespace {

struct Rgb {
  double r, g, b;
};

// matplotlib's viridis (CC0) sampled at 33 evenly spaced points: perceptually uniform and
// readable in grey scale and by colour-blind viewers; linear interpolation between the samples
// is indistinguishable from the full 256-entry table.
constexpr Rgb viridis[] = {
    {0.2670, 0.0049, 0.3294}, {0.2770, 0.0503, 0.3757}, {0.2823, 0.0950, 0.4173},
    {0.2829, 0.1359, 0.4534}, {0.2788, 0.1755, 0.4834}, {0.2706, 0.2141, 0.5071},
    {0.2590, 0.2515, 0.5247}, {0.2450, 0.2877, 0.5373}, {0.2297, 0.3224, 0.5457},
    {0.2143, 0.3556, 0.5512}, {0.1994, 0.3876, 0.5546}, {0.1856, 0.4186, 0.5568},
    {0.1727, 0.4488, 0.5579}, {0.1607, 0.4785, 0.5581}, {0.1490, 0.5081, 0.5573},
    {0.1378, 0.5375, 0.5549}, {0.1276, 0.5669, 0.5506}, {0.1206, 0.5964, 0.5436},
    {0.1206, 0.6258, 0.5335}, {0.1323, 0.6550, 0.5197}, {0.1579, 0.6838, 0.5017},
    {0.1966, 0.7118, 0.4792}, {0.2461, 0.7389, 0.4520}, {0.3041, 0.7647, 0.4199},
    {0.3692, 0.7889, 0.3829}, {0.4401, 0.8111, 0.3410}, {0.5160, 0.8312, 0.2943},
    {0.5958, 0.8487, 0.2433}, {0.6785, 0.8637, 0.1895}, {0.7624, 0.8764, 0.1371},
    {0.8456, 0.8873, 0.0997}, {0.9261, 0.8973, 0.1041}, {0.9932, 0.9062, 0.1439},
};
constexpr std::size_t viridis_last = std::size(viridis) - 1;

constexpr Rgb wall_grey{0.45, 0.45, 0.45};
constexpr Rgb dummy_grey{0.82, 0.82, 0.82};
constexpr Rgb ink{0.1, 0.1, 0.1};

// t in [0, 1]; NaN (a broken value) gets the bottom colour rather than undefined behaviour.
Rgb colour_at(double t) {
  if (!(t > 0.0)) return viridis[0];
  if (t >= 1.0) return viridis[viridis_last];
  const double x = t * static_cast<double>(viridis_last);
  const auto i = static_cast<std::size_t>(x);
  const double f = x - static_cast<double>(i);
  const Rgb& a = viridis[i];
  const Rgb& b = viridis[i + 1];
  return {a.r + f * (b.r - a.r), a.g + f * (b.g - a.g), a.b + f * (b.b - a.b)};
}

void set_colour(cairo_t* cr, const Rgb& c) {
  cairo_set_source_rgb(cr, c.r, c.g, c.b);
}

std::string valid_field_names() {
  std::string names;
  for (const auto& f : render_fields()) names += (names.empty() ? "" : ", ") + f.name;
  return names;
}

// Per-particle values of the field; speed is |velocity|.
std::vector<double> field_values(const VtuFrame& frame, const RenderField& field) {
  std::vector<double> v;
  if (field.name == "speed") {
    const auto it = frame.vectors.find("velocity");
    if (it == frame.vectors.end()) throw std::runtime_error("the frame has no velocity data");
    v.reserve(it->second.size());
    for (const auto& u : it->second) v.push_back(std::hypot(u[0], u[1], u[2]));
  } else {
    const auto it = frame.scalars.find(field.name);
    if (it == frame.scalars.end())
      throw std::runtime_error(fmt::format("the frame has no {} data", field.name));
    v = it->second;
  }
  return v;
}

const std::vector<double>& kinds(const VtuFrame& frame) {
  const auto it = frame.scalars.find("kind");
  if (it == frame.scalars.end() || it->second.size() != frame.points.size())
    throw std::runtime_error("the frame has no particle kind data");
  return it->second;
}

// Kind codes as written by ParticleSet (core/particles.hpp).
bool fluid_kind(double k) {
  return k == 0.0;
}
bool wall_kind(double k) {
  return k == 1.0;
}

// The value as placed on the colour axis: log10 for a log-scale field, NaN where undefined.
double axis_value(const RenderField& field, double v) {
  if (!field.log_scale) return v;
  return v > 0.0 ? std::log10(v) : std::numeric_limits<double>::quiet_NaN();
}

// Tick labels with three significant digits, fixed-point where that stays short.
std::string tick_label(double v) {
  const double a = std::abs(v);
  if (a == 0.0) return "0";
  if (a < 1e-3 || a >= 1e5) return fmt::format("{:.2e}", v);
  const int decimals = std::max(0, 2 - static_cast<int>(std::floor(std::log10(a))));
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  return s;
}

// The 1-2-5 length nearest below target, for the scale bar.
double nice_length(double target) {
  const double decade = std::pow(10.0, std::floor(std::log10(target)));
  for (const double m : {5.0, 2.0, 1.0})
    if (m * decade <= target) return m * decade;
  return decade;
}

// Median nearest-neighbour distance over a sample of particles: the lattice spacing of a
// particle method, up to the compression of the flow.
double estimate_spacing(const VtuFrame& frame) {
  const auto& p = frame.points;
  const std::size_t n = p.size();
  const std::size_t step = std::max<std::size_t>(1, n / 200);
  std::vector<double> nearest;
  for (std::size_t i = 0; i < n; i += step) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < n; ++j) {
      const double d2 = (p[i][0] - p[j][0]) * (p[i][0] - p[j][0]) +
                        (p[i][1] - p[j][1]) * (p[i][1] - p[j][1]) +
                        (p[i][2] - p[j][2]) * (p[i][2] - p[j][2]);
      if (d2 > 0.0) best = std::min(best, d2);
    }
    if (std::isfinite(best)) nearest.push_back(std::sqrt(best));
  }
  if (nearest.empty()) return 0.0;
  std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2, nearest.end());
  return nearest[nearest.size() / 2];
}

// The picture's two coordinates, as indices into a point: across (to the right) and up.
using Axes = std::array<std::size_t, 2>;

Axes picture_axes(RenderView view) {
  return view == RenderView::top ? Axes{0, 2} : Axes{0, 1};
}

const std::string& view_name(RenderView view) {
  return render_view_names()[static_cast<std::size_t>(view)];
}

// Why the frame cannot be shown in the view (mid-width and top need a 3D frame); empty if it can.
std::optional<std::string> view_mismatch(const VtuFrame& frame, RenderView view) {
  if (view == RenderView::side) return std::nullopt;
  for (const auto& p : frame.points)
    if (p[2] != 0.0) return std::nullopt;
  return fmt::format("the {} view needs a 3D run; the frame is 2D (every z is 0)", view_name(view));
}

double spacing_of(const VtuFrame& frame, const RenderOptions& options) {
  return options.spacing_m > 0.0 ? options.spacing_m : estimate_spacing(frame);
}

// particles_in_view with the spacing given (used by mid-width only).
std::vector<std::size_t> select_particles(const VtuFrame& frame, const RenderOptions& options,
                                          double spacing) {
  if (const auto why = view_mismatch(frame, options.picture)) throw std::invalid_argument(*why);
  const auto& kind = kinds(frame);
  const auto& p = frame.points;
  constexpr double inf = std::numeric_limits<double>::infinity();
  // The z taken in: all, except for mid-width the slab of half a spacing either side of the
  // fluid's mid-plane. The slab is closed, with a margin for rounding: a lattice with an even
  // number of layers across has two at exactly half a spacing, and both are drawn (they
  // coincide in x-y) rather than neither.
  double z_lo = -inf, z_hi = inf;
  if (options.picture == RenderView::mid_width) {
    double fluid_lo = inf, fluid_hi = -inf;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!fluid_kind(kind[i])) continue;
      fluid_lo = std::min(fluid_lo, p[i][2]);
      fluid_hi = std::max(fluid_hi, p[i][2]);
    }
    if (!(fluid_hi >= fluid_lo))
      throw std::runtime_error("no fluid particles to place the mid-width plane");
    const double z_mid = 0.5 * (fluid_lo + fluid_hi);
    const double half = 0.5 * spacing * (1.0 + 1e-6);
    z_lo = z_mid - half;
    z_hi = z_mid + half;
  }
  const auto in_slab = [&](std::size_t i) { return p[i][2] >= z_lo && p[i][2] <= z_hi; };

  std::vector<std::size_t> drawn;
  if (options.show_dummy && options.picture != RenderView::top)
    for (std::size_t i = 0; i < p.size(); ++i)
      if (!fluid_kind(kind[i]) && !wall_kind(kind[i]) && in_slab(i)) drawn.push_back(i);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (wall_kind(kind[i]) && in_slab(i)) drawn.push_back(i);
  std::vector<std::size_t> fluid;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (fluid_kind(kind[i]) && in_slab(i)) fluid.push_back(i);
  // The axis pointing at the viewer: the nearest particles are drawn last.
  const std::size_t toward_viewer = options.picture == RenderView::top ? 1 : 2;
  std::stable_sort(fluid.begin(), fluid.end(), [&](std::size_t a, std::size_t b) {
    return p[a][toward_viewer] < p[b][toward_viewer];
  });
  drawn.insert(drawn.end(), fluid.begin(), fluid.end());
  return drawn;
}

// The top view colours the fluid by this instead of a field.
const RenderField deposit_height{"height", "deposit height", "m", false};

// A frame ready to be laid out: what colours the fluid, the particles drawn and their extent.
struct Scene {
  const RenderField* field;
  double spacing;                  // m: options.spacing_m or the estimate
  std::vector<double> values;      // the colouring, per particle
  std::vector<std::size_t> drawn;  // in drawing order
  Axes axes;
  std::array<double, 4> box;  // of the drawn particles, in the picture's coordinates
};

Scene make_scene(const VtuFrame& frame, const RenderOptions& options) {
  Scene s;
  const bool top = options.picture == RenderView::top;
  s.field = top ? &deposit_height : &render_field(options.field);
  s.spacing = spacing_of(frame, options);
  s.drawn = select_particles(frame, options, s.spacing);
  if (top) {
    // A particle's centre is half a spacing below the top of the layer it makes.
    for (const auto& p : frame.points) s.values.push_back(p[1] + 0.5 * s.spacing);
  } else {
    s.values = field_values(frame, *s.field);
  }
  if (s.values.size() != frame.points.size())
    throw std::runtime_error(fmt::format("{} has {} values for {} particles", s.field->name,
                                         s.values.size(), frame.points.size()));
  s.axes = picture_axes(options.picture);
  constexpr double inf = std::numeric_limits<double>::infinity();
  s.box = {inf, inf, -inf, -inf};
  for (const std::size_t i : s.drawn) {
    const double a = frame.points[i][s.axes[0]], b = frame.points[i][s.axes[1]];
    s.box = {std::min(s.box[0], a), std::min(s.box[1], b), std::max(s.box[2], a),
             std::max(s.box[3], b)};
  }
  return s;
}

// The frame's own colour range: the field's robust range, or for the top view the deposit
// height from the floor (0) to the highest fluid particle.
std::optional<ColourRange> scene_range(const VtuFrame& frame, const RenderOptions& options,
                                       const Scene& s) {
  if (options.picture != RenderView::top) return robust_range(frame, *s.field);
  const auto& kind = kinds(frame);
  std::optional<ColourRange> range;
  for (std::size_t i = 0; i < s.values.size(); ++i)
    if (fluid_kind(kind[i]) && std::isfinite(s.values[i]))
      range = ColourRange{0.0, range ? std::max(range->max, s.values[i]) : s.values[i]};
  return range;
}

using Surface = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;
using Context = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;

enum class Align { left, centre, right };

void draw_text(cairo_t* cr, double x, double baseline, const std::string& s, double size,
               Align align, bool bold = false) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  const double w = e.x_advance;
  const double left = align == Align::left ? x : align == Align::centre ? x - 0.5 * w : x - w;
  set_colour(cr, ink);
  cairo_move_to(cr, left, baseline);
  cairo_show_text(cr, s.c_str());
}

// Picture layout in pixels: a title band, the particles, and a band for the scale and colour bars.
constexpr double margin_px = 24.0;
constexpr double top_px = 56.0;
constexpr double bottom_px = 96.0;
constexpr double colour_bar_w_px = 360.0;
constexpr double colour_bar_h_px = 18.0;
// Tall domains are shrunk to this height over width, so the picture still fits on a screen.
constexpr double max_domain_aspect = 1.25;

int even_up(double px) {
  return 2 * static_cast<int>(std::ceil(0.5 * px));
}

// The colour axis (log10 of the field for a log-scale one): the given range, else the frame's
// robust range, widened when the field is uniform (a fluid at rest) so that it still maps.
struct ColourAxis {
  double lo, hi;
};

ColourAxis colour_axis(const RenderField& field, std::optional<ColourRange> range) {
  if (!range) range = ColourRange{field.log_scale ? 1.0 : 0.0, 1.0};
  double c_lo = axis_value(field, range->min), c_hi = axis_value(field, range->max);
  if (!std::isfinite(c_lo) || !std::isfinite(c_hi))
    throw std::runtime_error(fmt::format("colour range [{}, {}] is not usable for {}", range->min,
                                         range->max, field.name));
  if (!(c_hi > c_lo)) c_hi = c_lo + (c_lo != 0.0 ? 0.1 * std::abs(c_lo) : 1.0);
  return {c_lo, c_hi};
}

// Where the view lands in the picture: its size in pixels and the map from metres to pixels.
struct Layout {
  std::array<double, 4> view;  // m: {across_min, up_min, across_max, up_max}
  Axes axes;                   // which coordinates of a point are across and up
  double spacing;              // m, the disc diameter
  double w_m, h_m;             // the view with its padding, m
  int width, height;           // px
  double scale;                // px per m
  double ox, oy;               // px of the view's corner (x_min, y_max) inside the padding
  double px(double x) const { return ox + (x - view[0]) * scale; }
  double py(double y) const { return oy + (view[3] - y) * scale; }
};

Layout picture_layout(const Scene& scene, const RenderOptions& options) {
  Layout l;
  l.spacing = scene.spacing;
  l.axes = scene.axes;
  l.view = options.view.value_or(scene.box);
  const auto& view = l.view;
  if (!(view[2] >= view[0] && view[3] >= view[1])) throw std::runtime_error("no particles to draw");
  if (!(l.spacing > 0.0)) l.spacing = std::max({view[2] - view[0], view[3] - view[1], 1.0}) / 100.0;

  // One spacing around the outermost centres: the disc radius and as much air again.
  const double pad = l.spacing;
  l.w_m = view[2] - view[0] + 2.0 * pad;
  l.h_m = view[3] - view[1] + 2.0 * pad;
  l.width = even_up(std::max<double>(options.width_px, 2.0 * colour_bar_w_px));
  l.scale = (l.width - 2.0 * margin_px) / l.w_m;
  if (l.h_m * l.scale > max_domain_aspect * l.width) l.scale = max_domain_aspect * l.width / l.h_m;
  l.height = even_up(top_px + l.h_m * l.scale + bottom_px);
  l.ox = 0.5 * (l.width - l.w_m * l.scale) + pad * l.scale;
  l.oy = top_px + pad * l.scale;
  return l;
}

// The scene's particles in its order: each run of boundary particles of one kind as one grey
// path, each fluid particle in its own colour.
void draw_particles(cairo_t* cr, const VtuFrame& frame, const std::vector<double>& kind,
                    const Scene& scene, const ColourAxis& axis, const Layout& l) {
  const double r_px = std::max(0.5 * l.spacing * l.scale, 0.6);
  const auto disc = [&](std::size_t i) {
    const auto& p = frame.points[i];
    cairo_new_sub_path(cr);
    cairo_arc(cr, l.px(p[l.axes[0]]), l.py(p[l.axes[1]]), r_px, 0.0, 2.0 * std::numbers::pi);
  };
  const auto& drawn = scene.drawn;
  for (std::size_t k = 0; k < drawn.size();) {
    const std::size_t i = drawn[k];
    if (fluid_kind(kind[i])) {
      const double c = axis_value(*scene.field, scene.values[i]);
      set_colour(cr, colour_at((c - axis.lo) / (axis.hi - axis.lo)));
      disc(i);
      cairo_fill(cr);
      ++k;
      continue;
    }
    const bool wall = wall_kind(kind[i]);
    for (; k < drawn.size() && !fluid_kind(kind[drawn[k]]) && wall_kind(kind[drawn[k]]) == wall;
         ++k)
      disc(drawn[k]);
    set_colour(cr, wall ? wall_grey : dummy_grey);
    cairo_fill(cr);
  }
}

// Title and time.
void draw_title(cairo_t* cr, const VtuFrame& frame, const RenderField& field,
                const RenderOptions& options, const Layout& l) {
  std::string what = field.label;
  if (options.picture == RenderView::mid_width) what += ", mid-width slice";
  if (options.picture == RenderView::top) what += ", top view";
  const std::string heading = options.title.empty() ? what : options.title + ": " + what;
  draw_text(cr, margin_px, 36.0, heading, 20.0, Align::left, true);
  std::string time = fmt::format("t = {:.4f} s", frame.time);
  if (options.time_unit_s > 0.0)
    time += fmt::format("    t/\u221a(H\u2080/g) = {:.3f}", frame.time / options.time_unit_s);
  draw_text(cr, l.width - margin_px, 36.0, time, 18.0, Align::right);
}

// The bottom band's baseline of the length scale and the key, px.
double scale_bar_y(const Layout& l) {
  return l.height - bottom_px + 52.0;
}

// Length scale, about a fifth of the view; returns its right end, px.
double draw_length_scale(cairo_t* cr, const Layout& l) {
  const double bar_m = nice_length(0.2 * l.w_m);
  const double x0 = margin_px;
  const double x1 = x0 + bar_m * l.scale;
  const double y_bar = scale_bar_y(l);
  set_colour(cr, ink);
  cairo_set_line_width(cr, 3.0);
  cairo_move_to(cr, x0, y_bar);
  cairo_line_to(cr, x1, y_bar);
  cairo_move_to(cr, x0, y_bar - 7.0);
  cairo_line_to(cr, x0, y_bar + 7.0);
  cairo_move_to(cr, x1, y_bar - 7.0);
  cairo_line_to(cr, x1, y_bar + 7.0);
  cairo_stroke(cr);
  draw_text(cr, 0.5 * (x0 + x1), y_bar - 14.0, fmt::format("{:g} m", bar_m), 16.0, Align::centre);
  return x1;
}

// The left edge of the colour bar, px.
double colour_bar_x(const Layout& l) {
  return l.width - margin_px - colour_bar_w_px;
}

// Key to the boundary particles, between the scale (ending at scale_x1) and the colour bar.
void draw_key(cairo_t* cr, const Layout& l, double scale_x1, bool show_dummy) {
  const double y_bar = scale_bar_y(l);
  double key_x = std::max(scale_x1 + 40.0, 0.5 * l.width - 120.0);
  const auto key = [&](const Rgb& colour, const std::string& label) {
    set_colour(cr, colour);
    cairo_arc(cr, key_x + 7.0, y_bar - 5.0, 7.0, 0.0, 2.0 * std::numbers::pi);
    cairo_fill(cr);
    draw_text(cr, key_x + 20.0, y_bar, label, 16.0, Align::left);
    key_x += 100.0;
  };
  if (key_x + 200.0 < colour_bar_x(l)) {
    key(wall_grey, "wall");
    if (show_dummy) key(dummy_grey, "dummy");
  }
}

// Colour bar: the same 33 viridis samples as the particles, as gradient stops, with its label
// and three ticks.
void draw_colour_bar(cairo_t* cr, const RenderField& field, const ColourAxis& axis,
                     const Layout& l) {
  const double cb_x = colour_bar_x(l);
  const double cb_y = l.height - bottom_px + 36.0;
  cairo_pattern_t* gradient = cairo_pattern_create_linear(cb_x, 0.0, cb_x + colour_bar_w_px, 0.0);
  for (std::size_t k = 0; k <= viridis_last; ++k)
    cairo_pattern_add_color_stop_rgb(gradient,
                                     static_cast<double>(k) / static_cast<double>(viridis_last),
                                     viridis[k].r, viridis[k].g, viridis[k].b);
  cairo_rectangle(cr, cb_x, cb_y, colour_bar_w_px, colour_bar_h_px);
  cairo_set_source(cr, gradient);
  cairo_fill_preserve(cr);
  cairo_pattern_destroy(gradient);
  set_colour(cr, ink);
  cairo_set_line_width(cr, 1.0);
  cairo_stroke(cr);
  const std::string unit = field.unit == "-" ? "(-)" : "(" + field.unit + ")";
  draw_text(cr, cb_x + 0.5 * colour_bar_w_px, cb_y - 10.0,
            field.label + " " + unit + (field.log_scale ? ", log scale" : ""), 16.0, Align::centre);
  const Align tick_align[] = {Align::left, Align::centre, Align::right};
  for (int k = 0; k < 3; ++k) {
    const double f = 0.5 * k;
    const double c = axis.lo + f * (axis.hi - axis.lo);
    const double tx = cb_x + f * colour_bar_w_px;
    cairo_move_to(cr, tx, cb_y + colour_bar_h_px);
    cairo_line_to(cr, tx, cb_y + colour_bar_h_px + 5.0);
    cairo_stroke(cr);
    draw_text(cr, tx, cb_y + colour_bar_h_px + 22.0,
              tick_label(field.log_scale ? std::pow(10.0, c) : c), 15.0, tick_align[k]);
  }
}

}  // namespace

const std::vector<RenderField>& render_fields() {
  static const std::vector<RenderField> fields = {
      {"speed", "speed |u|", "m/s", false},
      {"pressure", "pressure p", "Pa", false},
      {"tau_xy", "shear stress \u03c4xy", "Pa", false},
      {"shear_rate", "shear rate |\u03b3\u0307|", "1/s", false},
      {"I", "inertial number I", "-", false},
      {"mu", "friction coefficient \u03bc", "-", false},
      {"eta", "viscosity \u03b7", "Pa s", true},
      {"phi", "volume fraction \u03c6", "-", false},
      {"regime", "regime: 1 quasi-static, 2 flowing, 3 free fall", "-", false, 1.0, 3.0},
  };
  return fields;
}

const RenderField& render_field(const std::string& name) {
  for (const auto& f : render_fields())
    if (f.name == name) return f;
  throw std::invalid_argument(
      fmt::format("unknown field \"{}\"; valid fields: {}", name, valid_field_names()));
}

std::optional<ColourRange> robust_range(const VtuFrame& frame, const RenderField& field) {
  const std::vector<double> v = field_values(frame, field);
  if (field.fixed_hi > field.fixed_lo) return ColourRange{field.fixed_lo, field.fixed_hi};
  const auto& kind = kinds(frame);
  std::vector<double> a;
  for (std::size_t i = 0; i < v.size() && i < kind.size(); ++i) {
    const double x = axis_value(field, v[i]);
    if (fluid_kind(kind[i]) && std::isfinite(x)) a.push_back(x);
  }
  if (a.empty()) return std::nullopt;
  const auto percentile = [&a](double q) {
    const auto k = static_cast<std::size_t>(std::lround(q * static_cast<double>(a.size() - 1)));
    std::nth_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(k), a.end());
    return a[k];
  };
  const double lo = percentile(0.01);
  const double hi = percentile(0.99);
  if (field.log_scale) return ColourRange{std::pow(10.0, lo), std::pow(10.0, hi)};
  return ColourRange{lo, hi};
}

const std::vector<std::string>& render_view_names() {
  static const std::vector<std::string> names = {"side", "mid-width", "top"};
  return names;
}

RenderView render_view(const std::string& name) {
  const auto& names = render_view_names();
  std::string valid;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<RenderView>(i);
    valid += (valid.empty() ? "" : ", ") + names[i];
  }
  throw std::invalid_argument(fmt::format("unknown view \"{}\"; valid views: {}", name, valid));
}

std::vector<std::size_t> particles_in_view(const VtuFrame& frame, const RenderOptions& options) {
  const bool needs_spacing = options.picture == RenderView::mid_width;
  return select_particles(frame, options, needs_spacing ? spacing_of(frame, options) : 0.0);
}

void render_frame_png(const VtuFrame& frame, const RenderOptions& options, const fs::path& png) {
  // An unknown field or a 2D frame in a 3D view (std::invalid_argument) passes unwrapped.
  try {
    const Scene scene = make_scene(frame, options);
    const auto& kind = kinds(frame);
    const ColourAxis axis = colour_axis(
        *scene.field, options.range ? options.range : scene_range(frame, options, scene));
    const Layout layout = picture_layout(scene, options);

    Surface surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, layout.width, layout.height),
                    &cairo_surface_destroy);
    Context context(cairo_create(surface.get()), &cairo_destroy);
    cairo_t* cr = context.get();
    cairo_set_antialias(cr, CAIRO_ANTIALIAS_GOOD);
    cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
    cairo_paint(cr);
    draw_particles(cr, frame, kind, scene, axis, layout);
    draw_title(cr, frame, *scene.field, options, layout);
    const double x1 = draw_length_scale(cr, layout);
    draw_key(cr, layout, x1, options.show_dummy && options.picture != RenderView::top);
    draw_colour_bar(cr, *scene.field, axis, layout);

    cairo_surface_flush(surface.get());
    if (cairo_status(cr) != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error(cairo_status_to_string(cairo_status(cr)));
    const cairo_status_t written = cairo_surface_write_to_png(surface.get(), png.c_str());
    if (written != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error(
          fmt::format("cannot write the PNG: {}", cairo_status_to_string(written)));
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(fmt::format("{}: {}", png.string(), e.what()));
  }
}

FrameExtent frame_extent(const VtuFrame& frame, const RenderOptions& options) {
  const Scene scene = make_scene(frame, options);
  return {scene_range(frame, options, scene), scene.box};
}

}  // namespace granmps
