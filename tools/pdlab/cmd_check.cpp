// pdlab check: validate an experiment (or study) file and print what a run would do: the resolved
// configuration, points, bonds, stable step, the steps the run will take and its estimated cost.
#include <iostream>
#include <memory>

#include <fmt/core.h>
#include <fmt/ranges.h>
#include <omp.h>

#include "commands.hpp"
#include "pdlab/config.hpp"
#include "pdlab/point_source.hpp"
#include "pdlab/shapes.hpp"
#include "pdlab/estimate.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/stops.hpp"
#include "pdlab/study.hpp"
#include "pdlab/system.hpp"
#include "pdlab/toml_writer.hpp"

namespace pdlab::cli {
namespace {

struct CheckArgs {
  std::string file;
  std::vector<std::string> sets;
};

int check_study(const CheckArgs& a) {
  const StudySpec st = load_study(a.file, a.sets);
  fmt::print("study {}: {} variants of {}\n", st.name, st.variants.size(), st.base);
  for (const auto& v : st.variants) {
    System S(load_experiment(st.base, v.overrides));
    fmt::print("  {:<24} {:>7} points  stable dt {:.4g} s  {}\n", v.name, S.n(), S.stable_dt(), fmt::join(v.overrides, " "));
  }
  return kExitOk;
}

// The step count's line: exact for velocity Verlet (the rule fixed_step_count reproduces).
std::string steps_line(const ExperimentConfig& cfg, long steps) {
  const auto& p = cfg.time.params;
  if (p.has("adaptive") && p.boolean("adaptive"))
    return fmt::format("{} (an estimate: fixed steps of dt; {} adapts its step to the error control)", steps,
                       cfg.time.integrator);
  if (cfg.time.integrator != "velocity_verlet")
    return fmt::format("{} (velocity Verlet's landing on the stops; {} may differ by a step at a stop)", steps,
                       cfg.time.integrator);
  return fmt::format("{}", steps);
}

int check_experiment(const CheckArgs& a) {
  const ExperimentConfig cfg = load_experiment(a.file, a.sets);
  System S(cfg);
  const double stable = S.stable_dt();
  const double dt = cfg.time.dt ? *cfg.time.dt : *cfg.time.safety * stable;
  const long steps = fixed_step_count(stop_times(cfg, dt, S.load_breakpoints()), dt);
  std::cout << "# resolved configuration of " << a.file << "\n" << to_toml(cfg.raw) << "\n";
  if (const auto& L = S.disc().lattice(); L && L->full)
    fmt::print("points:          {} ({} x {}, grid covers {:.6g} x {:.6g} m)\n", S.n(), L->nx, L->ny, L->length(), L->width());
  else if (L)
    fmt::print("points:          {} (of a {} x {} lattice from ({:.6g}, {:.6g}) m, covering {:.6g} x {:.6g} m)\n", S.n(),
               L->nx, L->ny, L->x0, L->y0, L->length(), L->width());
  else if (cfg.geometry.cloud) {
    const SpacingSummary sp = summarize(*cfg.geometry.cloud);
    fmt::print("points:          {} (from the {} file {}, on no lattice)\n", S.n(), cfg.geometry.shape, cfg.geometry.file);
    fmt::print("spacing:         mean {:.6g} m (sqrt(area / points)); smallest {:.6g} m, largest {:.6g} m (sqrt of a point's "
               "area); nearest neighbours {:.6g} to {:.6g} m\n", sp.mean_size, sp.min_size, sp.max_size, sp.min_nearest,
               sp.max_nearest);
    for (const PointSet& s : cfg.geometry.cloud->sets)
      fmt::print("set:             {} ({}, {} points{})\n", s.name, s.dim == 2 ? "surface" : "curve", s.points.size(),
                 s.dim == 1 ? fmt::format(", length {:.6g} m", s.length) : "");
  } else
    fmt::print("points:          {}\n", S.n());
  const size_t pieces = count_pieces(S.points());
  fmt::print("body:            area covered {:.6g} m^2, {} piece{}\n", body_area(S.points()), pieces, pieces == 1 ? "" : "s");
  fmt::print("bonds:           {} intact pairs ({} directed, {} removed by pre-cracks)\n",
             (S.bonds().size() - S.disc().precrack_bonds()) / 2, S.bonds().size(), S.disc().precrack_bonds());
  if (cfg.geometry.cloud)
    fmt::print("horizon:         {:.6g} m{}\n", S.horizon(),
               cfg.discretization.m ? fmt::format(" (m = {} x the mean spacing {:.6g} m)", *cfg.discretization.m, cfg.discretization.dx)
                                    : fmt::format(" (given; {:.3g} x the mean spacing {:.6g} m)", S.horizon() / cfg.discretization.dx,
                                                  cfg.discretization.dx));
  else
    fmt::print("horizon:         {:.6g} m\n", S.horizon());
  fmt::print("stable dt:       {:.6g} s (Silling & Askari 2005)\n", stable);
  fmt::print("dt:              {:.6g} s = {:.3f} x stable{}\n", dt, dt / stable,
             dt > stable && !cfg.time.allow_unstable ? "  -- REFUSED: above the stable estimate" : "");
  const auto* integ = Registry<Integrator>::instance().find(cfg.time.integrator);
  std::unique_ptr<Integrator> made;
  try {  // a factory that refuses its parameters says so where the run builds it
    made = integ->make(cfg.time.params);
  } catch (const std::exception&) {
  }
  if (made && made->quasi_static()) {  // equilibria: no time steps to count
    fmt::print("steps:           {} load steps, each relaxed to equilibrium (its iterations depend on the body)\n",
               made->fixed_stops(cfg.time.end).size());
    return kExitOk;
  }
  fmt::print("steps:           {}\n", steps_line(cfg, steps));
  const double est = estimated_seconds(cfg, static_cast<double>(steps) * static_cast<double>(S.bonds().size()),
                                       omp_get_max_threads());
  fmt::print("estimated run:   {:.1f} s on {} threads\n", est, omp_get_max_threads());
  if (cfg.time.dt && dt > stable && !cfg.time.allow_unstable) return kExitInput;
  return kExitOk;
}

}  // namespace

Command add_check(CLI::App& app) {
  auto a = std::make_shared<CheckArgs>();
  auto* check = app.add_subcommand("check", "validate an experiment file and print what a run would do");
  check->add_option("file", a->file, "experiment file (TOML)")->required();
  check->add_option("--set", a->sets, "override a key (repeatable)");
  return {check, [a] { return is_study_file(a->file) ? check_study(*a) : check_experiment(*a); }};
}

}  // namespace pdlab::cli
