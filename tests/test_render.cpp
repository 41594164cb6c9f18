#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <cairo.h>

#include "core/exit_codes.hpp"
#include "core/particles.hpp"
#include "io/pvd.hpp"
#include "io/render.hpp"
#include "io/vtu.hpp"
#include "io/vtu_reader.hpp"

// Under LeakSanitizer: fontconfig, which cairo's text drawing uses, keeps process-lifetime
// caches that it frees only in FcFini(); they are not leaks of ours.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libfontconfig.so\n";
}

namespace granmps {
namespace {

namespace fs = std::filesystem;

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class RenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() /
           ("granmps_test_render_" + std::to_string(rd()) + "_" + std::to_string(rd()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A 20 x 10 block of fluid above a floor of walls and a layer of dummies, spacing 0.01 m, with a
  // speed that grows to the right so that the picture has a range of colours.
  static void small_column(ParticleSet<2>& ps) {
    const double l0 = 0.01;
    for (int i = 0; i < 20; ++i) {
      ps.add(Vec<2>{{i * l0, -2 * l0}}, Kind::dummy);
      ps.add(Vec<2>{{i * l0, -l0}}, Kind::wall);
      for (int j = 0; j < 10; ++j) {
        const std::size_t k = ps.add(Vec<2>{{i * l0, j * l0}}, Kind::fluid);
        ps.velocity()[k] = Vec<2>{{0.1 * i, -0.05 * j}};
        ps.pressure()[k] = 1000.0 * 9.81 * (10 - j) * l0;
      }
    }
  }

  // A 3D deposit for the mid-width and top views, spacing 0.01 m: nx x nz columns (x, z) of fluid,
  // low layers high, and high layers for the columns from i = tall_from on (a taller column at
  // the +x end), each on a wall above a dummy. Centres at (i + 0.5) l0 across, (j + 0.5) l0 above
  // the floor y = 0. The particles go in column by column, so their order is not that of y.
  static constexpr int nx = 20, nz = 5, tall_from = 15, low = 3, high = 6;
  static void deposit_3d(ParticleSet<3>& ps) {
    const double l0 = 0.01;
    for (int i = 0; i < nx; ++i) {
      for (int k = 0; k < nz; ++k) {
        const double x = (i + 0.5) * l0, z = (k + 0.5) * l0;
        ps.add(Vec<3>{{x, -1.5 * l0, z}}, Kind::dummy);
        ps.add(Vec<3>{{x, -0.5 * l0, z}}, Kind::wall);
        for (int j = 0; j < (i < tall_from ? low : high); ++j) {
          const std::size_t n = ps.add(Vec<3>{{x, (j + 0.5) * l0, z}}, Kind::fluid);
          ps.velocity()[n] = Vec<3>{{0.1 * i, 0.0, 0.01 * k}};
        }
      }
    }
  }
  static constexpr std::size_t fluid_per_layer = tall_from * low + (nx - tall_from) * high;

  VtuFrame deposit_frame() const {
    ParticleSet<3> ps;
    deposit_3d(ps);
    write_vtu(dir_ / "deposit.vtu", ps, 0.5);
    return read_vtu(dir_ / "deposit.vtu");
  }

  fs::path dir_;
};

TEST_F(RenderTest, VtuReadsBackWhatWasWritten) {
  ParticleSet<2> ps;
  auto& mu = ps.add_scalar("mu");
  auto& flag = ps.add_int("free_surface");
  ps.add_scalar("scratch", Output::no);
  const std::vector<Vec<2>> x = {{{0.1, 0.2}}, {{1.0 / 3.0, -2.5e-7}}, {{-1e300, 5e-324}}};
  for (const auto& p : x) ps.add(p, Kind::fluid);
  ps.kind()[1] = static_cast<std::int32_t>(Kind::wall);
  ps.kind()[2] = static_cast<std::int32_t>(Kind::dummy);
  ps.velocity()[1] = Vec<2>{{0.7, -0.3}};
  ps.pressure() = {101325.0, 0.1 + 0.2, -1.0 / 7.0};
  mu = {0.38, 0.64, std::nan("")};
  flag = {1, 0, -5};
  const double time = 0.1 + 0.2;
  const fs::path file = dir_ / "frame.vtu";
  write_vtu(file, ps, time);

  const VtuFrame f = read_vtu(file);
  EXPECT_TRUE(same_bits(f.time, time));
  ASSERT_EQ(f.points.size(), x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_TRUE(same_bits(f.points[i][0], x[i][0]));
    EXPECT_TRUE(same_bits(f.points[i][1], x[i][1]));
    EXPECT_EQ(f.points[i][2], 0.0);
    EXPECT_TRUE(same_bits(f.vectors.at("velocity")[i][0], ps.velocity()[i][0]));
    EXPECT_TRUE(same_bits(f.vectors.at("velocity")[i][1], ps.velocity()[i][1]));
    EXPECT_EQ(f.vectors.at("velocity")[i][2], 0.0);
    EXPECT_TRUE(same_bits(f.scalars.at("pressure")[i], ps.pressure()[i]));
    EXPECT_TRUE(same_bits(f.scalars.at("mu")[i], mu[i]));
    EXPECT_EQ(f.scalars.at("free_surface")[i], flag[i]);
    EXPECT_EQ(f.scalars.at("kind")[i], ps.kind()[i]);
  }
  // Output::no fields are not in the file, and positions are the points only.
  EXPECT_FALSE(f.scalars.contains("scratch"));
  EXPECT_FALSE(f.scalars.contains("id"));
  EXPECT_FALSE(f.vectors.contains("position"));
}

TEST_F(RenderTest, VtuReads3DPoints) {
  ParticleSet<3> ps;
  ps.add(Vec<3>{{0.1, 0.2, 0.3}}, Kind::fluid);
  ps.velocity()[0] = Vec<3>{{1.0, 2.0, 3.0}};
  write_vtu(dir_ / "f3.vtu", ps, 2.5);
  const VtuFrame f = read_vtu(dir_ / "f3.vtu");
  ASSERT_EQ(f.points.size(), 1u);
  EXPECT_TRUE(same_bits(f.points[0][2], 0.3));
  EXPECT_EQ(f.vectors.at("velocity")[0][2], 3.0);
  EXPECT_EQ(f.time, 2.5);
}

TEST_F(RenderTest, VtuReaderRejectsTruncatedAndMalformedFiles) {
  ParticleSet<2> ps;
  small_column(ps);
  const fs::path good = dir_ / "good.vtu";
  write_vtu(good, ps, 0.5);
  const std::string bytes = read_bytes(good);
  const std::size_t data = bytes.find("<AppendedData");
  ASSERT_NE(data, std::string::npos);

  const auto expect_rejected = [&](const std::string& content, const std::string& what) {
    const fs::path bad = dir_ / "bad.vtu";
    std::ofstream(bad, std::ios::binary) << content;
    try {
      read_vtu(bad);
      ADD_FAILURE() << what << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    }
  };
  // Cut in the header, at the start of the data, inside the data, and just before the trailer.
  for (const std::size_t cut : {std::size_t{40}, data / 2, data + 40, bytes.size() / 2,
                                bytes.size() - 20, bytes.size() - 12})
    expect_rejected(bytes.substr(0, cut), "a file cut at byte " + std::to_string(cut));
  std::string wrong_order = bytes;
  wrong_order.replace(wrong_order.find("LittleEndian"), 12, "BigEndian");
  expect_rejected(wrong_order, "a big-endian header");
  std::string wrong_count = bytes;
  const std::size_t at = wrong_count.find("NumberOfPoints=\"") + 16;
  wrong_count.insert(at, "9");
  expect_rejected(wrong_count, "a wrong point count");

  EXPECT_THROW(read_vtu(dir_ / "missing.vtu"), std::runtime_error);
}

TEST_F(RenderTest, PvdReadsBackTheSeries) {
  PvdSeries pvd(dir_ / "frames.pvd");
  pvd.add(0.0, "frames/frame_00000.vtu");
  pvd.add(0.1 + 0.2, "frames/frame_00001.vtu");
  const auto entries = read_pvd(dir_ / "frames.pvd");
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[0].first, 0.0);
  EXPECT_TRUE(same_bits(entries[1].first, 0.1 + 0.2));
  EXPECT_EQ(entries[1].second, "frames/frame_00001.vtu");

  std::ofstream(dir_ / "cut.pvd") << read_bytes(dir_ / "frames.pvd").substr(0, 150);
  EXPECT_THROW(read_pvd(dir_ / "cut.pvd"), std::runtime_error);
}

struct Png {
  int width = 0, height = 0;
  bool all_white = true;
  bool has_colour = false;  // some pixel that is not grey, i.e. a coloured fluid particle
};

Png load_png(const fs::path& file) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(file.c_str());
  Png png;
  EXPECT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS) << file;
  if (cairo_surface_status(s) == CAIRO_STATUS_SUCCESS) {
    png.width = cairo_image_surface_get_width(s);
    png.height = cairo_image_surface_get_height(s);
    const unsigned char* data = cairo_image_surface_get_data(s);
    const int stride = cairo_image_surface_get_stride(s);
    for (int y = 0; y < png.height; ++y) {
      for (int x = 0; x < png.width; ++x) {
        std::uint32_t px = 0;
        std::memcpy(&px, data + y * stride + 4 * x, sizeof px);
        const std::uint32_t r = (px >> 16) & 0xff, g = (px >> 8) & 0xff, b = px & 0xff;
        if ((px & 0xffffff) != 0xffffff) png.all_white = false;
        if (r != g || g != b) png.has_colour = true;
      }
    }
  }
  cairo_surface_destroy(s);
  return png;
}

TEST_F(RenderTest, RendersAReadablePng) {
  ParticleSet<2> ps;
  small_column(ps);
  write_vtu(dir_ / "frame.vtu", ps, 0.25);
  const VtuFrame frame = read_vtu(dir_ / "frame.vtu");

  RenderOptions opt;
  opt.field = "speed";
  opt.time_unit_s = 0.1;
  opt.spacing_m = 0.01;
  const fs::path wide = dir_ / "wide.png";
  render_frame_png(frame, opt, wide);
  const Png a = load_png(wide);
  EXPECT_EQ(a.width, 1200);
  EXPECT_EQ(a.height % 2, 0);  // H.264 in yuv420p needs even sizes
  EXPECT_LT(a.height, a.width);
  EXPECT_FALSE(a.all_white);
  EXPECT_TRUE(a.has_colour);

  // A tall view gives a tall picture; the spacing is estimated when not given.
  opt.view = std::array<double, 4>{0.0, -0.02, 0.19, 0.5};
  opt.spacing_m = 0.0;
  opt.field = "pressure";
  const fs::path tall = dir_ / "tall.png";
  render_frame_png(frame, opt, tall);
  const Png b = load_png(tall);
  EXPECT_EQ(b.width, 1200);
  EXPECT_EQ(b.height % 2, 0);
  EXPECT_GT(b.height, b.width);
  EXPECT_TRUE(b.has_colour);
}

TEST_F(RenderTest, UnknownOrMissingFieldIsAnError) {
  ParticleSet<2> ps;
  small_column(ps);
  write_vtu(dir_ / "frame.vtu", ps, 0.0);
  const VtuFrame frame = read_vtu(dir_ / "frame.vtu");
  RenderOptions opt;
  opt.field = "temperature";
  try {
    render_frame_png(frame, opt, dir_ / "x.png");
    ADD_FAILURE() << "an unknown field was accepted";
  } catch (const std::invalid_argument& e) {
    // The message lists the valid names.
    EXPECT_NE(std::string(e.what()).find("shear_rate"), std::string::npos) << e.what();
  }
  // A known field that this frame lacks (no rheology fields were registered).
  opt.field = "eta";
  EXPECT_THROW(render_frame_png(frame, opt, dir_ / "x.png"), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir_ / "x.png"));

  // The run-level errors return a non-zero code before any frame is rendered.
  PvdSeries pvd(dir_ / "frames.pvd");
  pvd.add(0.0, "frame.vtu");
  EXPECT_NE(render_run(dir_, "temperature", RenderView::side, true), 0);
  EXPECT_NE(render_run(dir_ / "no_such_run", "speed", RenderView::side, true), 0);
  fs::create_directories(dir_ / "empty_run");
  EXPECT_NE(render_run(dir_ / "empty_run", "speed", RenderView::side, true), 0);
  EXPECT_FALSE(fs::exists(dir_ / "pictures"));
}

TEST_F(RenderTest, MidWidthDrawsTheMiddleLayer) {
  const VtuFrame frame = deposit_frame();
  RenderOptions opt;
  opt.picture = RenderView::mid_width;
  opt.spacing_m = 0.01;
  const std::vector<std::size_t> drawn = particles_in_view(frame, opt);
  // The fluid's z runs from 0.005 to 0.045 m, so the mid-plane is z = 0.025 m, the centre of the
  // layer k = 2; the next layers are a whole spacing from it, outside the half-spacing slab. That
  // layer holds a dummy, a wall and the fluid of each of the nx columns.
  EXPECT_EQ(drawn.size(), 2 * nx + fluid_per_layer);
  for (const std::size_t i : drawn) EXPECT_NEAR(frame.points[i][2], 0.025, 1e-12) << i;

  // The estimated spacing is the lattice's 0.01 m (every particle's nearest neighbour is one
  // spacing away), so it selects the same layer.
  opt.spacing_m = 0.0;
  EXPECT_EQ(particles_in_view(frame, opt), drawn);
  // Without dummies only the nx dummies of the layer go.
  opt.show_dummy = false;
  EXPECT_EQ(particles_in_view(frame, opt).size(), nx + fluid_per_layer);

  // The side view of the same frame draws every particle: a dummy, a wall and the fluid of every
  // column in all nz layers.
  opt.picture = RenderView::side;
  opt.show_dummy = true;
  EXPECT_EQ(particles_in_view(frame, opt).size(), nz * (2 * nx + fluid_per_layer));

  opt.picture = RenderView::mid_width;
  const fs::path png = dir_ / "mid.png";
  render_frame_png(frame, opt, png);
  const Png p = load_png(png);
  EXPECT_EQ(p.width, 1200);   // the default width
  EXPECT_TRUE(p.has_colour);  // the fluid is coloured by its speed
}

// The pixels of a PNG as 0xRRGGBB.
struct Pixels {
  int width = 0, height = 0;
  std::vector<std::uint32_t> rgb;  // row by row
};

Pixels read_pixels(const fs::path& file) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(file.c_str());
  Pixels p;
  EXPECT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS) << file;
  if (cairo_surface_status(s) == CAIRO_STATUS_SUCCESS) {
    p.width = cairo_image_surface_get_width(s);
    p.height = cairo_image_surface_get_height(s);
    const unsigned char* data = cairo_image_surface_get_data(s);
    const int stride = cairo_image_surface_get_stride(s);
    for (int y = 0; y < p.height; ++y) {
      for (int x = 0; x < p.width; ++x) {
        std::uint32_t px = 0;
        std::memcpy(&px, data + y * stride + 4 * x, sizeof px);
        p.rgb.push_back(px & 0xffffff);
      }
    }
  }
  cairo_surface_destroy(s);
  return p;
}

bool near_colour(std::uint32_t px, int r, int g, int b) {
  const int pr = static_cast<int>((px >> 16) & 0xff), pg = static_cast<int>((px >> 8) & 0xff),
            pb = static_cast<int>(px & 0xff);
  return std::abs(pr - r) <= 3 && std::abs(pg - g) <= 3 && std::abs(pb - b) <= 3;
}

TEST_F(RenderTest, TopViewShowsTheHighestFluidColouredByHeight) {
  const VtuFrame frame = deposit_frame();
  RenderOptions opt;
  opt.picture = RenderView::top;
  opt.spacing_m = 0.01;
  const std::vector<std::size_t> drawn = particles_in_view(frame, opt);
  // No dummies from above: the nx * nz walls, then every fluid particle.
  const std::size_t walls = nx * nz;
  ASSERT_EQ(drawn.size(), walls + nz * fluid_per_layer);
  for (std::size_t k = 0; k < walls; ++k) EXPECT_EQ(frame.scalars.at("kind")[drawn[k]], 1.0);
  // The fluid in ascending y, so that the highest particle over each place is drawn last, i.e. the
  // one seen.
  for (std::size_t k = walls; k < drawn.size(); ++k) {
    EXPECT_EQ(frame.scalars.at("kind")[drawn[k]], 0.0);
    if (k > walls) {
      EXPECT_LE(frame.points[drawn[k - 1]][1], frame.points[drawn[k]][1]);
    }
  }

  const fs::path png = dir_ / "top.png";
  render_frame_png(frame, opt, png);
  const Pixels p = read_pixels(png);
  ASSERT_EQ(p.width, 1200);
  // The deposit height of a column is its top particle's y + l0/2: 0.03 m for the low block, 0.06
  // m for the tall column, and the range runs from 0 to the highest, 0.06 m. So the tall column
  // is seen in viridis at 1 (yellow, 253 231 37) and the low block in viridis at 0.5 (teal, 33
  // 145 140). Lower particles would show darker colours (viridis at 1/6 ... 5/6 under the tall
  // column), so the yellow also says that the top particles are the ones seen.
  const double tall_x = 0.15;  // m: where the tall column starts
  double yellow_x = 0.0, teal_x = 0.0;
  std::size_t yellow = 0, teal = 0;
  for (int y = 0; y < p.height; ++y) {
    for (int x = 0; x < p.width; ++x) {
      const std::uint32_t px = p.rgb[static_cast<std::size_t>(y) * p.width + x];
      if (near_colour(px, 253, 231, 37)) {
        ++yellow;
        yellow_x += x;
      } else if (near_colour(px, 33, 145, 140)) {
        ++teal;
        teal_x += x;
      }
    }
  }
  // Each of the 5 x 5 tall columns' discs, about 55 px across, gives some 2000 pixels of its
  // colour, the low block's 15 x 5 three times as many; the colour bar gives a few of each.
  EXPECT_GT(yellow, 20000u);
  EXPECT_GT(teal, 2 * yellow);
  // The yellow lies over the tall column at the right (+x) of the picture, the teal to its left:
  // the tall column starts at x = 0.15 m of the 0.2 m shown, about 3/4 of the width (x grows to
  // the right), and the low block's middle, x = 0.075 m, is left of the picture's middle.
  yellow_x /= static_cast<double>(yellow);
  teal_x /= static_cast<double>(teal);
  EXPECT_GT(yellow_x, tall_x / 0.2 * p.width);
  EXPECT_LT(teal_x, 0.5 * p.width);
}

TEST_F(RenderTest, MidWidthAndTopNeedA3DFrame) {
  ParticleSet<2> ps;
  small_column(ps);
  write_vtu(dir_ / "frame.vtu", ps, 0.0);
  const VtuFrame frame = read_vtu(dir_ / "frame.vtu");
  RenderOptions opt;
  for (const RenderView view : {RenderView::mid_width, RenderView::top}) {
    opt.picture = view;
    // A 2D frame has no width to slice or to look down on: the caller's error.
    EXPECT_THROW(particles_in_view(frame, opt), std::invalid_argument);
    const std::string name = view == RenderView::top ? "top" : "mid-width";
    try {
      render_frame_png(frame, opt, dir_ / "x.png");
      ADD_FAILURE() << name << " of a 2D frame was accepted";
    } catch (const std::invalid_argument& e) {
      // The message names the view and what it needs.
      EXPECT_NE(std::string(e.what()).find("the " + name + " view needs a 3D run"),
                std::string::npos)
          << e.what();
    }
    EXPECT_FALSE(fs::exists(dir_ / "x.png"));
  }
  // The side view of the same frame is what it always was.
  opt.picture = RenderView::side;
  EXPECT_EQ(particles_in_view(frame, opt).size(), ps.size());

  // As a run: the usage exit code, before any picture is written.
  PvdSeries pvd(dir_ / "frames.pvd");
  pvd.add(0.0, "frame.vtu");
  EXPECT_EQ(render_run(dir_, "speed", RenderView::mid_width, true), exit_usage);
  EXPECT_EQ(render_run(dir_, "speed", RenderView::top, true), exit_usage);
  EXPECT_FALSE(fs::exists(dir_ / "pictures"));
}

TEST_F(RenderTest, RunPicturesAreNamedByView) {
  ParticleSet<3> ps;
  deposit_3d(ps);
  fs::create_directories(dir_ / "frames");
  write_vtu(dir_ / "frames" / "frame_00000.vtu", ps, 0.0);
  PvdSeries pvd(dir_ / "frames.pvd");
  pvd.add(0.0, "frames/frame_00000.vtu");
  // The top view is always coloured by the deposit height, so another field is refused.
  EXPECT_EQ(render_run(dir_, "pressure", RenderView::top, true), exit_usage);
  EXPECT_EQ(render_run(dir_, "speed", RenderView::mid_width, true), exit_ok);
  EXPECT_EQ(render_run(dir_, "speed", RenderView::top, true), exit_ok);
  // One series per field and view, so that neither replaces the other.
  EXPECT_TRUE(fs::exists(dir_ / "pictures" / "speed_mid-width_00000.png"));
  EXPECT_TRUE(fs::exists(dir_ / "pictures" / "height_top_00000.png"));
  EXPECT_FALSE(fs::exists(dir_ / "pictures" / "speed_00000.png"));
}

}  // namespace
}  // namespace granmps
