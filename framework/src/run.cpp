// The run driver (simulation.hpp): builds the System and the integrator, plans the stop times,
// then advances the integrator from stop to stop and calls the observers (observer.hpp), which
// do everything else: energies, cracks, probes, faults, interrupts, checkpoints, progress,
// history.csv, fields.h5. At the end it writes summary.json from its own part and theirs.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/core.h>

#include "pdlab/checkpoint.hpp"
#include "pdlab/comm.hpp"
#include "pdlab/shapes.hpp"
#include "pdlab/error.hpp"
#include "pdlab/fields.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/output.hpp"
#include "pdlab/stops.hpp"
#include "pdlab/toml_writer.hpp"

namespace fs = std::filesystem;

namespace pdlab {

using Clock = std::chrono::steady_clock;

double RunContext::wall_time() const {
  return wall_before + std::chrono::duration<double>(Clock::now() - t_run0).count();
}

namespace {

// Every stop time after t = 0 (stops.hpp), with what is taken there (the motion loads' corners:
// nothing, the step only lands there).
// An integrator with stops of its own (Integrator::fixed_stops: a quasi-static run's load steps)
// samples history at each, and takes each snapshot at the first of them at or after its time.
std::vector<Stop> plan_stops(const ExperimentConfig& cfg, double dt, const std::vector<double>& breakpoints,
                             const Integrator& integ) {
  const double end = cfg.time.end, hi = cfg.output.history_interval;
  std::vector<Stop> stops;
  if (const std::vector<double> own = integ.fixed_stops(end); !own.empty()) {
    for (double t : own) stops.push_back({t, true, false});
    for (double q : cfg.output.snapshots) {
      if (q <= 0) continue;  // taken at the start
      const auto it = std::find_if(stops.begin(), stops.end(), [&](const Stop& s) { return s.t >= q * (1 - 1e-12); });
      if (it != stops.end()) it->snapshot = true;
    }
    return stops;
  }
  for (double t : stop_times(cfg, dt, breakpoints)) {
    if (t <= 0) continue;
    Stop s{t, std::abs(std::remainder(t, hi)) <= 1e-9 * dt || t == end, false};
    for (double q : cfg.output.snapshots) s.snapshot |= std::abs(q - t) <= 1e-9 * dt;
    stops.push_back(s);
  }
  return stops;
}

class Run {
public:
  Run(const ExperimentConfig& cfg, const RunOptions& opt) : cfg_(cfg), opt_(opt) {
    const auto t_setup0 = Clock::now();
    sys_ = std::make_unique<System>(cfg);  // throws InputError before anything is written
    choose_step();
    integ_ = Registry<Integrator>::instance().find(cfg.time.integrator)->make(cfg.time.params);
    check_options();
    if (opt.resume) load_checkpoint();
    observers_ = make_observers(cfg, opt);
    ctx_ = std::make_unique<RunContext>(cfg, opt, *sys_, *integ_);
    RunContext& c = *ctx_;
    c.dt = dt_, c.stable_dt = stable_, c.fault_cause = fault_cause();
    c.stops = plan_stops(cfg, dt_, sys_->load_breakpoints(), *integ_);
    c.source_file = ck_ ? ck_->meta.value("source_file", cfg.file) : cfg.file;
    c.resumed = ck_.has_value(), c.resumed_from = ck_path_;
    c.result = &result_;
    for (auto& o : observers_) c.observers.push_back(o.get());
    prepare_folder();
    start_state();
    setup_s_ = std::chrono::duration<double>(Clock::now() - t_setup0).count();
  }

  RunResult execute() {
    RunContext& c = *ctx_;
    System& S = *sys_;
    S.reset_model_time();  // the stepping's share only (init's first evaluation is set-up)
    c.t_run0 = Clock::now();
    S.set_after_step([&c](long step, double t, const double*, const double*) {
      for (Observer* o : c.observers) o->step(c, step, t);
    });
    RunEnd end;
    try {
      for (Observer* o : c.observers) o->start(c);
      step_through_stops();
    } catch (const UnstableError& e) {
      end = {"unstable", e.what(), kExitUnstable};
    } catch (const Interrupted& i) {
      end = {"interrupted", interrupt_message(i.signal), kExitInterrupted};
    } catch (const std::exception& e) {
      if (comm::size() > 1) throw;  // one rank's failure: main ends every rank (comm::abort)
      end = {"failed", e.what(), kExitFailure};
    }
    run_s_ = std::chrono::duration<double>(Clock::now() - c.t_run0).count();
    for (Observer* o : c.observers) o->finish(c, end);
    S.set_after_step(nullptr);
    if (opt_.on_finish) opt_.on_finish(S);
    result_.exit_code = end.exit_code;
    result_.summary = summary(end);
    if (c.writes_files() && comm::root())
      write_file_atomic((fs::path(opt_.out_dir) / "summary.json").string(), result_.summary.dump(2) + "\n");
    return std::move(result_);
  }

private:
  // dt from [time] (or the safety factor), refused above the stable estimate unless allowed.
  void choose_step() {
    stable_ = sys_->stable_dt();
    dt_ = cfg_.time.dt ? *cfg_.time.dt : *cfg_.time.safety * stable_;
    if (cfg_.time.dt && dt_ > stable_ && !cfg_.time.allow_unstable)
      throw InputError(cfg_.file, cfg_.time.dt_line, "time.dt",
                       fmt::format("expected dt at most the stable estimate {:.4g} s (Silling & Askari 2005), got {:.4g}; "
                                   "set time.allow_unstable = true to run anyway", stable_, dt_));
  }

  // The likely cause a fault message names: the step when it is above the stable estimate.
  std::string fault_cause() const {
    return dt_ > stable_ ? fmt::format("dt = {:.4g} s is above the stable step (estimate {:.4g} s)", dt_, stable_)
                         : fmt::format("a load too large for the grid (dt = {:.4g} s is within the stable "
                                       "estimate {:.4g} s)", dt_, stable_);
  }

  void check_options() const {
    const bool ckpt = opt_.checkpoint_interval >= 0;
    if ((ckpt || opt_.resume) && !integ_->can_checkpoint())
      throw InputError(cfg_.file, 0, "time.integrator",
                       fmt::format("'{}' cannot write or resume checkpoints (no bit-identical restart of its state); "
                                   "expected velocity_verlet, or a run without --checkpoint-interval / --resume",
                                   cfg_.time.integrator));
    if ((ckpt || opt_.resume) && opt_.out_dir.empty())
      throw InputError(cfg_.file, 0, ckpt ? "--checkpoint-interval" : "--resume",
                       "expected an output folder: checkpoints are files");
  }

  // Resume: the newest intact checkpoint, checked against this configuration.
  void load_checkpoint() {
    {
      std::ifstream sj(fs::path(opt_.out_dir) / "summary.json");
      nlohmann::json old;
      if (sj && (old = nlohmann::json::parse(sj, nullptr, false)).is_object() && old.value("status", "") == "completed")
        throw InputError(opt_.out_dir, 0, "--resume", "expected an unfinished run, but summary.json says it completed");
    }
    const auto& decomp = sys_->decomposition();
    const int ranks = decomp ? decomp->ranks : 1;
    check_rank_count(ranks);
    auto nc = ranks > 1 ? newest_checkpoint_part(opt_.out_dir, decomp->rank, ranks) : newest_checkpoint(opt_.out_dir);
    if (!nc)
      throw InputError(opt_.out_dir, 0, "--resume",
                       ranks > 1 ? fmt::format("expected a step whose {} files checkpoints/step_*.rank*-of-{}.ckpt all read back "
                                               "intact (written by --checkpoint-interval or at SIGINT/SIGTERM), found none", ranks, ranks)
                                 : "expected checkpoints/step_*.ckpt (written by --checkpoint-interval or at SIGINT/SIGTERM), found none");
    ck_path_ = nc->first;
    ck_ = std::move(nc->second);
    check_checkpoint();
  }

  // A checkpoint is resumed on the rank count it was written on: each rank's file holds its strip.
  void check_rank_count(int ranks) const {
    const std::vector<int> counts = checkpoint_rank_counts(opt_.out_dir);
    if (counts.empty() || std::find(counts.begin(), counts.end(), ranks) != counts.end()) return;
    const auto of = [](int n) { return fmt::format("{} {}", n, n == 1 ? "rank" : "ranks"); };
    const int p = counts.back();
    throw InputError(opt_.out_dir, 0, "--resume",
                     fmt::format("expected the rank count the checkpoints were written on: written on {}, this run has {} "
                                 "(each rank's file holds its own strip of the plate); resume with {}",
                                 of(p), of(ranks), p == 1 ? "pdlab run --resume (no mpirun)" : fmt::format("mpirun -np {}", p)));
  }

  // The checkpoint's format and configuration against this run's (every rank agrees: its own
  // file may differ only where the set of files was tampered with).
  void check_checkpoint() const {
    const auto& m = ck_->meta;
    if (comm::any(m.value("version", 0) != kCheckpointVersion))
      throw InputError(ck_path_, 0, "--resume",
                       fmt::format("expected a checkpoint of format version {}, got version {} (written by another "
                                   "pdlab); rerun from the start", kCheckpointVersion, m.value("version", 0)));
    const System& S = *sys_;
    const bool differs = m.value("points", size_t{0}) != S.n() || m.value("directed_bonds", size_t{0}) != S.bonds().size() ||
                         m.value("integrator", std::string()) != cfg_.time.integrator || m.value("dt", 0.0) != dt_;
    if (comm::any(differs))
      throw InputError(ck_path_, 0, "--resume",
                       fmt::format("expected a checkpoint of this configuration ({} points, {} bonds, {}, dt {}), got {} points, "
                                   "{} bonds, {}, dt {}", S.n(), S.bonds().size(), cfg_.time.integrator, dt_, m.value("points", 0),
                                   m.value("directed_bonds", 0), m.value("integrator", std::string("?")), m.value("dt", 0.0)));
  }

  // The output folder: created only now that the input is known to be good. Files of an earlier
  // run in the same folder would pass for this run's: every kind we write is removed (a resumed
  // run keeps its fields, history and checkpoints, cut back to the checkpoint by the observers).
  void prepare_folder() const {
    if (opt_.out_dir.empty()) return;
    if (!comm::root()) {  // rank 0 prepares the folder of an MPI run
      comm::barrier();
      return;
    }
    const fs::path dir(opt_.out_dir);
    fs::create_directories(dir);
    for (const char* stale : {"fields.h5", "fields.xmf", "history.csv", "summary.json", "last_good.h5", "last_good.xmf"})
      if (!ck_ || std::string(stale).find("fields") == std::string::npos) fs::remove(dir / stale);
    if (!ck_) {
      remove_checkpoints(opt_.out_dir);
      // What --resume reads: the configuration after --set overrides.
      std::ostringstream rc;
      rc << "# resolved configuration of " << cfg_.file << " (pdlab run --resume reads this file)\n" << to_toml(cfg_.raw) << "\n";
      write_file_atomic((dir / kResolvedConfig).string(), rc.str());
    }
    // The pictures plot_fields.py draws: <field>_t<time>us.png and crack_history.png.
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string f = e.path().filename().string();
      bool ours = f == "crack_history.png";
      for (const auto& name : field_names()) ours |= f.starts_with(name + "_t") && f.ends_with("us.png");
      if (ours) fs::remove(e.path());
    }
    comm::barrier();
  }

  // The state at t0 (or the checkpoint's), and the integrator started on it.
  void start_state() {
    System& S = *sys_;
    const double t0 = 0.0;
    if (!ck_) {
      S.apply_initial_velocity(t0, S.v());
      integ_->init(S, t0, dt_);
      return;
    }
    // The saved state, broken bonds and counters; the integrator started on them in between.
    const auto& m = ck_->meta;
    SavedSystem saved{ck_->get<double>("state"), ck_->get<uint8_t>("broken"), m.at("rhs_evaluations").get<long>(),
                      m.at("broken_directed").get<size_t>(), opt_of(m.at("initiation_time"))};
    if (saved.y.size() != S.state().y().size() || saved.broken.size() != S.bonds().size())
      throw std::runtime_error(fmt::format("{}: arrays of the wrong size", ck_path_));
    S.restore(saved, [&] {
      integ_->init(S, t0, dt_);
      integ_->restore_state(m.at("integrator_state"), ck_->get<double>("integrator"));
    });
    RunContext& c = *ctx_;
    c.stop_index = m.at("stop_index").get<size_t>();
    c.wall_before = m.value("wall_time_s", 0.0);
    c.model_before = m.value("model_time_s", 0.0);
    if (c.stop_index > c.stops.size()) throw std::runtime_error(fmt::format("{}: stop index out of range", ck_path_));
    restore_observers(c, *ck_);
  }

  void step_through_stops() {
    RunContext& c = *ctx_;
    bool energy_field = false;
    for (const auto& f : cfg_.output.fields) energy_field |= find_field(f) && find_field(f)->strain_energy;
    energy_field &= !cfg_.output.snapshots.empty();
    for (; c.stop_index < c.stops.size(); ++c.stop_index) {
      const Stop& s = c.stops[c.stop_index];
      if (s.history || (s.snapshot && energy_field)) sys_->want_strain_energy_at(s.t);
      integ_->advance_to(s.t);
      for (Observer* o : c.observers) o->sample(c, s);
    }
  }

  std::string interrupt_message(int signal) const {
    const std::string by = signal == 0 ? "on request" : signal == SIGTERM ? "by signal SIGTERM" : "by signal SIGINT";
    return fmt::format("stopped {} at t = {:.6g} s, step {}", by, integ_->time(), integ_->steps());
  }

  nlohmann::json summary(const RunEnd& end) const {
    using nlohmann::json;
    const System& S = *sys_;
    const RunContext& c = *ctx_;
    json s;
    s["status"] = end.status;
    if (!end.message.empty()) s["message"] = end.message;
    s["experiment"] = cfg_.experiment.name;
    s["title"] = cfg_.experiment.title;
    s["source_file"] = c.source_file;
    if (ck_) s["resumed_from"] = ck_path_;
    s["points"] = S.total_points();
    s["ranks"] = comm::size();
    s["points_per_rank"] = json::array();
    const auto& decomp = S.decomposition();
    for (int r = 0; r < comm::size(); ++r) s["points_per_rank"].push_back(decomp ? decomp->owned_by(r) : S.n());
    if (const auto& L = S.disc().lattice(); L && L->full) {
      s["grid"] = {{"nx", L->nx}, {"ny", L->ny}, {"dx", L->dx}, {"covers", {L->length(), L->width()}}};
    } else if (L) {  // a body on part of its lattice (shapes.hpp)
      const Points& G = S.grid();
      s["grid"] = {{"lattice", {L->nx, L->ny}}, {"origin", {L->x0, L->y0}}, {"dx", L->dx},
                   {"covers", {L->length(), L->width()}}, {"area", body_area(G)}, {"pieces", count_pieces(G)}};
    } else {  // points on no lattice (a mesh, a point file): their spacing and the area they cover
      s["grid"] = points_grid(S.grid());
      const Box& b = cfg_.geometry.bounds;  // the box the points' squares span (config.hpp)
      s["grid"]["bounds"] = {{b.x0, b.y0}, {b.x1, b.y1}};
      s["grid"]["file"] = cfg_.geometry.file;
    }
    s["horizon"] = S.horizon();
    const size_t directed = S.total_directed_bonds();
    s["directed_bonds"] = directed;
    s["bonds"] = (directed - S.total_precrack_bonds()) / 2;
    s["steps"] = integ_->steps();
    s["dt"] = dt_;
    s["end_time"] = integ_->time();
    s["stable_dt"] = stable_;
    s["rhs"] = cfg_.model.rhs;
    s["integrator"] = cfg_.time.integrator;
    s["integrator_stats"] = integ_->stats();
    s["threads"] = omp_get_max_threads();
    s["setup_time_s"] = setup_s_;
    s["wall_time_s"] = c.wall_before + run_s_;
    const Counters& k = S.counters();
    s["model_time_s"] = c.model_before + k.model_seconds;
    s["rhs_evaluations"] = k.rhs_evaluations;
    s["bond_updates_per_s"] =
        run_s_ > 0 ? static_cast<double>(k.rhs_evaluations) * static_cast<double>(directed) / run_s_ : 0.0;
    if (decomp) s["mpi"] = decomposition_summary();
    for (const Observer* o : c.observers) o->summarize(c, s);
    s["assumptions"] = cfg_.experiment.assumptions;
    return s;
  }

  // summary.json's grid of a point set on no lattice: lattice null; the spacing h of its points
  // (point_spacing: mean sqrt(area / n), min, max) [m]; the area they cover (volumes / thickness) [m^2].
  static nlohmann::json points_grid(const Points& G) {
    const PointSpacing h = point_spacing(G);
    return {{"lattice", nullptr}, {"spacing", {{"mean", h.mean}, {"min", h.min}, {"max", h.max}}}, {"area", body_area(G)}};
  }

  // A decomposed run's halo: bytes received per exchange (all ranks), and the wall time spent in
  // the exchange and in the model (slowest rank).
  nlohmann::json decomposition_summary() const {
    const System& S = *sys_;
    const Decomposition& d = *S.decomposition();
    const Counters& k = S.counters();
    nlohmann::json how = d.ranges() ? nlohmann::json{{"decomposition", "ranges of a Hilbert curve"}, {"halo_radius", d.radius}}
                                    : nlohmann::json{{"decomposition", "strips of grid rows (y)"}, {"halo_rows", d.halo_rows}};
    how.update({{"halo_bytes_per_exchange", comm::sum(static_cast<uint64_t>(d.halo_bytes()))},
            {"exchanges", k.rhs_evaluations}, {"halo_time_s_max", comm::max(k.halo_seconds)},
            {"model_time_s_max", comm::max(k.model_seconds)}, {"wall_time_s_max", comm::max(run_s_)}});
    return how;
  }

  const ExperimentConfig& cfg_;
  const RunOptions& opt_;
  std::unique_ptr<System> sys_;
  std::unique_ptr<Integrator> integ_;
  std::vector<std::unique_ptr<Observer>> observers_;
  std::unique_ptr<RunContext> ctx_;
  std::optional<Checkpoint> ck_;
  std::string ck_path_;
  double dt_ = 0, stable_ = 0, setup_s_ = 0, run_s_ = 0;
  RunResult result_;
};

}  // namespace

RunResult run_experiment(const ExperimentConfig& cfg, const RunOptions& opt) {
  Run run(cfg, opt);
  return run.execute();
}

}  // namespace pdlab
