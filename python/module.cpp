// granmps._core: the C++ side of the Python module (python/granmps/__init__.py holds the API
// users call). It binds what the command does, with no second implementation: the case parser
// (check), the run (run_case, restart_run) with a progress hook and Ctrl-C, and the VTU reader,
// whose arrays it hands to numpy without a copy. docs/python.md describes the module.
#include <fmt/format.h>
#include <omp.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <toml++/toml.h>
#include <charconv>
#include <chrono>
#include <cstdint>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "cases/builder.hpp"
#include "cases/params.hpp"
#include "commands/run.hpp"
#include "io/checkpoint.hpp"
#include "io/vtu_reader.hpp"
#include "solver/solver.hpp"

namespace py = pybind11;
using namespace granmps;

namespace {

// ---- a case given as a Python dict, as TOML -------------------------------------------------

// The name a dict case carries in messages and in summary.json's case_file.
constexpr const char* dict_case_name = "case dict";

toml::table to_table(py::handle d, const std::string& where);
toml::array to_array(py::handle list, const std::string& where);

// Calls sink with the TOML form of one Python value (bool, int, float, str, list, tuple, dict,
// or a numpy scalar); anything else is a CaseError naming the key.
template <typename Sink>
void with_toml_value(py::handle v, const std::string& where, Sink&& sink) {
  if (py::isinstance<py::bool_>(v)) {
    sink(v.cast<bool>());
  } else if (py::isinstance<py::int_>(v)) {
    sink(v.cast<std::int64_t>());
  } else if (py::isinstance<py::float_>(v)) {
    sink(v.cast<double>());
  } else if (py::isinstance<py::str>(v)) {
    sink(v.cast<std::string>());
  } else if (py::isinstance<py::dict>(v)) {
    sink(to_table(v, where));
  } else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    sink(to_array(v, where));
  } else if (py::hasattr(v, "dtype") && py::hasattr(v, "item")) {  // numpy scalar
    with_toml_value(v.attr("item")(), where, std::forward<Sink>(sink));
  } else {
    throw CaseError(fmt::format("{}: {}: a value of Python type {} has no case-file form",
                                dict_case_name, where,
                                py::str(v.get_type().attr("__name__")).cast<std::string>()));
  }
}

toml::table to_table(py::handle d, const std::string& where) {
  toml::table t;
  for (auto [key, value] : d.cast<py::dict>()) {
    if (!py::isinstance<py::str>(key))
      throw CaseError(fmt::format("{}: {}: every key must be a string", dict_case_name, where));
    const std::string k = key.cast<std::string>();
    with_toml_value(value, where.empty() ? k : where + "." + k,
                    [&](auto&& x) { t.insert_or_assign(k, std::forward<decltype(x)>(x)); });
  }
  return t;
}

toml::array to_array(py::handle list, const std::string& where) {
  toml::array a;
  int k = 0;
  for (py::handle item : list)
    with_toml_value(item, fmt::format("{}[{}]", where, k++),
                    [&a](auto&& x) { a.push_back(std::forward<decltype(x)>(x)); });
  return a;
}

// The case-file text of a dict of tables ({"case": {"type": "column", ...}, ...}).
std::string dict_to_toml(const py::dict& d) {
  std::ostringstream out;
  out << to_table(d, "");
  return out.str() + "\n";
}

// A value in TOML syntax, as --set takes it.
std::string toml_literal(const py::handle& value) {
  std::string out;
  with_toml_value(value, "value", [&](auto&& x) {
    using T = std::decay_t<decltype(x)>;
    if constexpr (std::is_same_v<T, double>) {
      // The shortest text that reads back as the same double, as Python's repr: 0.1, 1e-05.
      char buf[32];
      out.assign(buf, std::to_chars(buf, buf + sizeof buf, x).ptr);
      if (out.find_first_of(".en") == std::string::npos) out += ".0";
    } else {
      std::ostringstream v;
      if constexpr (std::is_same_v<T, toml::table> || std::is_same_v<T, toml::array>)
        v << x;
      else
        v << toml::value<T>(x);
      out = v.str();
    }
  });
  return out;
}

// "key=value" overrides (value in TOML syntax) from a dict {"numerics.spacing": 0.002, ...}.
std::vector<std::string> overrides_of(const py::object& set) {
  std::vector<std::string> out;
  if (set.is_none()) return out;
  for (auto [key, value] : set.cast<py::dict>())
    out.push_back(py::str(key).cast<std::string>() + "=" + toml_literal(value));
  return out;
}

// A case from a path (str or os.PathLike) or a dict, with the overrides.
CaseParams parse(const py::object& source, const py::object& set) {
  const auto overrides = overrides_of(set);
  if (py::isinstance<py::dict>(source))
    return parse_case_text(dict_to_toml(source.cast<py::dict>()), dict_case_name, overrides);
  return parse_case(py::str(source).cast<std::string>(), overrides);
}

py::object python_value(const Value& v) {
  return std::visit([](const auto& x) -> py::object { return py::cast(x); }, v);
}

// The resolved case as {table: {key: {"value", "unit", "origin"}}}, [[block]] tables as a list
// under "block"; only the keys that apply to the case, as `granmps check` prints them.
py::dict resolved_dict(const CaseParams& p) {
  py::dict out;
  py::list blocks;
  for (int b = 0; b < p.blocks(); ++b) blocks.append(py::dict());
  for (const auto& [key, s] : p.settings) {
    if (!p.applies(key)) continue;
    const auto dot = key.rfind('.');
    const std::string table = key.substr(0, dot), leaf = key.substr(dot + 1);
    const KeySpec* spec = find_key_spec(key);
    py::dict entry;
    entry["value"] = python_value(s.value);
    entry["unit"] = spec ? spec->unit : std::string();
    entry["origin"] = s.origin;
    if (table.starts_with("block[")) {
      const int b = std::stoi(table.substr(6));
      blocks[static_cast<std::size_t>(b)].cast<py::dict>()[py::str(leaf)] = entry;
      continue;
    }
    if (!out.contains(table)) out[py::str(table)] = py::dict();
    out[py::str(table)].cast<py::dict>()[py::str(leaf)] = entry;
  }
  if (p.blocks() > 0) out["block"] = blocks;
  return out;
}

py::dict check(const py::object& source, const py::object& set) {
  const CaseParams p = parse(source, set);
  const BuildCount count = check_build(p);  // the geometry too, as `granmps check` does
  py::dict out;
  out["case"] = resolved_dict(p);
  out["toml"] = p.to_toml();
  out["material_particles"] = count.material;
  out["gate_particles"] = count.total - count.material;
  out["wall_sites"] = count.wall_sites;
  return out;
}

// ---- runs ------------------------------------------------------------------------------------

// Runs `go(options)` with the GIL released. After every step the hook takes the GIL back, lets
// Python handle a pending signal (Ctrl-C raises KeyboardInterrupt there) and calls progress; an
// exception from either, or progress returning False, stops the run with its checkpoint. The
// Python exception is raised again once the run has written its outputs.
template <typename Go>
void run_with_hooks(RunOptions opt, const std::string& dir, const py::object& progress, Go&& go) {
  opt.catch_signals = false;
  std::optional<py::error_already_set> pending;
  opt.after_step = [&](const StepReport& r) {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {
      pending.emplace();
      return false;
    }
    if (progress.is_none()) return true;
    try {
      py::dict d;
      d["time"] = r.time;
      d["end_time"] = r.end_time;
      d["dt"] = r.dt;
      d["steps"] = r.steps;
      d["ppe_iterations"] = r.ppe_iterations;
      d["wall_seconds"] = r.wall_seconds;
      const py::object keep_going = progress(d);
      return keep_going.is_none() || keep_going.cast<bool>();
    } catch (py::error_already_set& e) {
      pending.emplace(std::move(e));
      return false;
    }
  };
  // run_case sets OpenMP's thread count for the process; the caller's is restored after.
  struct RestoreThreads {
    int threads = omp_get_max_threads();
    ~RestoreThreads() { omp_set_num_threads(threads); }
  } restore_threads;
  try {
    py::gil_scoped_release release;
    go(opt);
  } catch (const RunInterrupted&) {
    if (pending && pending->matches(PyExc_KeyboardInterrupt)) {
      PyErr_SetString(PyExc_KeyboardInterrupt,
                      fmt::format("granmps: the run stopped after its step, with a checkpoint in "
                                  "{0}; granmps.restart('{0}') continues it",
                                  dir)
                          .c_str());
      throw py::error_already_set();
    }
    if (pending) throw std::move(*pending);
    // progress said stop: summary.json says "interrupted"
  }
}

RunOptions run_options(const py::object& out, int threads, bool force, bool quiet, bool verbose) {
  RunOptions opt;
  if (!out.is_none()) opt.out_dir = py::str(out).cast<std::string>();
  opt.threads = threads;
  opt.force = force;
  opt.quiet = quiet;
  opt.verbose = verbose;
  return opt;
}

std::string run(const py::object& source, const py::object& set, const py::object& out, int threads,
                bool force, bool quiet, bool verbose, const py::object& progress) {
  const CaseParams params = parse(source, set);
  if (out.is_none() && params.file == dict_case_name && !params.given("case.name"))
    throw CaseError(fmt::format(
        "{}: a case given as a dict has no file name to name its run directory: give out= or "
        "case.name",
        dict_case_name));
  RunOptions opt = run_options(out, threads, force, quiet, verbose);
  const std::string dir = run_directory(params, opt).string();
  run_with_hooks(opt, dir, progress, [&](const RunOptions& o) { return run_case(params, o); });
  return dir;
}

std::string restart(const std::string& run_dir, const py::object& set, int threads, bool quiet,
                    bool verbose, const py::object& progress) {
  const auto overrides = overrides_of(set);
  RunOptions opt = run_options(py::none(), threads, false, quiet, verbose);
  run_with_hooks(opt, run_dir, progress,
                 [&](const RunOptions& o) { return restart_run(run_dir, overrides, o); });
  return run_dir;
}

// ---- frames ----------------------------------------------------------------------------------

// A numpy array that owns the vector's storage (no copy): shape (n,) or (n, 3).
template <typename T>
py::array_t<double> adopt(std::vector<T>&& v) {
  constexpr py::ssize_t width = sizeof(T) / sizeof(double);
  auto* owned = new std::vector<T>(std::move(v));
  py::capsule owner(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  const auto n = static_cast<py::ssize_t>(owned->size());
  auto* data = reinterpret_cast<double*>(owned->data());
  if constexpr (width == 1) return py::array_t<double>({n}, data, owner);
  return py::array_t<double>({n, width}, data, owner);
}

py::dict read_frame_dict(const std::string& file) {
  VtuFrame f;
  {
    py::gil_scoped_release release;
    f = granmps::read_frame(file);
  }
  py::dict out;
  out["time"] = f.time;
  out["points"] = adopt(std::move(f.points));
  for (auto& [name, values] : f.scalars) out[py::str(name)] = adopt(std::move(values));
  for (auto& [name, values] : f.vectors) out[py::str(name)] = adopt(std::move(values));
  return out;
}

// Wall seconds of one read_vtu of the file, the command's reader alone, with no Python object
// made: what bench/python_frame_read.py holds granmps.Run.frame against.
double time_read_vtu(const std::string& file) {
  py::gil_scoped_release release;
  const auto t0 = std::chrono::steady_clock::now();
  const VtuFrame f = read_vtu(file);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "granmps's C++ core; use the granmps package, not this module";
  m.attr("__version__") = GRANMPS_VERSION;
  const auto case_error = py::register_exception<CaseError>(m, "CaseError", PyExc_ValueError);
  py::register_exception<CheckpointError>(m, "CheckpointError", case_error.ptr());
  py::register_exception<StepFailure>(m, "StepFailure", PyExc_RuntimeError);
  m.def("check", &check, py::arg("case"), py::arg("set") = py::none());
  m.def("case_toml", &dict_to_toml, py::arg("case"));
  m.def("toml_literal", &toml_literal, py::arg("value"));
  m.def("run", &run, py::arg("case"), py::arg("set"), py::arg("out"), py::arg("threads"),
        py::arg("force"), py::arg("quiet"), py::arg("verbose"), py::arg("progress"));
  m.def("restart", &restart, py::arg("run_dir"), py::arg("set"), py::arg("threads"),
        py::arg("quiet"), py::arg("verbose"), py::arg("progress"));
  m.def("read_frame", &read_frame_dict, py::arg("file"));
  m.def("time_read_vtu", &time_read_vtu, py::arg("file"));
  m.def(
      "read_pvd", [](const std::string& file) { return read_pvd(file); }, py::arg("file"));
}
