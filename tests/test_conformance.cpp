// The conformance suite of the force models: every right-hand side in Registry<RightHandSide>
// (the built-in ones and any a new plugin registers) goes through the same checks of the
// RightHandSide contract (plugins.hpp), with its default parameters:
//   1. momentum: with no load the internal forces sum to zero, sum_i V_i rho_i a_i = 0, to
//      double round-off (each pair's force is one value, negated for the twin)
//   2. twins: a break pass breaks i -> j and j -> i together, counts what it broke and marks
//      exactly the rows that lost bonds (row_broke)
//   3. energy: the force is minus the gradient of the strain energy, rho_i V_i a_i =
//      -d(sum_j V_j W_j)/du_i (central differences; a hyperelastic model's defining property)
//   4. fused: break_and_accelerate equals break_bonds, precompute, acceleration, and verlet_step
//      (where offered) equals velocity Verlet's operations done in turn, bit for bit
//   5. restore: a fresh set-up from the broken flags (System::set_broken, as a checkpoint's restore
//      does) gives the forces, energies and stiffness of the model that broke them, bit for bit
//   6. wave: a plane step front travels at the model's own wave_speed(E, rho) within 1%
//   7. initiation: the framework times the crack's initiation from the bonds the model reports
//      broken (the first pass that breaks a bond of a point near a pre-crack tip)
// Checks 1, 3 and 5 run in the model's `precision = "double"` where it has one (exact
// arithmetic identities); the others in its default. Then a deliberately broken copy of the
// bond-based model (registered here only), one defect at a time, fails the check aimed at it.
// Plates are small (a few hundred to a few thousand points): the file runs in seconds.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/system.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

const char* const kBroken = "conformance_broken_copy";  // the test's own defective model

// A right-hand side and the lines of its [model.<name>] table.
struct Model {
  std::string name, params;
};

// What a check found: whether the contract held, and the numbers that say so.
struct Outcome {
  bool ok = false;
  std::string what;
};

// A small graded plate (the paper's material, docs/model.md sec. 11), or a homogeneous one, as
// experiment-file text, for the right-hand side `rhs` with `params` in its [model.<rhs>] table.
struct Plate {
  std::string rhs, params;
  double length = 0.020, width = 0.015, dx = 1e-3;
  long m = 3;
  bool graded = true, fracture = true;
  std::string extra;

  ExperimentConfig config() const {
    std::string t = fmt::format(
        "[experiment]\nname = \"conformance\"\n[geometry]\nlength = {}\nwidth = {}\n"
        "[discretization]\ndx = {}\nm = {}\n",
        length, width, dx, m);
    t += graded ? "[material]\ngradient = \"linear\"\naxis = \"y\"\n[material.from]\nE = 10e9\nrho = 1750\nK_IC = 2.2e6\n"
                  "[material.to]\nE = 4e9\nrho = 1175\nK_IC = 1.4e6\n"
                : "[material]\ngradient = \"homogeneous\"\nE = 8e9\nrho = 1000\nG0 = 100\n";
    t += fmt::format("[model]\nrhs = \"{}\"\nbond = \"composite_weighted\"\nfracture = {}\n", rhs, fracture);
    if (!params.empty()) t += fmt::format("[model.{}]\n{}\n", rhs, params);
    t += "[time]\nend = 1.0\ndt = 1.0e-3\n" + extra;
    return load_experiment_text(t, "conformance.toml");
  }
};

// The plate's model as given, or with `precision = "double"` added where the model offers it.
Plate plate(const Model& m, bool exact) {
  std::string params = m.params;
  if (exact)
    for (const ParamSpec& s : Registry<RightHandSide>::instance().find(m.name)->params)
      if (s.name == "precision" && std::find(s.choices.begin(), s.choices.end(), "double") != s.choices.end())
        params += "\nprecision = \"double\"";
  Plate p;
  p.rhs = m.name, p.params = params;
  return p;
}

const std::string kCracks = "[[crack]]\nfrom = [0.010, 0.0]\nto = [0.010, 0.006]\n"
                            "[[crack]]\nfrom = [0.003, 0.010]\nto = [0.016, 0.012]\n";

// Breaks about one pair in `every` (both directions), then tells the model.
void break_some(System& S, unsigned every, uint64_t seed) {
  std::mt19937_64 rng(seed);
  const BondFamily& B = S.bonds();
  std::vector<uint8_t> broken = B.broken;
  for (size_t k = 0; k < B.size(); ++k)
    if (!broken[k] && B.twin[k] != BondFamily::kNoTwin && B.twin[k] > k && rng() % every == 0)
      broken[k] = broken[B.twin[k]] = 1;
  S.set_broken(std::move(broken));
}

void random_u(System& S, double amplitude, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  for (size_t k = 0; k < 2 * S.n(); ++k) S.u()[k] = amplitude * U(rng);
}

// The cracked graded plate of `model` (exact: in double where offered), about one pair in `every`
// broken, a random displacement of `amplitude` [m].
std::unique_ptr<System> cracked(const Model& model, bool exact, unsigned every, double amplitude, uint64_t seed) {
  Plate p = plate(model, exact);
  p.extra = kCracks;
  auto S = std::make_unique<System>(p.config());
  break_some(*S, every, seed);
  random_u(*S, amplitude, seed + 1);
  return S;
}

// ------------------------------------------------------------------------------ 1. momentum
Outcome momentum(const Model& model) {
  const auto plate = cracked(model, true, 7, 2e-6, 1);
  System& S = *plate;
  std::vector<double> a(2 * S.n());
  S.acceleration(0.0, S.u(), a.data());
  double fx = 0, fy = 0, scale = 0;
  for (size_t i = 0; i < S.n(); ++i) {
    const double m = S.points().vol[i] * S.points().rho[i];
    fx += m * a[2 * i], fy += m * a[2 * i + 1], scale += m * std::hypot(a[2 * i], a[2 * i + 1]);
  }
  const double r = std::hypot(fx, fy) / scale;
  return {scale > 0 && r <= 1e-13, fmt::format("|sum F| / sum |F| = {:.2e} (at most 1e-13)", r)};
}

// ------------------------------------------------------------------------------ 2. twins
// Doubles a random displacement until a break pass breaks some bonds but not all.
Outcome twins(const Model& model) {
  Plate p = plate(model, false);
  p.extra = kCracks;
  System S(p.config());
  const BondFamily& B = S.bonds();
  for (double amp = 1e-8; amp < 1e-3; amp *= 2) {
    random_u(S, amp, 3);
    S.damage();  // clears row_broke: from here it marks the rows this pass changes
    const std::vector<uint8_t> before = B.broken;
    const size_t nb = S.break_bonds(0.0, S.u());
    if (nb == 0) continue;
    size_t fresh = 0, unpaired = 0, rows_wrong = 0;
    for (size_t i = 0; i < S.n(); ++i) {
      bool lost = false;
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
        lost |= B.broken[k] && !before[k];
        fresh += B.broken[k] && !before[k];
        unpaired += B.twin[k] != BondFamily::kNoTwin && B.broken[k] != B.broken[B.twin[k]];
      }
      rows_wrong += lost != (B.row_broke[i] != 0);
    }
    return {fresh == nb && unpaired == 0 && rows_wrong == 0,
            fmt::format("amplitude {:.2g} m: {} broken (reported {}), {} without their twin, {} rows marked wrongly", amp,
                        fresh, nb, unpaired, rows_wrong)};
  }
  return {false, "no displacement broke a bond"};
}

// ------------------------------------------------------------------------------ 3. energy
Outcome energy_gradient(const Model& model) {
  const auto plate = cracked(model, true, 9, 1e-6, 4);
  System& S = *plate;
  std::vector<double> a(2 * S.n());
  S.acceleration(0.0, S.u(), a.data());
  const double worst = test::energy_gradient_error(S, a, {5, 40, 77, 150, 151, 200, 250});
  // central differences: h^2 terms and the round-off of U (~1e-10 J here) over 2h
  return {worst < 1e-6, fmt::format("max |F + dU/du| / |F| over 14 components = {:.2e} (below 1e-6)", worst)};
}

// ------------------------------------------------------------------------------ 4. fused
// Two identical plates at a displacement that breaks some bonds; returns "" when both ways agree.
std::string fused_break_force(const Plate& p) {
  System A(p.config()), B(p.config());
  for (System* S : {&A, &B}) break_some(*S, 11, 6), random_u(*S, 1e-5, 7);
  RightHandSide& ma = A.model().rhs();
  RightHandSide& mb = B.model().rhs();
  std::vector<double> a(2 * A.n()), b(2 * B.n());
  const size_t na = ma.break_bonds(A.u());
  if (ma.capabilities().precompute) ma.precompute(A.u());
  ma.acceleration(A.u(), a.data());
  const size_t nb = mb.break_and_accelerate(B.u(), b.data());
  if (na == 0) return "nothing broke";
  if (na != nb || A.bonds().broken != B.bonds().broken) return "break_and_accelerate breaks other bonds";
  if (a != b) return "break_and_accelerate's force differs";
  return "";
}

// verlet_step against v += k0 a; u += h v; break; a = f(u); v += k1 a; W(u), done in turn.
std::string fused_verlet(const Plate& p) {
  System A(p.config()), B(p.config());
  for (System* S : {&A, &B}) break_some(*S, 11, 8), random_u(*S, 1e-5, 9);
  std::vector<double> aA(2 * A.n()), aB(2 * B.n()), WA(A.n()), WB(B.n());
  for (System* S : {&A, &B}) {
    std::mt19937_64 rng(10);
    std::uniform_real_distribution<double> U(-1, 1);
    for (size_t k = 0; k < 2 * S->n(); ++k) S->v()[k] = 0.5 * U(rng);
  }
  A.model().rhs().acceleration(A.u(), aA.data());
  B.model().rhs().acceleration(B.u(), aB.data());
  const double k0 = 2e-8, h = 4e-8, k1 = 2e-8;
  RightHandSide::VerletStep st{A.u(), A.v(), aA.data(), k0, h, k1, true, WA.data()};
  if (!A.model().rhs().verlet_step(st)) return "";  // not offered: nothing to compare
  double* u = B.u();
  double* v = B.v();
  for (size_t k = 0; k < 2 * B.n(); ++k) v[k] = v[k] + k0 * aB[k], u[k] = u[k] + h * v[k];
  const size_t nb = B.model().rhs().break_bonds(u);
  if (B.model().rhs().capabilities().precompute) B.model().rhs().precompute(u);
  B.model().rhs().acceleration(u, aB.data());
  for (size_t k = 0; k < 2 * B.n(); ++k) v[k] = v[k] + k1 * aB[k];
  B.model().rhs().strain_energy_density(u, WB.data());
  if (st.nonfinite) return "verlet_step reports a non-finite state";
  if (st.broken != nb || A.bonds().broken != B.bonds().broken) return "verlet_step breaks other bonds";
  if (A.state().y() != B.state().y() || aA != aB || WA != WB) return "verlet_step's u, v, a or W differ";
  return "";
}

Outcome fused(const Model& model) {
  Plate p = plate(model, false);
  p.extra = kCracks;
  std::string err = fused_break_force(p);
  if (err.empty()) err = fused_verlet(p);
  return {err.empty(), err.empty() ? "fused passes equal the passes in turn, bit for bit" : err};
}

// ------------------------------------------------------------------------------ 5. restore
Outcome restore(const Model& model) {
  Plate p = plate(model, true);
  p.extra = kCracks;
  const ExperimentConfig cfg = p.config();
  System run(cfg);
  break_some(run, 9, 11);
  for (double amp : {1e-6, 2e-6, 4e-6}) {  // the model breaks more, in passes of its own
    random_u(run, amp, 12);
    run.break_bonds(0.0, run.u());
  }
  if (run.counters().broken_directed == 0) return {false, "no bond broke"};
  random_u(run, 1e-6, 13);
  System fresh(cfg);
  fresh.state().y() = run.state().y();
  fresh.set_broken(run.bonds().broken);
  std::vector<double> a1(2 * run.n()), a2(2 * run.n()), W1, W2, K1, K2;
  run.acceleration(0.0, run.u(), a1.data());
  fresh.acceleration(0.0, fresh.u(), a2.data());
  run.strain_energy_density(W1);
  fresh.strain_energy_density(W2);
  run.model().rhs().stiffness_sum(K1);
  fresh.model().rhs().stiffness_sum(K2);
  return {a1 == a2 && W1 == W2 && K1 == K2,
          fmt::format("{} directed bonds broken by the model; forces {}, energies {}, stiffness {}", run.counters().broken_directed,
                      a1 == a2 ? "equal" : "differ", W1 == W2 ? "equal" : "differ", K1 == K2 ? "equal" : "differ")};
}

// ------------------------------------------------------------------------------ 6. wave
// A step traction on the bottom edge of a wide homogeneous plate (test_verification.cpp's
// plane-front experiment). The measure is the arrival of a third of the plateau sigma / (rho c)
// at two depths: under the PD dispersion omega = c k (1 - g k^2 + ...) a step front is the Airy
// integral int_z^inf Ai, z = (y - c t) / (3 g t)^(1/3), whose value at y = c t is 1/3 at every t
// (Whitham 1974, "Linear and nonlinear waves", sec. 11.1), so that level moves at c itself, while
// the half level lags by a distance growing as t^(1/3). The speed is the depth difference over
// the arrival difference, which removes the start-up at the loaded edge.
Outcome wave(const Model& model) {
  Plate p = plate(model, false);
  p.graded = false, p.fracture = false;
  p.length = 0.240, p.width = 0.080, p.m = 4;
  const double sigma = 1e6, E = 8e9, rho = 1000;
  p.extra = fmt::format("[[load]]\nkind = \"traction\"\nedge = \"bottom\"\ntraction = [0.0, {}]\n", sigma);
  System S(p.config());
  const double c = S.model().rhs().wave_speed(E, rho), level = sigma / (rho * c) / 3;
  const Points& P = S.points();
  std::vector<uint32_t> probe[2];
  for (int r = 0; r < 2; ++r) {
    const int row = static_cast<int>((r == 0 ? 0.010 : 0.045) / p.dx);
    for (int ci = P.nx / 2 - 10; ci < P.nx / 2 + 10; ++ci) probe[r].push_back(static_cast<uint32_t>(P.index(ci, row)));
  }
  const double depth[2] = {P.y[probe[0][0]], P.y[probe[1][0]]};
  double arrival[2] = {-1, -1}, prev_t = 0, prev_v[2] = {0, 0};
  S.set_after_step([&](long, double t, const double*, const double* v) {
    for (int r = 0; r < 2; ++r) {
      double s = 0;
      for (uint32_t i : probe[r]) s += v[2 * i + 1];
      s /= static_cast<double>(probe[r].size());
      if (arrival[r] < 0 && s >= level) arrival[r] = prev_t + (t - prev_t) * (level - prev_v[r]) / (s - prev_v[r]);
      prev_v[r] = s;
    }
    prev_t = t;
  });
  register_builtin_plugins();
  const auto* vv_info = Registry<Integrator>::instance().find("velocity_verlet");
  auto vv = vv_info->make(default_params(vv_info->params));
  vv->init(S, 0.0, 0.5 * S.stable_dt());
  vv->advance_to(1.2 * depth[1] / c);  // before the top edge's reflection, (2 W - y) / c
  if (arrival[0] < 0 || arrival[1] < 0) return {false, "the front did not arrive"};
  const double speed = (depth[1] - depth[0]) / (arrival[1] - arrival[0]);
  return {std::abs(speed / c - 1) <= 0.01,
          fmt::format("front speed {:.1f} m/s against wave_speed {:.1f} m/s: {:+.2f}% (within 1%)", speed, c,
                      100 * (speed / c - 1))};
}

// ------------------------------------------------------------------------------ 7. initiation
// The framework's crack initiation from the bonds the model reports broken: a pass that breaks
// bonds only far from the pre-crack's tip leaves it unset, the first one that breaks a bond of a
// point within a horizon of the tip sets it to that pass's time.
Outcome initiation(const Model& model) {
  Plate p = plate(model, false);
  p.extra = "[[crack]]\nfrom = [0.010, 0.0]\nto = [0.010, 0.006]\n";  // tip at (10, 6) mm
  System S(p.config());
  const auto nearest = [&](double x, double y) {
    size_t best = 0;
    for (size_t i = 0; i < S.n(); ++i)
      if (std::hypot(S.points().x[i] - x, S.points().y[i] - y) < std::hypot(S.points().x[best] - x, S.points().y[best] - y))
        best = i;
    return best;
  };
  const size_t far = nearest(0.017, 0.012), close = nearest(0.0105, 0.0065);
  S.u()[2 * far] = 1e-4;  // a tenth of a spacing: every bond of the point breaks
  const size_t n_far = S.break_bonds(1.0, S.u());
  const bool far_ok = n_far > 0 && !S.counters().initiation_time;
  S.u()[2 * close] = 1e-4;
  const size_t n_close = S.break_bonds(2.0, S.u());
  const bool close_ok = n_close > 0 && S.counters().initiation_time == 2.0;
  return {S.disc().near_tip()[close] && !S.disc().near_tip()[far] && far_ok && close_ok,
          fmt::format("{} bonds broken far from the tip: initiation {}; {} next to it: initiation at t = {}", n_far,
                      far_ok ? "unset" : "set", n_close, S.counters().initiation_time ? *S.counters().initiation_time : -1.0)};
}

struct Check {
  const char* name;
  Outcome (*run)(const Model&);
};
const Check kChecks[] = {{"momentum", momentum}, {"twins", twins},     {"energy", energy_gradient}, {"fused", fused},
                         {"restore", restore},   {"wave", wave},       {"initiation", initiation}};

// ------------------------------------------------------------------------------ the broken copy
// The bond-based model (made from the copy's own `precision` and `simd`) with one defect, picked
// by its `defect` parameter:
//   force:   the force on every other point is 0.1% too large (no longer a pair force, nor an
//            energy gradient)
//   twin:    a break pass leaves one broken bond's twin intact
//   fused:   break_and_accelerate computes the force before breaking
//   restore: the force depends on how many break passes ran, which no set-up can rebuild
//   wave:    wave_speed is 3% high
class BrokenCopy final : public RightHandSide {
public:
  explicit BrokenCopy(const ParamValues& p)
      : defect_(p.string("defect")), inner_(Registry<RightHandSide>::instance().find("bond_based")->make(p)) {}
  void setup(const SetupContext& ctx) override {
    ctx_.emplace(ctx);
    inner_->setup(ctx);
  }
  Capabilities capabilities() const override {
    Capabilities c = inner_->capabilities();
    c.fused_break_force = true;
    c.fused_verlet = false;  // the System then does velocity Verlet's point updates itself
    return c;
  }
  void acceleration(const double* u, double* a) const override {
    inner_->acceleration(u, a);
    if (defect_ == "force")
      for (size_t i = 0; i < ctx_->points.n; i += 2) a[2 * i] *= 1.001, a[2 * i + 1] *= 1.001;
    if (defect_ == "restore")
      for (size_t k = 0; k < 2 * ctx_->points.n; ++k) a[k] *= 1.0 + 1e-12 * static_cast<double>(passes_);
  }
  size_t break_bonds(const double* u) override {
    ++passes_;
    size_t nb = inner_->break_bonds(u);
    if (defect_ == "twin" && nb > 0) {
      BondFamily& B = ctx_->bonds;
      for (size_t k = 0; k < B.size(); ++k)
        if (B.broken[k] && B.twin[k] != BondFamily::kNoTwin && B.twin[k] > k) {
          B.broken[B.twin[k]] = 0;
          inner_->setup(*ctx_);
          --nb;
          break;
        }
    }
    return nb;
  }
  size_t break_and_accelerate(const double* u, double* a) override {
    if (defect_ != "fused") return RightHandSide::break_and_accelerate(u, a);
    acceleration(u, a);
    return break_bonds(u);
  }
  void strain_energy_density(const double* u, double* W) const override { inner_->strain_energy_density(u, W); }
  void stiffness_sum(std::vector<double>& out) const override { inner_->stiffness_sum(out); }
  double wave_speed(double E, double rho) const override {
    return inner_->wave_speed(E, rho) * (defect_ == "wave" ? 1.03 : 1.0);
  }

private:
  std::string defect_;
  std::unique_ptr<RightHandSide> inner_;
  std::optional<SetupContext> ctx_;
  long passes_ = 0;
};

void register_broken_copy() {
  register_builtin_plugins();
  auto& reg = Registry<RightHandSide>::instance();
  if (reg.contains(kBroken)) return;
  std::vector<ParamSpec> params = reg.find("bond_based")->params;  // precision, simd
  ParamSpec defect;
  defect.name = "defect", defect.kind = ParamSpec::Kind::String, defect.default_value = "force";
  defect.doc = "which property to break", defect.choices = {"force", "twin", "fused", "restore", "wave"};
  params.push_back(defect);
  reg.add({kBroken, "the bond-based model with one defect (the conformance suite's own)", "-", std::move(params),
           [](const ParamValues& p) { return std::make_unique<BrokenCopy>(p); }});
}

}  // namespace

TEST_CASE("conformance: every registered right-hand side passes every check of the contract") {
  register_broken_copy();
  size_t models = 0;
  for (const auto& [name, info] : Registry<RightHandSide>::instance().entries()) {
    if (name == kBroken) continue;
    ++models;
    for (const Check& c : kChecks) {
      const Outcome o = c.run({name, ""});
      MESSAGE(fmt::format("{} / {}: {}", name, c.name, o.what));
      CHECK_MESSAGE(o.ok, fmt::format("{} fails {}: {}", name, c.name, o.what));
    }
  }
  CHECK(models >= 2);  // bond_based and state_based at least
}

TEST_CASE("conformance: a broken copy of the bond-based model fails the check aimed at each defect") {
  register_broken_copy();
  const std::pair<const char*, const char*> cases[] = {
      {"force", "momentum"}, {"force", "energy"}, {"twin", "twins"}, {"fused", "fused"}, {"restore", "restore"},
      {"wave", "wave"}};
  for (const auto& [defect, check] : cases) {
    const Check* c = std::find_if(std::begin(kChecks), std::end(kChecks),
                                  [&](const Check& x) { return std::string(x.name) == check; });
    REQUIRE(c != std::end(kChecks));
    const Outcome o = c->run({kBroken, fmt::format("defect = \"{}\"", defect)});
    MESSAGE(fmt::format("defect {} / {}: {}", defect, check, o.what));
    CHECK_MESSAGE(!o.ok, fmt::format("the defect '{}' passed {}", defect, check));
  }
}
