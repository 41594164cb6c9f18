// The series of a run's pictures and its movie (render.hpp): one colour range and region for the
// whole series, the frames drawn by render_frame_png, the movie by ffmpeg.
#include <algorithm>
#include <array>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <string_view>

#include <fmt/format.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "core/exit_codes.hpp"
#include "io/process.hpp"
#include "io/render.hpp"

namespace granmps {

namespace fs = std::filesystem;

namespace {

bool on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return false;
  std::string_view rest(path);
  while (true) {
    const std::size_t colon = rest.find(':');
    const std::string_view dir = rest.substr(0, colon);
    const fs::path candidate = fs::path(dir.empty() ? "." : std::string(dir)) / program;
    if (access(candidate.c_str(), X_OK) == 0) return true;
    if (colon == std::string_view::npos) return false;
    rest.remove_prefix(colon + 1);
  }
}

// Removes <stem>_NNNNN.png and <stem>.mp4 left by an earlier render, so that the pictures
// directory (and the movie ffmpeg builds from the numbered sequence) holds this series only.
void remove_old_pictures(const fs::path& dir, const std::string& stem) {
  fs::remove(dir / (stem + ".mp4"));
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    const std::string prefix = stem + "_";
    if (name.size() != prefix.size() + 9 || !name.starts_with(prefix) || !name.ends_with(".png"))
      continue;
    const std::string_view digits = std::string_view(name).substr(prefix.size(), 5);
    if (std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
      fs::remove(entry.path());
  }
}

// Frames per second of the movie: a typical run writes 30-300 frames, i.e. 2-20 s of movie.
constexpr int movie_fps = 15;

}  // namespace

int render_run(const fs::path& run_dir, const std::string& field_name, RenderView view,
               bool quiet) {
  const auto error = [](const std::string& what, int code) {
    fmt::print(stderr, "granmps render: {}\n", what);
    return code;
  };
  if (!fs::is_directory(run_dir))
    return error(fmt::format("{}: no such run directory", run_dir.string()), exit_usage);
  if (view == RenderView::top && field_name != RenderOptions{}.field)
    return error("the top view is coloured by the deposit height; --field does not apply",
                 exit_usage);
  const RenderField* field = nullptr;
  try {
    field = &render_field(field_name);
  } catch (const std::invalid_argument& e) {
    return error(e.what(), exit_usage);
  }
  const fs::path pvd = run_dir / "frames.pvd";
  if (!fs::exists(pvd))
    return error(fmt::format("{}: no frames.pvd (the run wrote no frames)", run_dir.string()),
                 exit_usage);

  try {
    const auto entries = read_pvd(pvd);
    if (entries.empty()) return error(fmt::format("{}: lists no frames", pvd.string()), exit_usage);

    RenderOptions options;
    options.field = field->name;
    options.picture = view;
    options.title = fs::canonical(run_dir).filename().string();
    const fs::path summary_file = run_dir / "summary.json";
    if (fs::exists(summary_file)) {
      std::ifstream in(summary_file);
      // A summary that does not parse only costs the time unit and spacing, not the pictures.
      const nlohmann::json summary = nlohmann::json::parse(in, nullptr, false);
      if (summary.is_discarded()) {
        fmt::print(stderr, "granmps render: {}: not valid JSON; ignored\n", summary_file.string());
      } else {
        if (summary.contains("time_unit_s") && summary["time_unit_s"].is_number())
          options.time_unit_s = summary["time_unit_s"].get<double>();
        if (summary.contains("spacing_m") && summary["spacing_m"].is_number())
          options.spacing_m = summary["spacing_m"].get<double>();
        if (summary.contains("case") && summary["case"].is_string())
          options.title = summary["case"].get<std::string>();
      }
    }

    // First pass: one colour range and one region for the whole series.
    std::optional<ColourRange> range;
    constexpr double inf = std::numeric_limits<double>::infinity();
    std::array<double, 4> region{inf, inf, -inf, -inf};
    for (const auto& [time, file] : entries) {
      FrameExtent extent;
      try {
        extent = frame_extent(read_frame(run_dir / file), options);
      } catch (const std::invalid_argument& e) {  // a view the frame cannot show
        return error(fmt::format("{}: {}", (run_dir / file).string(), e.what()), exit_usage);
      }
      if (const auto& r = extent.range)
        range =
            range ? ColourRange{std::min(range->min, r->min), std::max(range->max, r->max)} : *r;
      const auto& box = extent.region;
      region = {std::min(region[0], box[0]), std::min(region[1], box[1]),
                std::max(region[2], box[2]), std::max(region[3], box[3])};
    }
    options.range = range;
    options.view = region;

    // One series of pictures per field and view.
    const std::string stem =
        view == RenderView::side ? field->name
        : view == RenderView::top
            ? "height_top"
            : field->name + "_" + render_view_names()[static_cast<std::size_t>(view)];
    const fs::path pictures = run_dir / "pictures";
    fs::create_directories(pictures);
    remove_old_pictures(pictures, stem);
    if (!quiet)
      fmt::print(stderr, "granmps render: {} frames of {} -> {}\n", entries.size(), stem,
                 pictures.string());
    for (std::size_t i = 0; i < entries.size(); ++i)
      render_frame_png(read_frame(run_dir / entries[i].second), options,
                       pictures / fmt::format("{}_{:05d}.png", stem, i));

    const fs::path movie = pictures / (stem + ".mp4");
    if (!on_path("ffmpeg")) {
      fmt::print(stderr, "granmps render: ffmpeg is not on PATH; skipped the movie {}\n",
                 movie.string());
      return exit_ok;
    }
    const int rc =
        run_external({"ffmpeg", "-nostdin", "-y", "-loglevel", "error", "-framerate",
                      std::to_string(movie_fps), "-i", (pictures / (stem + "_%05d.png")).string(),
                      "-c:v", "libx264", "-pix_fmt", "yuv420p", movie.string()});
    if (rc != 0)
      return error(fmt::format("ffmpeg failed (exit status {}) making {}", rc, movie.string()),
                   exit_io);
    if (!quiet) fmt::print(stderr, "granmps render: wrote {}\n", movie.string());
    return exit_ok;
  } catch (const std::exception& e) {
    return error(e.what(), exit_io);
  }
}

}  // namespace granmps
