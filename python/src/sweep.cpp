// Studies from Python (pdlab.sweep): the variants of a StudySpec run by run_study, with its
// up-to-date logic and index files, but each in this process (StudyRunOptions::in_process)
// instead of a pdlab process of its own. Ctrl-C stops every running variant and starts no more.
#include <omp.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <future>
#include <thread>

#include <fmt/core.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/study.hpp"

namespace pdlab::py {
namespace {

// One variant, as `pdlab run BASE -q -o DIR -t THREADS --set ...` would run it; its one-line
// outcome (the message the command line prints) in the log.
int run_variant_here(const std::string& base, const std::vector<std::string>& overrides, const std::string& dir,
                     const std::string& log, int threads, std::atomic<bool>& stop) {
  std::ofstream lf(log, std::ios::trunc);
  if (stop) {
    lf << "pdlab: interrupted: not started (the sweep was interrupted)\n";
    return kExitInterrupted;
  }
  omp_set_num_threads(threads);
  try {
    const ExperimentConfig cfg = load_experiment(base, overrides);
    RunOptions opt;
    opt.out_dir = dir;
    opt.quiet = true;
    opt.plots = false;
    opt.stop_requested = [&stop] { return stop.load(); };
    const RunResult r = run_experiment(cfg, opt);
    const auto& s = r.summary;
    lf << fmt::format("pdlab: {}{}\n", s.value("status", std::string("failed")),
                      s.contains("message") ? ": " + s["message"].get<std::string>() : std::string());
    if (r.exit_code == kExitInterrupted) stop = true;
    return r.exit_code;
  } catch (const InputError& e) {
    lf << "pdlab: error: " << e.what() << "\n";
    return kExitInput;
  } catch (const std::exception& e) {  // a Python plugin's exception among them
    lf << "pdlab: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

struct SweepOutcome {
  int exit_code = 0;
  bool interrupted = false;
};

// Runs the study on a thread of its own while this (the main) thread lets Python's signal
// handlers run between variants: a Ctrl-C there (or during a run, through the run's own
// handlers) stops the study.
SweepOutcome run_sweep(const std::string& name, const std::string& base, const std::vector<std::pair<std::string, std::vector<std::string>>>& variants,
                       const std::string& out_dir, int jobs, bool force, bool quiet, const std::string& code_extra) {
  StudySpec st;
  st.file = base, st.name = name, st.base = base;
  for (const auto& [vname, ov] : variants) {
    try {
      load_experiment(base, ov);  // every variant a valid experiment before anything runs
    } catch (const InputError& e) {
      throw InputError(e.file(), e.line(), e.key(), fmt::format("{} (variant {})", e.message(), vname));
    }
    st.variants.push_back({vname, ov});
  }
  std::atomic<bool> stop{false};
  StudyRunOptions so;
  so.out_dir = out_dir, so.exe = module_file(), so.jobs = jobs, so.force = force, so.quiet = quiet, so.plots = false;
  so.code_extra = code_extra;
  so.in_process = [&stop](const std::string& b, const std::vector<std::string>& ov, const std::string& dir,
                          const std::string& log, int threads) { return run_variant_here(b, ov, dir, log, threads, stop); };
  std::packaged_task<int()> task([&] { return run_study(st, so); });
  std::future<int> done = task.get_future();
  bool py_interrupt = false;
  {
    pyb::gil_scoped_release nogil;
    std::thread worker(std::move(task));
    while (done.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
      pyb::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) {
        PyErr_Clear();  // raised again as pdlab.InterruptedError once the running variants stopped
        py_interrupt = true;
        stop = true;
      }
    }
    worker.join();
  }
  SweepOutcome o;
  o.exit_code = done.get();  // rethrows what run_study threw (an unwritable folder)
  o.interrupted = py_interrupt || stop;
  return o;
}

}  // namespace

void bind_sweep(pyb::module_& m) {
  m.def(
      "run_sweep",
      [](const std::string& name, const std::string& base,
         const std::vector<std::pair<std::string, std::vector<std::string>>>& variants, const std::string& out_dir,
         int jobs, bool force, bool quiet, const std::string& code_extra) {
        const SweepOutcome o = run_sweep(name, base, variants, out_dir, jobs, force, quiet, code_extra);
        return pyb::make_tuple(o.exit_code, o.interrupted);
      },
      pyb::arg("name"), pyb::arg("base"), pyb::arg("variants"), pyb::arg("out_dir"), pyb::arg("jobs") = 1,
      pyb::arg("force") = false, pyb::arg("quiet") = true, pyb::arg("code_extra") = "",
      "run a study's variants in this process; (worst exit code, interrupted), the index in OUT/sweep.json");
}

}  // namespace pdlab::py
