// Experiments from Python: an experiment file with overrides, what a run would do (pdlab check),
// and a run in this process with the GIL released while it steps.
#include <omp.h>

#include <chrono>
#include <cstring>
#include <optional>

#include <fmt/core.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/estimate.hpp"
#include "pdlab/fields.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/stops.hpp"
#include "pdlab/shapes.hpp"
#include "pdlab/system.hpp"
#include "pdlab/toml_writer.hpp"

namespace pdlab::py {
namespace {

using Array = pyb::array_t<double>;

Array to_array(const std::vector<double>& v, std::vector<pyb::ssize_t> shape) {
  Array a(shape);
  if (!v.empty()) std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(double));
  return a;
}

pyb::object json_to_python(const nlohmann::json& j) { return pyb::module_::import("json").attr("loads")(j.dump()); }

// OpenMP threads for the calling thread while it lives (0: leave them).
class Threads {
public:
  explicit Threads(int n) : old_(omp_get_max_threads()), set_(n > 0) {
    if (set_) omp_set_num_threads(n);
  }
  ~Threads() {
    if (set_) omp_set_num_threads(old_);
  }

private:
  int old_;
  bool set_;
};

// pdlab check's numbers, as a dict. A dt above the stable estimate is refused as the run would.
// A box as summary.json writes it: [[x0, y0], [x1, y1]] [m].
pyb::list bounds_list(const Box& b) {
  pyb::list lo, hi, out;
  lo.append(b.x0), lo.append(b.y0), hi.append(b.x1), hi.append(b.y1);
  out.append(lo), out.append(hi);
  return out;
}

pyb::dict check(const ExperimentConfig& cfg, int threads) {
  const Threads th(threads);
  double stable = 0, dt = 0, est = 0;
  long steps = 0;
  size_t n = 0, directed = 0, precrack = 0;
  int nx = 0, ny = 0;
  double dx = 0, horizon = 0, area = 0;
  size_t pieces = 1;
  bool full = true, lattice = true;
  PointSpacing spacing;
  {
    pyb::gil_scoped_release nogil;  // a Python gradient law or bond rule takes the GIL itself
    const System S(cfg);
    stable = S.stable_dt();
    dt = cfg.time.dt ? *cfg.time.dt : *cfg.time.safety * stable;
    steps = fixed_step_count(stop_times(cfg, dt), dt);
    n = S.n(), directed = S.bonds().size(), precrack = S.disc().precrack_bonds();
    horizon = S.horizon(), area = body_area(S.points());
    if (const auto& L = S.disc().lattice()) {
      nx = L->nx, ny = L->ny, dx = L->dx;
      full = L->full, pieces = count_pieces(S.points());
    } else {  // points on no lattice (a mesh, a point file)
      lattice = false, spacing = point_spacing(S.points());
    }
    est = estimated_seconds(cfg, static_cast<double>(steps) * static_cast<double>(directed), omp_get_max_threads());
  }
  if (cfg.time.dt && dt > stable && !cfg.time.allow_unstable)
    throw InputError(cfg.file, cfg.time.dt_line, "time.dt",
                     fmt::format("expected dt at most the stable estimate {:.4g} s (Silling & Askari 2005), got {:.4g}; "
                                 "set time.allow_unstable = true to run anyway", stable, dt));
  pyb::dict d;
  d["file"] = cfg.file;
  d["configuration_toml"] = to_toml(cfg.raw);
  d["points"] = n;
  if (!lattice)  // as summary.json's grid: no lattice, the points' spacing [m] and area [m^2]
    d["grid"] = pyb::dict(pyb::arg("lattice") = pyb::none(),
                          pyb::arg("spacing") = pyb::dict(pyb::arg("mean") = spacing.mean, pyb::arg("min") = spacing.min,
                                                          pyb::arg("max") = spacing.max),
                          pyb::arg("area") = area, pyb::arg("bounds") = bounds_list(cfg.geometry.bounds),
                          pyb::arg("file") = cfg.geometry.file);
  else if (full)
    d["grid"] = pyb::dict(pyb::arg("nx") = nx, pyb::arg("ny") = ny, pyb::arg("dx") = dx,
                          pyb::arg("covers") = pyb::make_tuple(nx * dx, ny * dx));
  else  // a shaped body: its lattice, as summary.json's grid
    d["grid"] = pyb::dict(pyb::arg("lattice") = pyb::make_tuple(nx, ny), pyb::arg("dx") = dx,
                          pyb::arg("covers") = pyb::make_tuple(nx * dx, ny * dx), pyb::arg("area") = area,
                          pyb::arg("pieces") = pieces);
  d["bonds"] = (directed - precrack) / 2;
  d["directed_bonds"] = directed;
  d["precrack_bonds"] = precrack;
  d["horizon"] = horizon;
  d["stable_dt"] = stable;
  d["dt"] = dt;
  d["steps"] = steps;
  // Exact for velocity Verlet with fixed steps; other integrators may differ by a step at a stop.
  d["steps_exact"] = cfg.time.integrator == "velocity_verlet";
  d["integrator"] = cfg.time.integrator;
  d["estimated_seconds"] = est;
  d["threads"] = omp_get_max_threads();
  return d;
}

// A Python exception raised while the run steps (by the progress callback or a signal handler):
// kept, the run stopped, and raised again once it has returned.
struct PendingError {
  std::optional<pyb::error_already_set> error;
  bool set() const { return error.has_value(); }
};

RunOptions run_options(const pyb::object& progress, const std::string& out, bool keep, double checkpoint_interval,
                       PendingError& pending) {
  RunOptions opt;
  opt.out_dir = out;
  opt.plots = false;
  opt.keep_results = keep || out.empty();
  opt.checkpoint_interval = checkpoint_interval;
  opt.quiet = progress.is_none() || (pyb::isinstance<pyb::bool_>(progress) && !progress.cast<bool>());
  if (!opt.quiet && !pyb::isinstance<pyb::bool_>(progress)) {
    pyb::function fn = progress;  // kept alive by the caller's frame for the run
    opt.progress = [fn, &pending](const Progress& p) {
      if (pending.set()) return;
      pyb::gil_scoped_acquire gil;
      try {
        fn(p);
      } catch (pyb::error_already_set& e) {
        pending.error.emplace(std::move(e));
      }
    };
  }
  // Python's own signal handlers (a Ctrl-C before the run's handlers are in place, SIGALRM, ...)
  // run here on the main thread, five times a second; an exception they raise stops the run.
  auto last = std::make_shared<std::chrono::steady_clock::time_point>();
  opt.stop_requested = [last, &pending] {
    if (pending.set()) return true;
    const auto now = std::chrono::steady_clock::now();
    if (now - *last < std::chrono::milliseconds(200)) return false;
    *last = now;
    pyb::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) pending.error.emplace();
    return pending.set();
  };
  return opt;
}

pyb::dict result_dict(RunResult&& r) {
  pyb::dict d;
  d["exit_code"] = r.exit_code;
  d["summary"] = json_to_python(r.summary);
  d["history_columns"] = r.history_columns;
  d["history_units"] = r.history_units;
  std::vector<double> flat;
  for (const auto& row : r.history) flat.insert(flat.end(), row.begin(), row.end());
  d["history"] = to_array(flat, {static_cast<pyb::ssize_t>(r.history.size()),
                                 static_cast<pyb::ssize_t>(r.history_columns.size())});
  const auto n = static_cast<pyb::ssize_t>(r.coordinates.size() / 2);
  d["coordinates"] = to_array(r.coordinates, {n, 2});
  d["spacing"] = to_array(r.spacing, {static_cast<pyb::ssize_t>(r.spacing.size())});
  d["area"] = to_array(r.area, {static_cast<pyb::ssize_t>(r.area.size())});
  pyb::list snaps;
  for (const auto& s : r.snapshots) {
    pyb::dict fields;
    for (const auto& [name, v] : s.fields) {
      const FieldSpec* f = find_field(name);
      const int c = f ? f->components : 1;
      fields[name.c_str()] = c == 1 ? to_array(v, {n}) : to_array(v, {n, c});
    }
    snaps.append(pyb::make_tuple(s.time, fields));
  }
  d["snapshots"] = snaps;
  return d;
}

pyb::dict run(const ExperimentConfig& cfg, int threads, const pyb::object& progress, const std::string& out, bool keep,
              double checkpoint_interval) {
  PendingError pending;
  const RunOptions opt = run_options(progress, out, keep, checkpoint_interval, pending);
  RunResult r;
  {
    const Threads th(threads);
    pyb::gil_scoped_release nogil;
    r = run_experiment(cfg, opt);
  }
  if (pending.set()) {
    // Ctrl-C before the run's own handlers were in place: it stopped as SIGINT stops it,
    // "interrupted" (pdlab.InterruptedError); any other exception is raised as it was.
    if (r.exit_code != kExitInterrupted || !pending.error->matches(PyExc_KeyboardInterrupt))
      throw std::move(*pending.error);
    pending.error.reset();
  }
  return result_dict(std::move(r));
}

}  // namespace

void bind_experiment(pyb::module_& m) {
  pyb::class_<ExperimentConfig>(m, "Config", "an experiment file after its overrides, checked")
      .def_readonly("file", &ExperimentConfig::file)
      .def_property_readonly("name", [](const ExperimentConfig& c) { return c.experiment.name; })
      .def_property_readonly("title", [](const ExperimentConfig& c) { return c.experiment.title; })
      .def_property_readonly("toml", [](const ExperimentConfig& c) { return to_toml(c.raw); })
      .def("check", &check, pyb::arg("threads") = 0)
      .def("run", &run, pyb::arg("threads") = 0, pyb::arg("progress") = pyb::none(), pyb::arg("out") = "",
           pyb::arg("keep") = true, pyb::arg("checkpoint_interval") = -1.0);
  m.def(
      "load_experiment",
      [](const std::string& path, const std::vector<std::string>& overrides) {
        pyb::gil_scoped_release nogil;
        return load_experiment(path, overrides);
      },
      pyb::arg("path"), pyb::arg("overrides") = std::vector<std::string>{});
  pyb::class_<Progress>(m, "Progress", "where a run stands: simulated time t of end [s], step, wall time elapsed and eta [s]")
      .def_readonly("t", &Progress::t)
      .def_readonly("end", &Progress::end)
      .def_readonly("step", &Progress::step)
      .def_readonly("elapsed", &Progress::elapsed)
      .def_readonly("eta", &Progress::eta)
      .def_property_readonly("fraction", [](const Progress& p) { return p.end > 0 ? p.t / p.end : 1.0; })
      .def("__repr__", [](const Progress& p) {
        return fmt::format("Progress({:.1f}%, t={:.6g} s, step {}, elapsed {:.2f} s, eta {:.2f} s)",
                           p.end > 0 ? 100 * p.t / p.end : 100.0, p.t, p.step, p.elapsed, p.eta);
      });
}

}  // namespace pdlab::py
