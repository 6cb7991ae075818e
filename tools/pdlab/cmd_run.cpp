// pdlab run: an experiment file (or --resume DIR), or a study file's variants; then the run's
// summary lines, then its pictures (tools/plot_fields.py, tools/plot_study.py).
#include <cstdio>
#include <memory>

#include <fmt/core.h>
#include <omp.h>

#include "commands.hpp"
#include "pdlab/checkpoint.hpp"
#include "pdlab/comm.hpp"
#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/study.hpp"

namespace pdlab::cli {
namespace {

struct RunArgs {
  std::string file, out_dir, resume_dir;
  std::vector<std::string> sets;
  bool quiet = false, no_plots = false, force = false;
  int threads = 0, jobs = 1;
  double checkpoint_interval = -1;
};

std::string resolve_out_dir(const ExperimentConfig& cfg, const std::string& cli_out) {
  if (!cli_out.empty()) return cli_out;
  if (!cfg.output.dir.empty()) return cfg.output.dir;
  return (fs::path("out") / cfg.experiment.name).string();
}

void print_summary(std::FILE* to, const ExperimentConfig& cfg, const nlohmann::json& s, const std::string& out_dir);

// What `pdlab run` prints after a run that did not complete: one line on stderr.
void print_failure(std::FILE* to, const nlohmann::json& s) {
  fmt::print(to, "pdlab: {}: {}\n", s.value("status", std::string("failed")), s.value("message", std::string()));
}

// A study's variant under mpirun, on the ranks of the current group (comm.hpp), as
// `pdlab run BASE -q -o DIR --set ...` runs it there; what that prints goes to the log (from
// the group's rank 0). Bad input and a failure on one rank alone are recorded as that run's exit
// codes; a failure of one rank of several would leave the others waiting: main ends every rank.
int run_variant_here(const std::string& base, const std::vector<std::string>& overrides, const std::string& dir,
                     const std::string& log, bool plots) {
  std::FILE* lf = comm::root() ? std::fopen(log.c_str(), "w") : nullptr;
  std::FILE* to = lf ? lf : stderr;
  int code = kExitOk;
  try {
    const ExperimentConfig cfg = load_experiment(base, overrides);
    RunOptions opt;
    opt.out_dir = dir;
    opt.quiet = true;
    const RunResult r = run_experiment(cfg, opt);
    code = r.exit_code;
    if (lf && code != kExitOk) print_failure(lf, r.summary);
    if (lf && code == kExitOk) print_summary(lf, cfg, r.summary, dir);
    if (lf) std::fflush(lf);
    if (lf && code == kExitOk && plots && cfg.output.plots && fs::exists(fs::path(dir) / "fields.h5"))
      draw_pictures("plot_fields.py", dir, true, log);
  } catch (const InputError& e) {
    if (lf) fmt::print(lf, "pdlab: error: {}\n", e.what());
    code = kExitInput;
  } catch (const std::exception& e) {
    if (comm::size() > 1) throw;
    fmt::print(to, "pdlab: error: {}\n", e.what());
    code = kExitFailure;
  }
  if (lf) std::fclose(lf);
  return code;
}

int run_study_file(const RunArgs& a) {
  if (comm::size() > 1 && a.jobs > 1) {
    if (comm::root()) fmt::print(stderr, "pdlab: error: run: -j {}: expected no -j under mpirun (each group of ranks runs one variant at a time; docs/scaling.md)\n", a.jobs);
    return kExitInput;
  }
  const StudySpec st = load_study(a.file, a.sets);
  StudyRunOptions so;
  so.out_dir = a.out_dir.empty() ? (fs::path("out") / st.name).string() : a.out_dir;
  so.exe = self_exe();
  so.jobs = a.jobs;
  so.force = a.force;
  so.quiet = a.quiet;
  so.plots = !a.no_plots;
  if (comm::size() > 1)
    so.in_process = [plots = so.plots](const std::string& base, const std::vector<std::string>& ov, const std::string& dir,
                                       const std::string& log, int) { return run_variant_here(base, ov, dir, log, plots); };
  const int rc = run_study(st, so);
  if (!comm::root()) return rc;  // under mpirun, world rank 0 reports and draws
  if (!a.quiet) fmt::print("{}: {} variants, index in {}/sweep.json and sweep.csv\n", st.name, st.variants.size(), so.out_dir);
  const int plots = a.no_plots ? kExitOk : draw_pictures("plot_study.py", so.out_dir, a.quiet);
  return rc != kExitOk ? rc : plots;
}

void print_summary(std::FILE* to, const ExperimentConfig& cfg, const nlohmann::json& s, const std::string& out_dir) {
  auto us = [](const nlohmann::json& v) {
    return v.is_null() ? std::string("not reached") : fmt::format("{:.2f} us", v.get<double>() * 1e6);
  };
  const auto& st = s["integrator_stats"];
  if (st.contains("iterations_per_step"))  // a quasi-static run: load steps, not time steps
    fmt::print(to, "{}: {} points, {} bonds, {} load steps, {} relaxation iterations\n", cfg.experiment.name,
               s["points"].get<size_t>(), s["bonds"].get<size_t>(), s["steps"].get<long>(), st["iterations"].get<long>());
  else
    fmt::print(to, "{}: {} points, {} bonds, {} steps of {:.4g} s (stable estimate {:.4g} s)\n", cfg.experiment.name,
               s["points"].get<size_t>(), s["bonds"].get<size_t>(), s["steps"].get<long>(), s["dt"].get<double>(),
               s["stable_dt"].get<double>());
  for (const auto& [name, p] : s["probes"].items())  // the probes that measure an arrival
    if (p.contains("arrival_time")) fmt::print(to, "  probe {:<14} arrival    {}\n", name, us(p["arrival_time"]));
  if (!cfg.cracks.empty()) {
    fmt::print(to, "  crack initiation        {}\n", us(s["crack"]["initiation_time"]));
    if (!s["crack"]["length"].is_null())
      fmt::print(to, "  crack length at end     {:.2f} mm, max speed {:.0f} m/s\n", s["crack"]["length"].get<double>() * 1e3,
                 s["crack"]["max_speed"].get<double>());
  }
  fmt::print(to, "  wall time {:.2f} s on {} threads, {:.3g} bond updates/s\n", s["wall_time_s"].get<double>(),
             s["threads"].get<int>(), s["bond_updates_per_s"].get<double>());
  fmt::print(to, "  output: {}\n", out_dir);
}

int run_experiment_file(const RunArgs& a) {
  if (!a.resume_dir.empty() && !fs::exists(fs::path(a.resume_dir) / kResolvedConfig))
    throw InputError(a.resume_dir, 0, "--resume", fmt::format("expected a run folder holding {} (written by pdlab run)", kResolvedConfig));
  const ExperimentConfig cfg = a.resume_dir.empty() ? load_experiment(a.file, a.sets)
                                                    : load_experiment((fs::path(a.resume_dir) / kResolvedConfig).string());
  RunOptions opt;
  opt.out_dir = a.resume_dir.empty() ? resolve_out_dir(cfg, a.out_dir) : a.resume_dir;
  opt.quiet = a.quiet;
  opt.checkpoint_interval = a.checkpoint_interval;
  opt.resume = !a.resume_dir.empty();
  const RunResult r = run_experiment(cfg, opt);
  const auto& s = r.summary;
  if (!comm::root()) return r.exit_code;  // an MPI run reports from rank 0
  if (r.exit_code != kExitOk) {
    print_failure(stderr, s);
    return r.exit_code;
  }
  print_summary(stdout, cfg, s, opt.out_dir);
  if (!cfg.output.plots || a.no_plots || !fs::exists(fs::path(opt.out_dir) / "fields.h5")) return kExitOk;
  return draw_pictures("plot_fields.py", opt.out_dir, a.quiet);
}

int run_command(const RunArgs& a) {
  if (a.file.empty() == a.resume_dir.empty()) {
    fmt::print(stderr, "pdlab: error: run: expected an experiment file or --resume DIR (exactly one)\n");
    return kExitInput;
  }
  if (!a.resume_dir.empty() && (!a.sets.empty() || !a.out_dir.empty())) {
    fmt::print(stderr, "pdlab: error: run --resume: --set and --out do not apply (the run continues in {} with its saved configuration)\n",
               a.resume_dir);
    return kExitInput;
  }
  if (a.threads > 0) omp_set_num_threads(a.threads);
  if (a.resume_dir.empty() && is_study_file(a.file)) {
    return run_study_file(a);
  }
  return run_experiment_file(a);
}

}  // namespace

Command add_run(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  auto* run = app.add_subcommand("run", "run an experiment file");
  run->add_option("file", a->file, "experiment file (TOML); not with --resume");
  run->add_option("--checkpoint-interval", a->checkpoint_interval,
                  "write a restart file every T seconds of wall-clock time (0: every step; over MPI ranks every 64th) into OUT/checkpoints")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--resume", a->resume_dir, "continue the run in DIR from its newest checkpoint (uses DIR/config.resolved.toml)");
  run->add_option("-o,--out", a->out_dir, "output folder (default: [output] dir, else out/<name>)");
  run->add_option("--set", a->sets, "override a key: --set discretization.dx=1e-3 (repeatable)");
  run->add_option("-t,--threads", a->threads, "OpenMP threads (default: all cores)");
  run->add_flag("-q,--quiet", a->quiet, "no progress output");
  run->add_flag("--no-plots", a->no_plots, "do not draw PNG pictures");
  run->add_option("-j,--jobs", a->jobs, "studies: variants run at once")->check(CLI::PositiveNumber);
  run->add_flag("--force", a->force, "studies: rerun variants whose results are up to date");
  return {run, [a] { return run_command(*a); }};
}

}  // namespace pdlab::cli
