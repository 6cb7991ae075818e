// The arrival probe ([[probe]] kind = "arrival", the default kind): the time the speed |v| of the
// grid point nearest `point` first exceeds `threshold` (the wave's arrival), and beside it the
// continuum travel time of the model's own dilatational wave along the probe's path: the straight
// line from the loaded point nearest the probe to the probe's point,
// t_c = int ds / c_P(x(s)), c_P = RightHandSide::wave_speed(E, rho) of the material there
// (trapezoid rule, 4000 intervals). Validation compares the two. summary.json: probes.<name>.
// arrival_time, point, threshold, continuum_arrival_time, continuum_path, continuum_path_length;
// history.csv: probe_<name>_speed [m/s].
#include <cmath>
#include <limits>

#include <fmt/core.h>

#include "pdlab/material.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

// int ds / c along the segment a -> b.
double travel_time(const System& S, const std::array<double, 2>& a, const std::array<double, 2>& b) {
  const int n = 4000;
  const double L = std::hypot(b[0] - a[0], b[1] - a[1]);
  double sum = 0;
  for (int k = 0; k <= n; ++k) {
    const double f = static_cast<double>(k) / n;
    const MaterialProps m = S.model().material().at(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]));
    const double w = (k == 0 || k == n) ? 0.5 : 1.0;
    sum += w / S.model().rhs().wave_speed(m.E, m.rho);
  }
  return sum * L / n;
}

class Arrival final : public Probe {
public:
  Arrival(const std::vector<double>& point, double threshold) : point_{point[0], point[1]}, threshold_(threshold) {}

  // Every rank finds the probe's point on the whole plate (ties: the lowest index); its owner
  // watches it.
  void start(RunContext& c) override {
    const System& S = c.sys;
    const Points& G = S.grid();
    double best = 1e300;
    for (size_t i = 0; i < G.n; ++i) {
      const double d = std::hypot(G.x[i] - point_[0], G.y[i] - point_[1]);
      if (d < best) best = d, index_ = i;
    }
    local_ = c.ranks.owned_index(index_);
    const std::array<double, 2> at{G.x[index_], G.y[index_]};
    const auto& loaded = S.grid_loaded_points();
    best = 1e300;
    for (uint32_t i : loaded) {
      const double d = std::hypot(G.x[i] - at[0], G.y[i] - at[1]);
      if (d < best) best = d, source_ = {G.x[i], G.y[i]};
    }
    if (!loaded.empty()) travel_time_ = travel_time(S, source_, at), path_length_ = best;
    sample_speed(c);
  }

  void step(RunContext& c, long, double t) override {
    const double* v = c.sys.v();
    if (local_ && !arrival_ && std::hypot(v[2 * *local_], v[2 * *local_ + 1]) > threshold_) arrival_ = t;
  }

  void sample(RunContext& c, const Stop& s) override {
    if (s.history) sample_speed(c);
  }

  void columns(std::vector<HistoryColumn>& cols) override {
    cols.push_back({"speed", "m/s", [this] { return std::optional<double>(speed_); }, 6});
  }

  nlohmann::json save() const override { return json_or_null(arrival_); }
  void restore(const nlohmann::json& j) override { arrival_ = opt_of(j); }

  void summarize(const RunContext& c, nlohmann::json& mine) const override {
    const Points& G = c.sys.grid();
    const nlohmann::json at = {G.x[index_], G.y[index_]};
    mine = {{"arrival_time", json_or_null(c.ranks.from_owner(arrival_))},  // the arrival its owner saw
            {"point", at},
            {"threshold", threshold_},
            {"continuum_arrival_time", json_or_null(travel_time_)},
            {"continuum_path", travel_time_ ? nlohmann::json({{source_[0], source_[1]}, at}) : nlohmann::json(nullptr)},
            {"continuum_path_length", json_or_null(path_length_)}};
  }

private:
  // The speed at the probe's point now, from its owner (every rank calls this).
  void sample_speed(RunContext& c) {
    const double* v = c.sys.v();
    const auto mine = local_ ? std::optional<double>(std::hypot(v[2 * *local_], v[2 * *local_ + 1])) : std::nullopt;
    speed_ = c.ranks.from_owner(mine).value_or(-std::numeric_limits<double>::infinity());
  }

  std::array<double, 2> point_;
  double threshold_;
  size_t index_ = 0;             // of the whole plate's points (System::grid)
  std::optional<size_t> local_;  // its index among this rank's points, where this rank owns it
  double speed_ = 0;             // at the last history sample
  std::optional<double> arrival_;
  std::optional<double> travel_time_, path_length_;  // continuum, from the nearest loaded point
  std::array<double, 2> source_{};
};

// The point must lie on the plate (to a relative 1e-9 of its larger side).
void check_point(const ParamValues& p, const ExperimentConfig& c, Section& s) {
  // A wave's arrival has no meaning in a sequence of equilibria (Integrator::quasi_static).
  bool equilibria = false;
  try {  // a factory that refuses its parameters says so where the run builds it
    equilibria = Registry<Integrator>::instance().find(c.time.integrator)->make(c.time.params)->quasi_static();
  } catch (const std::exception&) {
  }
  if (equilibria)
    s.fail("kind", fmt::format("expected no arrival probe in a quasi-static run (time.integrator = \"{}\" solves for "
                               "equilibria: no wave travels)", c.time.integrator));
  const auto& q = p.reals("point");
  const double L = c.geometry.length, W = c.geometry.width, tol = 1e-9 * std::max(L, W);
  if (q[0] < -tol || q[0] > L + tol || q[1] < -tol || q[1] > W + tol)
    s.fail("point", fmt::format("expected a point inside the plate [0, {}] x [0, {}] m, got [{}, {}]", L, W, q[0], q[1]));
}

}  // namespace

void register_arrival_probe() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "point", .kind = K::Reals, .unit = "m", .doc = "[x, y] on the plate; the nearest grid point is watched",
       .size = 2},
      {.name = "threshold", .kind = K::Real, .unit = "m/s", .doc = "the speed |v| whose first crossing is the arrival",
       .min = 0.0, .min_exclusive = true},
  };
  Registry<Probe>::instance().add(
      {.name = "arrival",
       .summary = "wave arrival: first time a point's speed exceeds a threshold, beside the continuum travel time",
       .citation = "the model's own long-wave P speed (RightHandSide::wave_speed) along the path",
       .params = std::move(params),
       .make = [](const ParamValues& p) { return std::make_unique<Arrival>(p.reals("point"), p.real("threshold")); },
       .check = check_point,
       .in_every_run = false});
}

}  // namespace pdlab
