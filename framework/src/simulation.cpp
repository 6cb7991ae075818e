// The run driver (simulation.hpp): builds the System, steps it with the chosen integrator to each
// stop time (history samples, snapshots, end), and writes summary.json, history.csv, fields.h5/.xmf.
#include "pdlab/simulation.hpp"

#include <csignal>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>

#include <fmt/core.h>
#include <omp.h>

#include "pdlab/checkpoint.hpp"
#include "pdlab/error.hpp"
#include "pdlab/finite.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/output.hpp"
#include "pdlab/system.hpp"

namespace fs = std::filesystem;

namespace pdlab {
namespace {

using Clock = std::chrono::steady_clock;

// SIGINT/SIGTERM set this; the step loop sees it after the step in progress and stops cleanly.
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

struct Interrupted {
  int signal;
};

// Installs the handlers for the duration of a run and puts the old ones back.
struct SignalGuard {
  struct sigaction old_int {}, old_term {};
  SignalGuard() {
    g_stop_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
  }
  ~SignalGuard() {
    sigaction(SIGINT, &old_int, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
  }
};

struct Probe {
  ProbeSpec spec;
  size_t index = 0;
  std::optional<double> arrival;
};

struct CrackTrack {
  std::array<double, 2> mouth{};
  double length0 = 0;
  std::optional<std::array<double, 2>> tip;
  double length = 0;
  double max_speed = 0;
  std::deque<std::pair<double, double>> samples;  // (t, length) within the speed window
};

// Furthest point (from each crack's `from` end) of the damaged region, damage >= level,
// connected through the grid's 8-neighbourhood to points next to that pre-crack.
void track_cracks(const System& S, const std::vector<double>& D, double level, std::vector<CrackTrack>& tracks,
                  double t, double window) {
  const Points& P = S.points;
  const auto& cracks = S.config().cracks;
  std::vector<int> visited(P.n, -1);
  std::vector<size_t> stack;
  for (size_t c = 0; c < cracks.size(); ++c) {
    CrackTrack& tr = tracks[c];
    stack.clear();
    const auto& cs = cracks[c];
    // Seeds: points next to this crack's segment.
    for (size_t i = 0; i < P.n; ++i) {
      if (!S.crack_seed[i] || D[i] < level || visited[i] == static_cast<int>(c)) continue;
      const double vx = cs.to[0] - cs.from[0], vy = cs.to[1] - cs.from[1];
      const double l2 = vx * vx + vy * vy;
      const double tt = std::clamp(((P.x[i] - cs.from[0]) * vx + (P.y[i] - cs.from[1]) * vy) / l2, 0.0, 1.0);
      if (std::hypot(cs.from[0] + tt * vx - P.x[i], cs.from[1] + tt * vy - P.y[i]) > P.dx) continue;
      visited[i] = static_cast<int>(c);
      stack.push_back(i);
    }
    double best = -1;
    size_t best_i = 0;
    while (!stack.empty()) {
      const size_t i = stack.back();
      stack.pop_back();
      const double dist = std::hypot(P.x[i] - tr.mouth[0], P.y[i] - tr.mouth[1]);
      if (dist > best) best = dist, best_i = i;
      const int ii = static_cast<int>(i % P.nx), jj = static_cast<int>(i / P.nx);
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = ii + di, b = jj + dj;
          if (a < 0 || b < 0 || a >= P.nx || b >= P.ny) continue;
          const size_t k = P.index(a, b);
          if (visited[k] == static_cast<int>(c) || D[k] < level) continue;
          visited[k] = static_cast<int>(c);
          stack.push_back(k);
        }
    }
    if (best >= 0) {
      tr.tip = std::array<double, 2>{P.x[best_i], P.y[best_i]};
      tr.length = std::max(tr.length, best);
    }
    tr.samples.emplace_back(t, tr.length);
    while (tr.samples.size() > 2 && t - tr.samples[1].first >= window) tr.samples.pop_front();
    if (t - tr.samples.front().first >= window * (1 - 1e-9)) {
      const double sp = (tr.length - tr.samples.front().second) / (t - tr.samples.front().first);
      tr.max_speed = std::max(tr.max_speed, sp);
    }
  }
}

double current_speed(const CrackTrack& tr) {
  if (tr.samples.size() < 2) return 0.0;
  const auto& a = tr.samples.front();
  const auto& b = tr.samples.back();
  return b.first > a.first ? (b.second - a.second) / (b.first - a.first) : 0.0;
}

nlohmann::json json_or_null(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }
std::optional<double> opt_of(const nlohmann::json& j) { return j.is_null() ? std::nullopt : std::optional<double>(j.get<double>()); }

nlohmann::json track_to_json(const CrackTrack& tr) {
  nlohmann::json smp = nlohmann::json::array();
  for (const auto& [t, l] : tr.samples) smp.push_back({t, l});
  return {{"tip", tr.tip ? nlohmann::json({(*tr.tip)[0], (*tr.tip)[1]}) : nlohmann::json(nullptr)},
          {"length", tr.length}, {"max_speed", tr.max_speed}, {"samples", smp}};
}
void track_from_json(const nlohmann::json& j, CrackTrack& tr) {
  if (j.at("tip").is_null()) tr.tip.reset();
  else tr.tip = std::array<double, 2>{j["tip"][0].get<double>(), j["tip"][1].get<double>()};
  tr.length = j.at("length").get<double>();
  tr.max_speed = j.at("max_speed").get<double>();
  tr.samples.clear();
  for (const auto& p : j.at("samples")) tr.samples.emplace_back(p[0].get<double>(), p[1].get<double>());
}

}  // namespace

RunResult run_experiment(const ExperimentConfig& cfg, const RunOptions& opt) {
  RunResult result;
  SignalGuard signals;
  const auto t_setup0 = Clock::now();
  System S(cfg);  // throws InputError before anything is written
  const double stable = S.stable_dt();
  double dt = cfg.time.dt ? *cfg.time.dt : *cfg.time.safety * stable;
  if (cfg.time.dt && dt > stable && !cfg.time.allow_unstable)
    throw InputError(cfg.file, cfg.time.dt_line, "time.dt",
                     fmt::format("expected dt at most the stable estimate {:.4g} s (Silling & Askari 2005), got {:.4g}; "
                                 "set time.allow_unstable = true to run anyway", stable, dt));
  // The likely cause a fault message names: the step when it is above the stable estimate.
  const std::string cause = dt > stable ? fmt::format("dt = {:.4g} s is above the stable step (estimate {:.4g} s)", dt, stable)
                                        : fmt::format("a load too large for the grid (dt = {:.4g} s is within the stable "
                                                      "estimate {:.4g} s)", dt, stable);
  const auto* integ_info = Registry<Integrator>::instance().find(cfg.time.integrator);
  std::unique_ptr<Integrator> integ = integ_info->make(cfg.time.params);
  const bool ckpt_on = opt.checkpoint_interval >= 0;
  if ((ckpt_on || opt.resume) && !integ->can_checkpoint())
    throw InputError(cfg.file, 0, "time.integrator",
                     fmt::format("'{}' cannot write or resume checkpoints (no bit-identical restart of its state); "
                                 "expected velocity_verlet, or a run without --checkpoint-interval / --resume",
                                 cfg.time.integrator));
  // --- resume: the newest intact checkpoint, checked against this configuration ---
  std::optional<Checkpoint> ck;
  std::string ck_path;
  if (opt.resume) {
    {
      std::ifstream sj(fs::path(opt.out_dir) / "summary.json");
      nlohmann::json old;
      if (sj && (old = nlohmann::json::parse(sj, nullptr, false)).is_object() && old.value("status", "") == "completed")
        throw InputError(opt.out_dir, 0, "--resume", "expected an unfinished run, but summary.json says it completed");
    }
    auto nc = newest_checkpoint(opt.out_dir);
    if (!nc)
      throw InputError(opt.out_dir, 0, "--resume",
                       "expected checkpoints/step_*.ckpt (written by --checkpoint-interval or at SIGINT/SIGTERM), found none");
    ck_path = nc->first;
    ck = std::move(nc->second);
    const auto& m = ck->meta;
    if (m.value("points", size_t{0}) != S.n() || m.value("directed_bonds", size_t{0}) != S.bonds.size() ||
        m.value("integrator", std::string()) != cfg.time.integrator || m.value("dt", 0.0) != dt)
      throw InputError(ck_path, 0, "--resume",
                       fmt::format("expected a checkpoint of this configuration ({} points, {} bonds, {}, dt {}), got {} points, "
                                   "{} bonds, {}, dt {}", S.n(), S.bonds.size(), cfg.time.integrator, dt, m.value("points", 0),
                                   m.value("directed_bonds", 0), m.value("integrator", std::string("?")), m.value("dt", 0.0)));
  }

  // Probes at the nearest point (ties: lowest index).
  std::vector<Probe> probes;
  for (const auto& ps : cfg.probes) {
    Probe p{ps, 0, std::nullopt};
    double best = 1e300;
    for (size_t i = 0; i < S.n(); ++i) {
      const double d = std::hypot(S.points.x[i] - ps.point[0], S.points.y[i] - ps.point[1]);
      if (d < best) best = d, p.index = i;
    }
    probes.push_back(p);
  }
  std::vector<CrackTrack> tracks(cfg.cracks.size());
  for (size_t c = 0; c < cfg.cracks.size(); ++c) {
    tracks[c].mouth = cfg.cracks[c].from;
    tracks[c].length0 = std::hypot(cfg.cracks[c].to[0] - cfg.cracks[c].from[0], cfg.cracks[c].to[1] - cfg.cracks[c].from[1]);
  }

  // --- output folder: created only now that the input is known to be good ---
  fs::create_directories(opt.out_dir);
  // Files of an earlier run in the same folder would pass for this run's: remove every kind we write.
  // A resumed run keeps its fields, history and checkpoints (cut back to the checkpoint below).
  for (const char* stale : {"fields.h5", "fields.xmf", "history.csv", "summary.json", "last_good.h5", "last_good.xmf"})
    if (!ck || std::string(stale).find("fields") == std::string::npos) fs::remove(fs::path(opt.out_dir) / stale);
  if (!ck) {
    remove_checkpoints(opt.out_dir);
    // What --resume reads: the configuration after --set overrides.
    std::ostringstream rc;
    rc << "# resolved configuration of " << cfg.file << " (pdlab run --resume reads this file)\n" << cfg.raw << "\n";
    write_file_atomic((fs::path(opt.out_dir) / kResolvedConfig).string(), rc.str());
  }
  for (const auto& e : fs::directory_iterator(opt.out_dir)) {
    const std::string f = e.path().filename().string();
    if (e.path().extension() == ".png" &&
        (f.starts_with("damage_t") || f.starts_with("strain_energy_density_t") || f == "crack_history.png"))
      fs::remove(e.path());
  }
  std::optional<FieldWriter> fields;
  std::vector<double> snap_times;  // snapshots written so far (checkpoints record them)
  if (!cfg.output.snapshots.empty() && !cfg.output.fields.empty()) {
    if (ck) {
      FieldWriter::Reopen ro;
      ro.times = ck->meta.at("snapshot_times").get<std::vector<double>>();
      for (const auto& f : cfg.output.fields) ro.fields.push_back({f, f == "displacement" || f == "velocity" ? 2 : 1});
      fields.emplace(opt.out_dir, S.points, "fields", ro);
      snap_times = ro.times;
    } else {
      fields.emplace(opt.out_dir, S.points);
    }
  }
  // history.csv: each row is flushed and checked, so the file is valid up to its last row at every
  // instant and a write error (full disk) stops the run instead of truncating the file silently.
  const std::string hist_path = (fs::path(opt.out_dir) / "history.csv").string();
  std::ofstream hist(hist_path, std::ios::trunc);
  std::string hist_text;  // everything written so far (checkpoints record it)
  auto hist_write = [&](const std::string& text) {
    hist << text;
    hist.flush();
    if (!hist) throw std::runtime_error(fmt::format("cannot write {}: {}", hist_path, std::strerror(errno)));
    hist_text += text;
  };
  if (ck) {
    hist_write(ck->meta.at("history").get<std::string>());
  } else {
    std::string h = "time,kinetic_energy,strain_energy,external_work,broken_bonds,crack_tip_x,crack_tip_y,crack_length,crack_speed";
    for (const auto& p : probes) h += ",probe_" + p.spec.name + "_speed";
    hist_write(h + "\n");
  }

  const double t0 = 0.0;
  if (ck) {
    // The saved state and broken bonds, before the integrator's first evaluation (which builds
    // the right-hand side's cached bond arrays from them).
    const auto st = ck->get<double>("state");
    const auto br = ck->get<uint8_t>("broken");
    if (st.size() != S.state.size() || br.size() != S.bonds.size())
      throw std::runtime_error(fmt::format("{}: arrays of the wrong size", ck_path));
    S.state = st;
    for (size_t k = 0; k < br.size(); ++k)
      if (br[k]) S.bonds.broken[k] = 1, S.bonds.kf[k] = 0.0;
  } else {
    S.apply_initial_velocity(t0, S.v());
  }
  integ->init(S, t0, dt);
  if (ck) {
    integ->restore_state(ck->meta.at("integrator_state"), ck->get<double>("integrator"));
    S.rhs_evaluations = ck->meta.at("rhs_evaluations").get<long>();
    S.broken_directed = ck->meta.at("broken_directed").get<size_t>();
    S.initiation_time = opt_of(ck->meta.at("initiation_time"));
    S.invalidate_damage();
  }
  const double setup_s = std::chrono::duration<double>(Clock::now() - t_setup0).count();
  S.model_seconds = 0;  // the stepping's share only (init's first evaluation is set-up)

  // --- per-step observers: probes, work of loads (trapezoid), non-finite state ---
  double work = 0, last_power = S.load_power(t0, S.v()), last_t = t0;
  const bool tty = isatty(STDERR_FILENO);
  auto last_report = Clock::now();
  const auto t_run0 = Clock::now();
  const long n2 = static_cast<long>(4 * S.n());
  const double end = cfg.time.end;
  std::function<void()> save_checkpoint;  // defined below, once every observer exists
  auto last_ckpt = Clock::now();
  S.after_step = [&](long step, double t, const double*, const double* v) {
    const double p = S.load_power(t, v);
    work += 0.5 * (p + last_power) * (t - last_t);
    last_power = p, last_t = t;
    for (auto& pr : probes)
      if (!pr.arrival && std::hypot(v[2 * pr.index], v[2 * pr.index + 1]) > pr.spec.threshold) pr.arrival = t;
    // The step may have checked its new state on the way (System::verlet_step); else scan it.
    uint32_t bad = 0;
    const System::StateCheck check = S.take_state_check();
    if (check == System::StateCheck::unchecked) {
      const double* y = S.state.data();
#pragma omp parallel for schedule(static) reduction(| : bad)
      for (long k = 0; k < n2; ++k) bad |= nonfinite_bit(y[k]);
    } else {
      bad = check == System::StateCheck::nonfinite;
    }
    if (bad)
      throw UnstableError(fmt::format("the state became non-finite (NaN or Inf) at step {}, t = {:.6g} s; likely cause: {}",
                                      step, t, cause), step, t);
    // Only a state that passed the fault check is checkpointed or interrupted at.
    if (g_stop_signal) throw Interrupted{static_cast<int>(g_stop_signal)};
    if (ckpt_on && std::chrono::duration<double>(Clock::now() - last_ckpt).count() >= opt.checkpoint_interval) {
      save_checkpoint();
      last_ckpt = Clock::now();
    }
    if (!opt.quiet && (step & 63) == 0) {
      const auto now = Clock::now();
      const double since = std::chrono::duration<double>(now - last_report).count();
      if ((tty && since > 0.2) || since > 5.0) {
        last_report = now;
        const double el = std::chrono::duration<double>(now - t_run0).count();
        const double frac = t / end;
        const double eta = frac > 0 ? el * (1 - frac) / frac : 0;
        if (tty) {
          const int w = 30, fill = static_cast<int>(frac * w);
          fmt::print(stderr, "\r[{}{}] {:5.1f}%  t = {:8.3f} us  {:7.0f} steps/s  ETA {:5.1f} s ", std::string(fill, '#'),
                     std::string(w - fill, '.'), 100 * frac, t * 1e6, step / std::max(el, 1e-9), eta);
        } else {
          fmt::print(stderr, "pdlab: {:5.1f}%  t = {:.3f} us  {:.0f} steps/s  ETA {:.1f} s\n", 100 * frac, t * 1e6,
                     step / std::max(el, 1e-9), eta);
        }
      }
    }
  };

  // --- stop times: history samples, snapshots, end ---
  std::vector<double> stops;
  const double hi = cfg.output.history_interval;
  for (long k = 1; k * hi < end * (1 - 1e-12); ++k) stops.push_back(k * hi);
  for (double t : cfg.output.snapshots) stops.push_back(t);
  stops.push_back(end);
  std::sort(stops.begin(), stops.end());
  std::vector<double> uniq;
  for (double t : stops)
    if (uniq.empty() || t - uniq.back() > 1e-9 * dt) uniq.push_back(t);

  std::vector<double> W;
  // The last state that passed the fault checks (at a history sample), for last_good.h5.
  std::vector<double> good_state = S.state;
  double good_t = t0;
  long good_step = 0;
  double e_floor_ref = S.kinetic_energy() + S.strain_energy();
  size_t snap_next = 0;
  size_t stop_i = 0;  // the stop being integrated to (its sample not yet taken)
  std::string status = "completed", message;
  double wall_before = 0, model_before = 0;  // wall time (and model time) of the runs before a resume
  if (ck) {
    const auto& m = ck->meta;
    work = m.at("work").get<double>(), last_power = m.at("last_power").get<double>(), last_t = m.at("last_t").get<double>();
    e_floor_ref = m.at("e_floor_ref").get<double>();
    good_state = ck->get<double>("good_state");
    good_t = m.at("good_t").get<double>(), good_step = m.at("good_step").get<long>();
    snap_next = m.at("snap_next").get<size_t>(), stop_i = m.at("stop_index").get<size_t>();
    wall_before = m.value("wall_time_s", 0.0);
    model_before = m.value("model_time_s", 0.0);
    for (size_t i = 0; i < probes.size(); ++i) probes[i].arrival = opt_of(m.at("probe_arrivals").at(i));
    for (size_t c = 0; c < tracks.size(); ++c) track_from_json(m.at("tracks").at(c), tracks[c]);
    if (stop_i >= uniq.size() || snap_next > cfg.output.snapshots.size())
      throw std::runtime_error(fmt::format("{}: stop index out of range", ck_path));
  }
  std::string last_ckpt_path;
  save_checkpoint = [&]() {
    Checkpoint c;
    auto& m = c.meta;
    m["version"] = 1;
    m["source_file"] = ck ? ck->meta.value("source_file", cfg.file) : cfg.file;
    m["points"] = S.n(), m["directed_bonds"] = S.bonds.size(), m["integrator"] = cfg.time.integrator, m["dt"] = dt;
    m["step"] = integ->steps(), m["time"] = integ->time();
    nlohmann::json is;
    std::vector<double> ia;
    integ->save_state(is, ia);
    m["integrator_state"] = is;
    c.put("integrator", ia);
    c.put("state", S.state);
    c.put("broken", S.bonds.broken);
    c.put("good_state", good_state);
    m["rhs_evaluations"] = S.rhs_evaluations, m["broken_directed"] = S.broken_directed;
    m["initiation_time"] = json_or_null(S.initiation_time);
    m["work"] = work, m["last_power"] = last_power, m["last_t"] = last_t, m["e_floor_ref"] = e_floor_ref;
    m["good_t"] = good_t, m["good_step"] = good_step, m["snap_next"] = snap_next, m["stop_index"] = stop_i;
    m["snapshot_times"] = snap_times;
    m["history"] = hist_text;
    m["wall_time_s"] = wall_before + std::chrono::duration<double>(Clock::now() - t_run0).count();
    m["model_time_s"] = model_before + S.model_seconds;
    nlohmann::json pa = nlohmann::json::array(), tj = nlohmann::json::array();
    for (const auto& p : probes) pa.push_back(json_or_null(p.arrival));
    for (const auto& tr : tracks) tj.push_back(track_to_json(tr));
    m["probe_arrivals"] = pa, m["tracks"] = tj;
    last_ckpt_path = write_checkpoint(opt.out_dir, integ->steps(), c);
  };
  auto sample = [&](double t, bool is_hist, bool is_snap) {
    if (is_hist) {
      if (!tracks.empty()) track_cracks(S, S.damage(), cfg.output.tip_damage, tracks, t, cfg.output.speed_window);
      const double K = S.kinetic_energy(), U = S.strain_energy();
      const double bound = cfg.time.energy_bound * std::max({work, e_floor_ref, 1e-30});
      if (K + U > bound)
        throw UnstableError(fmt::format("total energy {:.4g} J exceeds {} x the work done by loads ({:.4g} J) at step {}, "
                                        "t = {:.6g} s; likely cause: {}",
                                        K + U, cfg.time.energy_bound, work, integ->steps(), t, cause), integ->steps(), t);
      good_state = S.state;
      good_t = t;
      good_step = integ->steps();
      const CrackTrack* main = nullptr;
      for (const auto& tr : tracks)
        if (!main || tr.length > main->length) main = &tr;
      std::string row = fmt::format("{:.9e},{:.9e},{:.9e},{:.9e},{}", t, K, U, work, S.broken_directed / 2);
      if (main && main->tip)
        row += fmt::format(",{:.6e},{:.6e},{:.6e},{:.6e}", (*main->tip)[0], (*main->tip)[1], main->length, current_speed(*main));
      else
        row += ",,,,";
      for (const auto& p : probes)
        row += fmt::format(",{:.6e}", std::hypot(S.v()[2 * p.index], S.v()[2 * p.index + 1]));
      hist_write(row + "\n");
    }
    if (is_snap && fields) {
      std::vector<FieldData> out;
      for (const auto& f : cfg.output.fields) {
        if (f == "damage") {
          out.push_back({f, 1, S.damage().data()});
        } else if (f == "strain_energy_density") {
          S.strain_energy_density(W);
          out.push_back({f, 1, W.data()});
        } else if (f == "displacement") {
          out.push_back({f, 2, S.u()});
        } else if (f == "velocity") {
          out.push_back({f, 2, S.v()});
        }
      }
      try {
        fields->write_snapshot(t, out);
      } catch (const std::exception& e) {
        throw std::runtime_error(fmt::format("cannot write snapshot {} (t = {:.6g} s): {}", snap_times.size(), t, e.what()));
      }
      snap_times.push_back(t);
    }
  };

  try {
    if (!ck && !cfg.output.snapshots.empty() && cfg.output.snapshots.front() <= 0) {
      sample(0.0, false, true);
      ++snap_next;
    }
    const bool energy_field = fields && std::find(cfg.output.fields.begin(), cfg.output.fields.end(),
                                                  "strain_energy_density") != cfg.output.fields.end();
    for (; stop_i < uniq.size(); ++stop_i) {
      const double t = uniq[stop_i];
      const bool is_snap = snap_next < cfg.output.snapshots.size() &&
                           std::abs(cfg.output.snapshots[snap_next] - t) <= 1e-9 * dt;
      const bool is_hist = std::abs(std::remainder(t, hi)) <= 1e-9 * dt || t == end;
      if (is_hist || (is_snap && energy_field)) S.want_strain_energy_at(t);
      integ->advance_to(t);
      if (is_snap) ++snap_next;
      while (snap_next < cfg.output.snapshots.size() && std::abs(cfg.output.snapshots[snap_next] - t) <= 1e-9 * dt) ++snap_next;
      sample(t, is_hist, is_snap);
    }
  } catch (const UnstableError& e) {
    status = "unstable";
    message = e.what();
    result.exit_code = kExitUnstable;
    // The last good state, for inspection; the files already written hold good data only.
    try {
      FieldWriter lg(opt.out_dir, S.points, "last_good");
      lg.write_snapshot(good_t, {{"displacement", 2, good_state.data()},
                                 {"velocity", 2, good_state.data() + 2 * S.n()},
                                 {"damage", 1, S.damage().data()}});
      message += fmt::format(" (last good state: t = {:.6g} s, step {}, in last_good.h5)", good_t, good_step);
    } catch (const std::exception& w) {
      message += fmt::format(" (last_good.h5 could not be written: {})", w.what());
    }
  } catch (const Interrupted& i) {
    status = "interrupted";
    message = fmt::format("stopped by signal {} at t = {:.6g} s, step {}", i.signal == SIGINT ? "SIGINT" : "SIGTERM",
                          integ->time(), integ->steps());
    result.exit_code = kExitInterrupted;
    if (integ->can_checkpoint()) {
      try {
        save_checkpoint();
        message += fmt::format("; final checkpoint {}, continue with: pdlab run --resume {}", last_ckpt_path, opt.out_dir);
      } catch (const std::exception& e) {
        message += fmt::format("; the final checkpoint could not be written: {}", e.what());
      }
    } else {
      message += fmt::format("; {} cannot checkpoint, so the run cannot be resumed", cfg.time.integrator);
    }
  } catch (const std::exception& e) {
    status = "failed";
    message = e.what();
    result.exit_code = kExitFailure;
  }
  if (!tty || opt.quiet) {
  } else {
    fmt::print(stderr, "\n");
  }
  const double run_s = std::chrono::duration<double>(Clock::now() - t_run0).count();
  if (fields) fields->close();
  hist.close();
  if (status == "completed" && hist.fail()) {
    status = "failed", message = fmt::format("cannot write {}: {}", hist_path, std::strerror(errno));
    result.exit_code = kExitFailure;
  }

  // --- summary.json ---
  using nlohmann::json;
  json s;
  s["status"] = status;
  if (!message.empty()) s["message"] = message;
  s["experiment"] = cfg.experiment.name;
  s["title"] = cfg.experiment.title;
  s["source_file"] = ck ? ck->meta.value("source_file", cfg.file) : cfg.file;
  if (ck) s["resumed_from"] = ck_path;
  s["points"] = S.n();
  s["grid"] = {{"nx", S.points.nx}, {"ny", S.points.ny}, {"dx", S.points.dx},
               {"covers", {S.points.nx * S.points.dx, S.points.ny * S.points.dx}}};
  s["horizon"] = S.horizon;
  s["directed_bonds"] = S.bonds.size();
  s["bonds"] = (S.bonds.size() - S.precrack_bonds) / 2;
  s["steps"] = integ->steps();
  s["dt"] = dt;
  s["end_time"] = integ->time();
  s["stable_dt"] = stable;
  s["integrator"] = cfg.time.integrator;
  s["integrator_stats"] = integ->stats();
  s["threads"] = omp_get_max_threads();
  s["setup_time_s"] = setup_s;
  s["wall_time_s"] = wall_before + run_s;
  s["model_time_s"] = model_before + S.model_seconds;
  s["rhs_evaluations"] = S.rhs_evaluations;
  s["bond_updates_per_s"] = run_s > 0 ? static_cast<double>(S.rhs_evaluations) * static_cast<double>(S.bonds.size()) / run_s : 0.0;
  json pj = json::object();
  for (const auto& p : probes)
    pj[p.spec.name] = {{"arrival_time", json_or_null(p.arrival)}, {"point", {S.points.x[p.index], S.points.y[p.index]}},
                       {"threshold", p.spec.threshold}};
  s["probes"] = pj;
  const CrackTrack* main = nullptr;
  for (const auto& tr : tracks)
    if (!main || tr.length > main->length) main = &tr;
  json cj;
  cj["initiation_time"] = json_or_null(S.initiation_time);
  cj["tip"] = main && main->tip ? json({(*main->tip)[0], (*main->tip)[1]}) : json(nullptr);
  cj["length"] = main && main->tip ? json(main->length) : json(nullptr);
  cj["max_speed"] = main ? json(main->max_speed) : json(nullptr);
  json per = json::array();
  for (const auto& tr : tracks)
    per.push_back({{"tip", tr.tip ? json({(*tr.tip)[0], (*tr.tip)[1]}) : json(nullptr)},
                   {"length", tr.tip ? json(tr.length) : json(nullptr)}, {"max_speed", tr.max_speed}});
  cj["cracks"] = per;
  s["crack"] = cj;
  s["broken_bonds"] = S.broken_directed / 2;
  s["energy"] = {{"kinetic", S.kinetic_energy()}, {"strain", S.strain_energy()}, {"external_work", work}};
  s["assumptions"] = cfg.experiment.assumptions;
  write_file_atomic((fs::path(opt.out_dir) / "summary.json").string(), s.dump(2) + "\n");
  result.summary = s;
  return result;
}

}  // namespace pdlab
