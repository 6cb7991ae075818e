// Arrival probes: the time a point's speed first exceeds its threshold (the wave's arrival), and
// beside it the continuum travel time of the model's own dilatational wave along the probe's
// path: the straight line from the loaded point nearest the probe to the probe's point,
// t_c = int ds / c_P(x(s)), c_P = RightHandSide::wave_speed(E, rho) of the material there
// (trapezoid rule, 4000 intervals). Validation compares the two.
#include <cmath>
#include <limits>

#include "observers.hpp"
#include "pdlab/comm.hpp"
#include "pdlab/material.hpp"

namespace pdlab {
namespace {

struct Probe {
  ProbeSpec spec;
  size_t index = 0;  // of the whole plate's points (System::grid)
  std::optional<size_t> local;  // its index among this rank's points, where this rank owns it
  double speed = 0;  // at the last history sample
  std::optional<double> arrival;
  std::optional<double> travel_time, path_length;  // continuum, from the nearest loaded point
  std::array<double, 2> source{};
};

// int ds / c along the segment a -> b.
double travel_time(const System& S, const std::array<double, 2>& a, const std::array<double, 2>& b) {
  const int n = 4000;
  const double L = std::hypot(b[0] - a[0], b[1] - a[1]);
  double sum = 0;
  for (int k = 0; k <= n; ++k) {
    const double f = static_cast<double>(k) / n;
    const MaterialProps m = S.material->at(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]));
    const double w = (k == 0 || k == n) ? 0.5 : 1.0;
    sum += w / S.rhs_model->wave_speed(m.E, m.rho);
  }
  return sum * L / n;
}

class ProbeObserver final : public Observer {
public:
  std::string name() const override { return "probes"; }

  // Over MPI ranks every rank finds the probe's point on the whole plate; its owner watches it.
  void start(RunContext& c) override {
    const System& S = c.sys;
    const Points& G = S.grid();
    const auto& loaded = S.grid_loaded_points();
    probes_.clear();
    for (const auto& ps : c.cfg.probes) {  // the nearest point (ties: lowest index)
      Probe p{ps, 0, std::nullopt, 0.0, std::nullopt, std::nullopt, std::nullopt, {}};
      double best = 1e300;
      for (size_t i = 0; i < G.n; ++i) {
        const double d = std::hypot(G.x[i] - ps.point[0], G.y[i] - ps.point[1]);
        if (d < best) best = d, p.index = i;
      }
      p.local = p.index;
      if (S.decomp) {
        p.local = S.decomp->held_local(p.index);
        if (p.local && !S.decomp->owns(*p.local)) p.local.reset();
      }
      const std::array<double, 2> at{G.x[p.index], G.y[p.index]};
      best = 1e300;
      for (uint32_t i : loaded) {
        const double d = std::hypot(G.x[i] - at[0], G.y[i] - at[1]);
        if (d < best) best = d, p.source = {G.x[i], G.y[i]};
      }
      if (!loaded.empty()) p.travel_time = travel_time(S, p.source, at), p.path_length = best;
      probes_.push_back(p);
    }
    if (c.resumed) {
      for (size_t i = 0; i < probes_.size() && i < restored_.size(); ++i) probes_[i].arrival = restored_[i];
    }
    sample_speeds(c);
  }

  void step(RunContext& c, long, double t) override {
    const double* v = c.sys.v();
    for (auto& p : probes_)
      if (p.local && !p.arrival && std::hypot(v[2 * *p.local], v[2 * *p.local + 1]) > p.spec.threshold) p.arrival = t;
  }

  void sample(RunContext& c, const Stop& s) override {
    if (s.history) sample_speeds(c);
  }

  void columns(std::vector<HistoryColumn>& cols) override {
    for (size_t k = 0; k < probes_.size(); ++k)
      cols.push_back({"probe_" + probes_[k].spec.name + "_speed", "m/s",
                      [this, k] { return std::optional<double>(probes_[k].speed); }, 6});
  }

  void save(nlohmann::json& m, Checkpoint&, const std::string&) const override {
    m = nlohmann::json::array();
    for (const auto& p : probes_) m.push_back(json_or_null(p.arrival));
  }
  void restore(const nlohmann::json& m, const Checkpoint&, const std::string&) override {
    restored_.clear();
    for (const auto& a : m) restored_.push_back(opt_of(a));
  }

  void summarize(const RunContext& c, nlohmann::json& s) const override {
    nlohmann::json pj = nlohmann::json::object();
    const Points& G = c.sys.grid();
    for (const auto& p : probes_)
      pj[p.spec.name] = {{"arrival_time", json_or_null(arrival(p))},
                         {"point", {G.x[p.index], G.y[p.index]}},
                         {"threshold", p.spec.threshold},
                         {"continuum_arrival_time", json_or_null(p.travel_time)},
                         {"continuum_path", p.travel_time ? nlohmann::json({{p.source[0], p.source[1]},
                                                                            {G.x[p.index], G.y[p.index]}})
                                                          : nlohmann::json(nullptr)},
                         {"continuum_path_length", json_or_null(p.path_length)}};
    s["probes"] = pj;
  }

private:
  // The speed at each probe's point now, from its owner (every rank calls this).
  void sample_speeds(RunContext& c) {
    const double* v = c.sys.v();
    const double none = -std::numeric_limits<double>::infinity();
    for (auto& p : probes_) {
      const double mine = p.local ? std::hypot(v[2 * *p.local], v[2 * *p.local + 1]) : none;
      p.speed = c.sys.decomp ? comm::max(mine) : mine;
    }
  }
  // The arrival its owner saw (every rank calls this).
  static std::optional<double> arrival(const Probe& p) {
    if (comm::size() == 1) return p.arrival;
    const double inf = std::numeric_limits<double>::infinity();
    const double t = comm::min(p.arrival ? *p.arrival : inf);
    return t < inf ? std::optional<double>(t) : std::nullopt;
  }

  std::vector<Probe> probes_;
  std::vector<std::optional<double>> restored_;
};

}  // namespace

std::unique_ptr<Observer> make_probe_observer() { return std::make_unique<ProbeObserver>(); }

}  // namespace pdlab
