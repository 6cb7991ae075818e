// The ARKODE integrator plugin (models/integrator/arkode.cpp): temporal order of accuracy of its
// explicit tables on a smooth elastic wave, parameter checking, adaptive runs on a cracked plate,
// exact stop times, exceptions from the observers crossing ARKODE's C frames, and the stage copy
// of pdlab's vector operations.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>
#include <nvector/nvector_serial.h>
#include <omp.h>
#include <sundials/sundials_context.h>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"
#include "integrator/arkode_vector.hpp"

using namespace pdlab;

namespace {

// A 24 x 24 mm homogeneous plate, 576 points, no fracture and no loads: the elastic wave from a
// smooth initial displacement pulse is a smooth solution of a smooth ODE system. Double-precision
// bond forces: the high-order tables reach errors of 1e-12, far below float's round-off.
const char* kWavePlate = R"(
[experiment]
name = "arkode_wave"
[geometry]
length = 0.024
width = 0.024
thickness = 0.001
[discretization]
dx = 1.0e-3
m = 3
[material]
gradient = "homogeneous"
E = 70.0e9
rho = 2700.0
G0 = 1.0e4
[model]
fracture = false
[model.bond_based]
precision = "double"   # "mixed" (float per bond): errors stall near 2e-8 relative
[time]
end = 5.0e-6
dt = 0.05e-6
)";

std::unique_ptr<Integrator> make_integrator(const ExperimentConfig& cfg) {
  const auto* info = Registry<Integrator>::instance().find(cfg.time.integrator);
  REQUIRE(info != nullptr);
  return info->make(cfg.time.params);
}

ExperimentConfig wave_config(const std::string& integrator, const std::string& method = "") {
  std::vector<std::string> o = {"time.integrator=" + integrator};
  if (!method.empty()) o.push_back("time.arkode.method=" + method);
  return load_experiment_text(kWavePlate, "wave.toml", o);
}

// A Gaussian pulse, radial, of width 3 mm and amplitude 1 um, centred off the plate's axes.
void set_pulse(System& S) {
  const double xc = 0.011, yc = 0.013, s = 3.0e-3, A = 1.0e-6;
  for (size_t i = 0; i < S.n(); ++i) {
    const double dx = S.points().x[i] - xc, dy = S.points().y[i] - yc;
    const double g = A * std::exp(-(dx * dx + dy * dy) / (2 * s * s)) / s;
    S.u()[2 * i] = g * dx;
    S.u()[2 * i + 1] = g * dy;
  }
}

// Displacements at T after fixed steps h = T / steps.
std::vector<double> wave_run(const std::string& integrator, const std::string& method, double T, long steps) {
  ExperimentConfig cfg = wave_config(integrator, method);
  System S(cfg);
  set_pulse(S);
  auto integ = make_integrator(cfg);
  integ->init(S, 0.0, T / static_cast<double>(steps));
  integ->advance_to(T);
  CHECK(integ->time() == T);
  CHECK(integ->steps() == steps);
  return std::vector<double>(S.u(), S.u() + 2 * S.n());
}

double l2_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t k = 0; k < a.size(); ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(s);
}

double l2(const std::vector<double>& a) {
  double s = 0;
  for (double x : a) s += x * x;
  return std::sqrt(s);
}

}  // namespace

// One row per explicit table of SUNDIALS 6.4, with its nominal order and the coarser of the two
// step counts over T that measure it: in the asymptotic range, above the round-off floor of the
// stretch computation (~1e-13 relative) at the finer count. (6.4 has no ARKODE_FORWARD_EULER_1_1.)
struct OrderCase {
  std::string method;
  int order;
  long steps;
};
const OrderCase kOrderCases[] = {
    {"ARKODE_HEUN_EULER_2_1_2", 2, 20},      {"ARKODE_BOGACKI_SHAMPINE_4_2_3", 3, 20},
    {"ARKODE_ARK324L2SA_ERK_4_2_3", 3, 20},  {"ARKODE_KNOTH_WOLKE_3_3", 3, 20},
    {"ARKODE_ZONNEVELD_5_3_4", 4, 20},       {"ARKODE_ARK436L2SA_ERK_6_3_4", 4, 20},
    {"ARKODE_SAYFY_ABURUB_6_3_4", 4, 20},    {"ARKODE_ARK437L2SA_ERK_7_3_4", 4, 20},
    {"ARKODE_CASH_KARP_6_4_5", 5, 40},       {"ARKODE_FEHLBERG_6_4_5", 5, 40},
    {"ARKODE_DORMAND_PRINCE_7_4_5", 5, 40},  {"ARKODE_ARK548L2SA_ERK_8_4_5", 5, 40},
    {"ARKODE_ARK548L2SAb_ERK_8_4_5", 5, 40}, {"ARKODE_VERNER_8_5_6", 6, 40},
    {"ARKODE_FEHLBERG_13_7_8", 8, 12},
};

TEST_CASE("arkode: every explicit table converges at its nominal order on a smooth elastic wave; velocity Verlet at 2") {
  omp_set_num_threads(1);  // 576 points: threads cost more than they save
  const double T = 2.0e-6;  // 11 stable steps; the pulse's wave crosses about half the plate
  // Reference: the 8th-order table at h = T/160, 1/14 of the stable step.
  const auto ref = wave_run("arkode", "ARKODE_FEHLBERG_13_7_8", T, 160);
  const double norm = l2(ref);
  REQUIRE(norm > 0);
  // Relative L2 errors of u(T) at T/n and T/2n, and the order they imply.
  auto order_of = [&](const std::string& integrator, const std::string& method, long n, int nominal) {
    const double e1 = l2_diff(wave_run(integrator, method, T, n), ref) / norm;
    const double e2 = l2_diff(wave_run(integrator, method, T, 2 * n), ref) / norm;
    const double p = std::log2(e1 / e2);
    MESSAGE((method.empty() ? integrator : method) << ": order " << p << " (nominal " << nominal << "), errors "
                                                   << e1 << " at T/" << n << ", " << e2 << " at T/" << 2 * n);
    return p;
  };
  for (const auto& c : kOrderCases) {
    CAPTURE(c.method);
    CHECK(std::abs(order_of("arkode", c.method, c.steps, c.order) - c.order) < 0.3);
  }
  CHECK(std::abs(order_of("velocity_verlet", "", 20, 2) - 2) < 0.3);
}

TEST_CASE("arkode: the table list is every ARKODE_ERKTableID of 6.4, and stats report order, stages and RHS per step") {
  omp_set_num_threads(1);
  const auto* info = Registry<Integrator>::instance().find("arkode");
  REQUIRE(info != nullptr);
  const ParamSpec* method = nullptr;
  for (const auto& p : info->params)
    if (p.name == "method") method = &p;
  REQUIRE(method != nullptr);
  CHECK(method->choices.size() == std::size(kOrderCases));
  for (const auto& c : kOrderCases) {
    CAPTURE(c.method);
    CHECK(std::find(method->choices.begin(), method->choices.end(), c.method) != method->choices.end());
    ExperimentConfig cfg = wave_config("arkode", c.method);
    System S(cfg);
    set_pulse(S);
    auto integ = make_integrator(cfg);
    integ->init(S, 0.0, 0.1e-6);
    const long stages = integ->stats()["stages"];
    // When the post-step hook (bond breaking, then after_step) runs, ARKODE has evaluated exactly
    // the stages of the steps so far: the next step's first stage comes after the hook, so it sees
    // the bonds the hook broke (no FSAL reuse of a stale last stage, no ERKStepReset needed).
    S.set_after_step([&](long step, double, const double*, const double*) { CHECK(S.counters().rhs_evaluations == stages * step); });
    integ->advance_to(0.35e-6);  // 3 full steps and one of 0.05 us
    integ->advance_to(0.5e-6);   // a full step and one of 0.05 us
    const auto st = integ->stats();
    CHECK(st["method"] == c.method);
    CHECK(st["order"] == c.order);
    CHECK(st["steps"] == 6);
    CHECK(st["rejected_steps"] == 0);
    // Every stage of every step, plus f at the final stop (the first stage of a step that never came).
    CHECK(st["rhs_evaluations"] == stages * 6 + 1);
    CHECK(st["rhs_evaluations"] == st["rhs_evaluations_arkode"]);
  }
}

TEST_CASE("arkode: an unknown table name is an InputError listing the valid ones") {
  try {
    load_experiment_text(std::string(kWavePlate) + "integrator = \"arkode\"\n[time.arkode]\nmethod = \"NOPE\"\n", "wave.toml");
    FAIL("expected an InputError");
  } catch (const InputError& e) {
    const std::string msg = e.what();
    CAPTURE(msg);
    CHECK(e.key() == "time.arkode.method");
    CHECK(msg.find("NOPE") != std::string::npos);
    for (const auto& c : kOrderCases) CHECK(msg.find(c.method) != std::string::npos);
  }
}

TEST_CASE("arkode: bad tolerances and an adaptive run of a table without embedding are InputErrors") {
  const std::string base = std::string(kWavePlate) + "integrator = \"arkode\"\n[time.arkode]\nadaptive = true\n";
  for (std::string bad : {"rtol = 0.0", "rtol = -1e-6", "rtol = 2.0", "atol = 0.0", "atol = -1e-9",
                          "velocity_scale_time = -1e-6", "adaptive = 1", "method = 3"}) {
    CAPTURE(bad);
    CHECK_THROWS_AS(load_experiment_text(base + bad + "\n", "wave.toml"), InputError);
  }
  CHECK_NOTHROW(load_experiment_text(base + "rtol = 1e-8\natol = 1e-14\nvelocity_scale_time = 1e-7\n", "wave.toml"));
  // Knoth-Wolke has no embedded estimate: fine with a fixed step, refused when adaptive.
  ExperimentConfig kw = load_experiment_text(base + "method = \"ARKODE_KNOTH_WOLKE_3_3\"\n", "wave.toml");
  CHECK_THROWS_AS(make_integrator(kw), InputError);
  ExperimentConfig kw_fixed =
      load_experiment_text(base + "method = \"ARKODE_KNOTH_WOLKE_3_3\"\n", "wave.toml", {"time.arkode.adaptive=false"});
  CHECK_NOTHROW(make_integrator(kw_fixed));
}

TEST_CASE("arkode: fixed-step runs land exactly on stop times that are not multiples of dt") {
  omp_set_num_threads(1);
  for (std::string method : {"ARKODE_BOGACKI_SHAMPINE_4_2_3", "ARKODE_DORMAND_PRINCE_7_4_5"}) {
    CAPTURE(method);
    ExperimentConfig cfg = wave_config("arkode", method);  // dt = 0.05 us
    System S(cfg);
    set_pulse(S);
    auto integ = make_integrator(cfg);
    std::vector<double> times;
    std::vector<double> last_state;
    S.set_after_step([&](long step, double t, const double*, const double*) {
      CHECK(step == static_cast<long>(times.size()) + 1);
      times.push_back(t);
      last_state = S.state().y();
    });
    integ->init(S, 0.0, 0.05e-6);
    const double t1 = 0.123e-6, t2 = 0.3e-6;
    integ->advance_to(t1);
    CHECK(integ->time() == t1);
    CHECK(integ->steps() == 3);  // 0.05, 0.10, 0.123
    REQUIRE(times.size() == 3);
    CHECK(times.back() == t1);
    CHECK(S.state().y() == last_state);  // the returned state is the accepted one, bit for bit
    integ->advance_to(t1);         // already there: nothing happens
    CHECK(integ->steps() == 3);
    integ->advance_to(t2);
    CHECK(integ->time() == t2);
    REQUIRE(times.size() == 7);  // 0.173, 0.223, 0.273, 0.3: the full step is back after a short one
    CHECK(times[3] - times[2] == doctest::Approx(0.05e-6).epsilon(1e-9));
    CHECK(times[5] - times[4] == doctest::Approx(0.05e-6).epsilon(1e-9));
    CHECK(times.back() == t2);
    CHECK(S.state().y() == last_state);
  }
}

TEST_CASE("arkode: an exception thrown by an observer stops ARKODE and reaches the caller") {
  omp_set_num_threads(1);
  ExperimentConfig cfg = wave_config("arkode", "ARKODE_DORMAND_PRINCE_7_4_5");
  System S(cfg);
  set_pulse(S);
  auto integ = make_integrator(cfg);
  S.set_after_step([](long step, double t, const double*, const double*) {
    if (step == 4) throw UnstableError("observer says stop", step, t);
  });
  integ->init(S, 0.0, 0.05e-6);
  try {
    integ->advance_to(1.0e-6);
    FAIL("expected an UnstableError");
  } catch (const UnstableError& e) {
    CHECK(std::string(e.what()) == "observer says stop");
    CHECK(e.step() == 4);
  }
  CHECK(integ->steps() == 4);
  CHECK_THROWS_AS(integ->advance_to(2.0e-6), std::logic_error);  // the failed integrator does not go on
}

// A 20 x 10 mm plate with a 4 mm edge crack, pulled apart by tractions on its top and bottom edges.
const char* kCrackedPlate = R"(
[experiment]
name = "arkode_crack"
[geometry]
length = 0.020
width = 0.010
thickness = 0.001
[discretization]
dx = 0.5e-3
m = 3
[material]
gradient = "homogeneous"
E = 70.0e9
rho = 2700.0
G0 = 500.0
[model]
fracture = true
[[crack]]
from = [0.010, 0.0]
to = [0.010, 0.004]
[[load]]
kind = "traction"
edge = "top"
traction = [0.0, 150.0e6]
history = [[0.0, 0.0], [0.5e-6, 1.0]]
[[load]]
kind = "traction"
edge = "bottom"
traction = [0.0, -150.0e6]
history = [[0.0, 0.0], [0.5e-6, 1.0]]
[time]
integrator = "arkode"
end = 4.0e-6
dt = 0.04e-6              # the first step; about half the stable estimate
[time.arkode]
adaptive = true
method = "ARKODE_BOGACKI_SHAMPINE_4_2_3"
rtol = 1e-5
atol = 1e-10
)";

TEST_CASE("arkode: an adaptive run completes on a cracked plate under traction and reports its step sizes") {
  omp_set_num_threads(1);
  ExperimentConfig cfg = load_experiment_text(kCrackedPlate, "crack.toml");
  System S(cfg);
  auto integ = make_integrator(cfg);
  long observed = 0;
  S.set_after_step([&](long, double, const double*, const double*) { ++observed; });
  integ->init(S, 0.0, *cfg.time.dt);
  for (int k = 1; k <= 8; ++k) integ->advance_to(k * 0.5e-6);
  CHECK(integ->time() == 4.0e-6);
  const auto st = integ->stats();
  MESSAGE(st.dump());
  MESSAGE("broken bonds " << S.counters().broken_directed / 2 << ", stable dt " << S.stable_dt());
  CHECK(observed == integ->steps());
  CHECK(st["steps"] == integ->steps());
  REQUIRE(st.contains("min_step"));
  REQUIRE(st.contains("median_step"));
  REQUIRE(st.contains("max_step"));
  const double lo = st["min_step"], mid = st["median_step"], hi = st["max_step"];
  CHECK(lo > 0);
  CHECK(lo <= mid);
  CHECK(mid <= hi);
  CHECK(hi <= 4.0e-6);
  CHECK(st["rhs_evaluations"] == st["rhs_evaluations_arkode"]);
  CHECK(S.counters().broken_directed > 0);  // bond breaking ran in the post-step hook
  for (double x : S.state().y()) REQUIRE(std::isfinite(x));
}

TEST_CASE("arkode: a fixed step above the Silling-Askari estimate is refused, naming time.dt") {
  // The check is the run driver's, before any output: the same bound for every integrator.
  const auto dir = std::filesystem::temp_directory_path() / "pdlab_arkode_unstable_dt";
  std::filesystem::remove_all(dir);
  ExperimentConfig cfg = load_experiment_text(
      kWavePlate, "wave.toml", {"time.integrator=arkode", "time.dt=1.0e-6", "output.plots=false"});
  RunOptions opt;
  opt.out_dir = dir.string();
  opt.quiet = true;
  opt.plots = false;
  try {
    run_experiment(cfg, opt);
    FAIL("a step of 1 us (above the stable estimate) ran");
  } catch (const InputError& e) {
    const std::string msg = e.what();
    MESSAGE(msg);
    CHECK(msg.find("time.dt") != std::string::npos);
    CHECK(msg.find("stable estimate") != std::string::npos);
  }
  CHECK_FALSE(std::filesystem::exists(dir));
}

namespace {
struct CrackRun {
  std::optional<double> initiation;
  std::vector<double> damage;
  nlohmann::json stats;
};

// rousseau_single at the paper's resolution and dt (0.04 us, 3750 steps to 150 us), run in process.
CrackRun run_rousseau(const std::vector<std::string>& overrides) {
  omp_set_num_threads(1);
  const ExperimentConfig cfg =
      load_experiment(std::string(PDLAB_SOURCE_DIR) + "/experiments/rousseau_single.toml", overrides);
  System S(cfg);
  auto integ = make_integrator(cfg);
  integ->init(S, 0.0, *cfg.time.dt);
  integ->advance_to(cfg.time.end);
  CrackRun r;
  r.initiation = S.counters().initiation_time;
  S.damage(r.damage);
  r.stats = integ->stats();
  return r;
}
}  // namespace

TEST_CASE("arkode: on rousseau_single, fixed-step Bogacki-Shampine at the paper's dt matches velocity Verlet "
          "(initiation within 1%, damage differing in < 1% of points) and an adaptive run reports its steps") {
  // The criteria. Both runs use the default (mixed-precision) right-hand side.
  const CrackRun vv = run_rousseau({});
  const CrackRun bs = run_rousseau({"time.integrator=arkode", "time.arkode.method=ARKODE_BOGACKI_SHAMPINE_4_2_3"});
  REQUIRE(vv.initiation);
  REQUIRE(bs.initiation);
  REQUIRE(vv.damage.size() == bs.damage.size());
  size_t differ = 0;
  for (size_t i = 0; i < vv.damage.size(); ++i) differ += std::abs(vv.damage[i] - bs.damage[i]) > 1e-12;
  const double frac = static_cast<double>(differ) / static_cast<double>(vv.damage.size());
  MESSAGE(fmt::format("initiation: velocity Verlet {:.3f} us, Bogacki-Shampine {:.3f} us ({:+.2f}%); damage differs in "
                      "{} of {} points ({:.3f}%)", *vv.initiation * 1e6, *bs.initiation * 1e6,
                      100 * (*bs.initiation / *vv.initiation - 1), differ, vv.damage.size(), 100 * frac));
  CHECK(std::abs(*bs.initiation / *vv.initiation - 1) < 0.01);
  CHECK(frac < 0.01);
  // Loose tolerances, adaptive Dormand-Prince from the paper's dt as the first step.
  const CrackRun ad = run_rousseau({"time.integrator=arkode", "time.arkode.method=ARKODE_DORMAND_PRINCE_7_4_5",
                                    "time.arkode.adaptive=true", "time.arkode.rtol=1e-3", "time.arkode.atol=1e-9"});
  MESSAGE("adaptive Dormand-Prince, rtol 1e-3: " << ad.stats.dump());
  REQUIRE(ad.initiation);
  REQUIRE(ad.stats.contains("min_step"));
  const double lo = ad.stats["min_step"], mid = ad.stats["median_step"], hi = ad.stats["max_step"];
  CHECK(0 < lo);
  CHECK(lo <= mid);
  CHECK(mid <= hi);
  CHECK(ad.stats["steps"].get<long>() > 0);
}

// ----------------------------------------------------------------------------------------------
// Checkpoints. A run of the cracked plate records, at every accepted step (in the hook, where the
// driver's checkpoint observer saves), what a checkpoint holds: the state, the broken flags, the
// System's counters and the integrator's save_state. Resumed from such a record in a new System
// and a new integrator, as the driver resumes (state and flags, init, restore_state, counters),
// the run must reach every later stop with the same state bit for bit, end with the same broken
// flags and report the same statistics (steps, rejections, right-hand sides, step sizes).

namespace {

struct Saved {
  size_t stop = 0;  // the stop being advanced to when the step was taken
  long step = 0;
  double t = 0;
  long rejected = 0;  // rejected attempts up to this step
  std::vector<double> state;
  std::vector<uint8_t> broken;
  nlohmann::json scalars;
  std::vector<double> arrays;
  long rhs = 0;
  size_t broken_directed = 0;
  std::optional<double> initiation;
};

struct Trace {
  std::vector<std::vector<double>> at_stops;  // the state at each stop from the first one run
  std::vector<uint8_t> broken;
  nlohmann::json stats;
  std::vector<Saved> saved;  // at every accepted step
  std::vector<Saved> at_stop;  // after each advance_to (Integrator: "or after advance_to")
};

// The stops of the runs below: 0.5, 1, ..., 4 us.
double stop_time(size_t k) { return static_cast<double>(k + 1) * 0.5e-6; }

// kCrackedPlate (with `sets`) to its stops; from a record where `from` is set.
Trace crack_trace(const std::vector<std::string>& sets, const Saved* from, bool record) {
  const ExperimentConfig cfg = load_experiment_text(kCrackedPlate, "crack.toml", sets);
  std::vector<double> stops;
  for (size_t k = 0; k < 8; ++k) stops.push_back(stop_time(k));
  System S(cfg);
  auto integ = make_integrator(cfg);
  size_t k = 0;
  if (from) {
    S.restore({from->state, from->broken, from->rhs, from->broken_directed, from->initiation}, [&] {
      integ->init(S, 0.0, *cfg.time.dt);
      integ->restore_state(from->scalars, from->arrays);
    });
    k = from->stop;
  } else {
    integ->init(S, 0.0, *cfg.time.dt);
  }
  Trace tr;
  const auto save = [&](size_t stop, long step, double t) {
    Saved s;
    s.stop = stop, s.step = step, s.t = t, s.rejected = integ->stats()["rejected_steps"].get<long>();
    s.state = S.state().y(), s.broken = S.bonds().broken;
    integ->save_state(s.scalars, s.arrays);
    const Counters& n = S.counters();
    s.rhs = n.rhs_evaluations, s.broken_directed = n.broken_directed, s.initiation = n.initiation_time;
    return s;
  };
  if (record) S.set_after_step([&](long step, double t, const double*, const double*) { tr.saved.push_back(save(k, step, t)); });
  for (; k < stops.size(); ++k) {
    integ->advance_to(stops[k]);
    tr.at_stops.push_back(S.state().y());
    if (record) tr.at_stop.push_back(save(k + 1, integ->steps(), integ->time()));
  }
  tr.broken = S.bonds().broken;
  tr.stats = integ->stats();
  return tr;
}

// The records to resume from: the first step, a step landing on a stop and the steps around it,
// a step with a rejected attempt and the one before it, the middle and the last but one.
std::vector<size_t> resume_points(const Trace& ref) {
  std::vector<size_t> pick = {0, ref.saved.size() / 2, ref.saved.size() - 2};
  for (size_t i = 1; i + 1 < ref.saved.size(); ++i)
    if (ref.saved[i].t == stop_time(ref.saved[i].stop)) {
      pick.insert(pick.end(), {i - 1, i, i + 1});
      break;
    }
  for (size_t i = 1; i < ref.saved.size(); ++i)
    if (ref.saved[i].rejected > ref.saved[i - 1].rejected) {
      pick.insert(pick.end(), {i - 1, i});
      break;
    }
  std::sort(pick.begin(), pick.end());
  pick.erase(std::unique(pick.begin(), pick.end()), pick.end());
  return pick;
}

void check_resumes(const std::vector<std::string>& sets, bool want_rejections) {
  omp_set_num_threads(1);
  const Trace ref = crack_trace(sets, nullptr, true);
  REQUIRE(ref.saved.size() > 10);
  MESSAGE(ref.stats.dump());
  CHECK_FALSE(ref.stats.contains("step_predictions_missed"));
  if (want_rejections) REQUIRE(ref.stats["rejected_steps"].get<long>() > 0);
  REQUIRE(std::count(ref.broken.begin(), ref.broken.end(), 1) > 0);  // the flags are part of the state
  bool landed = false;
  std::vector<const Saved*> from;
  for (size_t i : resume_points(ref)) from.push_back(&ref.saved[i]);
  from.push_back(&ref.at_stop[2]);  // saved after advance_to returned at a stop
  for (const Saved* f : from) {
    const Saved& s = *f;
    CAPTURE(s.step);
    CAPTURE(s.t);
    landed |= s.t == stop_time(s.stop);
    const Trace again = crack_trace(sets, &s, false);
    REQUIRE(again.at_stops.size() == ref.at_stops.size() - s.stop);
    for (size_t k = 0; k < again.at_stops.size(); ++k) {
      CAPTURE(k);
      const auto& a = again.at_stops[k];
      const auto& b = ref.at_stops[s.stop + k];
      CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
    }
    CHECK(again.broken == ref.broken);
    CHECK(again.stats == ref.stats);
  }
  CHECK(landed);  // one of the records was a step landing on a stop time
}

}  // namespace

TEST_CASE("arkode: a fixed-step run resumed from a checkpoint at any kind of step continues bit for bit") {
  // 0.5 us / 0.03 us: every stop lands on a shortened step
  check_resumes({"time.arkode.adaptive=false", "time.dt=0.03e-6"}, false);
}

TEST_CASE("arkode: an adaptive run resumed from a checkpoint at any kind of step continues bit for bit, "
          "its step controller included") {
  check_resumes({}, true);  // Bogacki-Shampine, rtol 1e-5: error test failures
  check_resumes({"time.arkode.method=ARKODE_DORMAND_PRINCE_7_4_5", "time.arkode.rtol=1e-4"}, false);
}

// The stage copy (arkode_vector.hpp): a stage's sum into ERKStep's output vector y also writes y's
// second half (v) into the first half of the F the right-hand side got after the same stage
// before, with the same values the right-hand side's own copy would give; never where F is not
// known yet, after the solution's sum, or once y was written again; the solution's sum reports
// whether y holds a NaN or Inf.
TEST_CASE("arkode: a stage's sum copies v into the stage's F, exactly and only where F is known and current; "
          "the solution's sum checks y for NaN and Inf") {
  SUNContext ctx = nullptr;
  REQUIRE(SUNContext_Create(nullptr, &ctx) == 0);
  const sunindextype n = 40002, half = n / 2;  // above the threads' minimum; half not a block multiple
  N_Vector y = N_VNew_Serial(n, ctx);
  arkode_ops::install(y, false, false);
  N_Vector yn = N_VClone(y), F0 = N_VClone(y), F1 = N_VClone(y), ref = N_VClone(y);
  double *Y = N_VGetArrayPointer(y), *Yn = N_VGetArrayPointer(yn), *f0 = N_VGetArrayPointer(F0),
         *f1 = N_VGetArrayPointer(F1);
  for (sunindextype i = 0; i < n; ++i) Yn[i] = std::sin(0.001 * static_cast<double>(i)), f0[i] = std::cos(0.37 * static_cast<double>(i));
  double c[2] = {0.3, 1.0};
  N_Vector X[2] = {F0, yn};
  N_VLinearCombination(2, c, X, ref);  // no stage copy active: the plain sum
  const auto v_copied = [&] {          // F_1's first half is y's second half, its second half untouched
    long bad = 0;
    for (sunindextype i = 0; i < half; ++i) bad += f1[i] != Y[half + i] || f1[half + i] != -1.0;
    return bad == 0;
  };
  arkode_ops::StageCopy sc;
  sc.y = Y, sc.length = n, sc.stages = 2;
  {
    const arkode_ops::StageCopyScope scope(sc);
    N_VConst(-1.0, F1);
    N_VLinearCombination(2, c, X, y);  // stage 1, F_1 not known yet
    CHECK_FALSE(sc.take(Y, f1));
    CHECK(sc.dst[1] == f1);
    CHECK(f1[0] == -1.0);
    N_VLinearCombination(2, c, X, y);  // the next step's stage 1
    CHECK(std::memcmp(Y, N_VGetArrayPointer(ref), sizeof(double) * static_cast<size_t>(n)) == 0);
    CHECK(v_copied());
    CHECK(sc.take(Y, f1));
    CHECK_FALSE(sc.take(Y, f1));  // taken once
    N_VConst(-1.0, F1);
    double cs[3] = {0.1, 0.2, 1.0};
    N_Vector Xs[3] = {F0, F1, yn};
    N_VLinearCombination(3, cs, Xs, y);  // the solution's sum (stages + 1 vectors): no copy
    CHECK_FALSE(sc.take(Y, f1));
    CHECK(f1[0] == -1.0);
    CHECK(sc.take_check() == 0);  // ... but its check of y: finite
    CHECK(sc.take_check() == -1);  // given once
    f1[n - 7] = std::numeric_limits<double>::quiet_NaN();
    N_VLinearCombination(3, cs, Xs, y);
    CHECK(sc.take_check() == 1);
    f1[n - 7] = -1.0;
    N_VLinearCombination(3, cs, Xs, y);
    N_VScale(1.0, yn, y);  // y written after the check: nothing to give
    CHECK(sc.take_check() == -1);
    N_VLinearCombination(2, c, X, y);
    N_VScale(2.0, yn, y);  // y written after the sum: F_1's half is stale
    CHECK_FALSE(sc.take(Y, f1));
    N_VLinearCombination(2, c, X, y);
    CHECK_FALSE(sc.take(Y, f0));  // another F than the one filled
  }
  N_VLinearCombination(2, c, X, y);  // no stage copy active any more
  CHECK_FALSE(sc.take(Y, f1));
  for (N_Vector v : {y, yn, F0, F1, ref}) N_VDestroy(v);
  SUNContext_Free(&ctx);
}
