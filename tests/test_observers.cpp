// Observers and probes as plugin families (observer.hpp): the order of the calls follows the
// phases and dependencies the observers declare, and a model's own per-point field (the
// state-based dilatation) is what its definition gives for a homogeneous strain.
#include <doctest/doctest.h>

#include <cmath>
#include <stdexcept>

#include "pdlab/config.hpp"
#include "pdlab/fields.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/system.hpp"
#include "test_util.hpp"

using namespace pdlab;

namespace {

const std::string kPlate = R"([experiment]
name = "observers"
[geometry]
length = 0.013
width = 0.013
[discretization]
dx = 1.0e-3
m = 4
[material]
gradient = "homogeneous"
E = 8.0e9
rho = 1000.0
G0 = 100.0
[model]
rhs = "state_based"
bond = "average"
[time]
end = 1.0e-6
dt = 1.0e-8
)";

// An observer that only declares where it runs.
class Declared final : public Observer {
public:
  Declared(std::string n, Phase p, std::vector<std::string> a) : n_(std::move(n)), p_(p), a_(std::move(a)) {}
  std::string name() const override { return n_; }
  Phase phase() const override { return p_; }
  std::vector<std::string> after() const override { return a_; }

private:
  std::string n_;
  Phase p_;
  std::vector<std::string> a_;
};

std::vector<std::string> ordered(const std::vector<Declared>& obs, const std::vector<bool>& framework) {
  std::vector<const Observer*> v;
  for (const auto& o : obs) v.push_back(&o);
  std::vector<std::string> names;
  for (size_t i : order_observers(v, framework)) names.push_back(obs[i].name());
  return names;
}

}  // namespace

TEST_CASE("observers: every built-in observer comes from the registry, in the order their declarations give") {
  register_builtin_plugins();
  const ExperimentConfig cfg = load_experiment_text(kPlate, "observers.toml");
  std::vector<std::string> names;
  for (const auto& o : make_observers(cfg, RunOptions{})) names.push_back(o->name());
  // Measurements (energy before cracks: the crack summary reads the energy's), checks (the state
  // guard before interrupts), records.
  CHECK(names == std::vector<std::string>{"energy", "cracks", "probes", "state_guard", "interrupt", "checkpoints", "history",
                                          "progress", "snapshots"});
  for (const auto& n : names) CHECK(Registry<Observer>::instance().find(n)->in_every_run);
  CHECK(Registry<Probe>::instance().contains("arrival"));
}

TEST_CASE("observers: declared dependencies order the calls, and bad ones are refused") {
  using P = Observer::Phase;
  // By name, "a" would run first; it reads "b", and "c" reads "a".
  CHECK(ordered({{"a", P::measure, {"b"}}, {"b", P::measure, {}}, {"c", P::measure, {"a"}}}, {false, false, false}) ==
        std::vector<std::string>{"b", "a", "c"});
  // Phases first; within one, the framework's own before the others.
  CHECK(ordered({{"rec", P::record, {}}, {"z", P::measure, {}}, {"chk", P::check, {"z"}}, {"m", P::measure, {}}},
                {false, true, false, false}) == std::vector<std::string>{"z", "m", "chk", "rec"});
  CHECK_THROWS_AS(ordered({{"a", P::measure, {"nobody"}}}, {false}), std::invalid_argument);
  CHECK_THROWS_AS(ordered({{"a", P::measure, {"b"}}, {"b", P::measure, {"a"}}}, {false, false}), std::invalid_argument);
  CHECK_THROWS_AS(ordered({{"a", P::measure, {"r"}}, {"r", P::record, {}}}, {false, false}), std::invalid_argument);
}

TEST_CASE("observers: the state-based dilatation field is tr eps for a homogeneous strain") {
  register_builtin_plugins();
  const ExperimentConfig cfg = load_experiment_text(kPlate, "observers.toml");
  System sys(cfg);
  const std::vector<FieldSpec> fields = run_fields(sys.model().rhs());
  const FieldSpec* dil = nullptr;
  for (const auto& f : fields)
    if (f.name == "dilatation") dil = &f;
  REQUIRE(dil != nullptr);
  CHECK(dil->unit == "1");
  const double xc = 0.0065, yc = 0.0065;
  // An isotropic stretch eps: every bond's extension is eps |xi|, so theta = (2/m) sum w |xi|^2
  // eps beta V = 2 eps at every point (m = sum w |xi|^2 beta V), to round-off.
  const double eps = 1e-4;
  for (size_t i = 0; i < sys.n(); ++i) {
    sys.u()[2 * i] = eps * (sys.points().x[i] - xc);
    sys.u()[2 * i + 1] = eps * (sys.points().y[i] - yc);
  }
  std::vector<double> theta;
  dil->compute(sys, theta);
  REQUIRE(theta.size() == sys.n());
  for (size_t i = 0; i < sys.n(); ++i) CHECK(theta[i] == doctest::Approx(2 * eps).epsilon(1e-9));
  // A uniaxial strain exx: theta = tr eps = exx at a point whose family is whole and symmetric
  // (the centre), to the bond extensions' second order in exx (a relative 1e-4 here).
  for (size_t i = 0; i < sys.n(); ++i) {
    sys.u()[2 * i] = eps * (sys.points().x[i] - xc);
    sys.u()[2 * i + 1] = 0;
  }
  dil->compute(sys, theta);
  CHECK(theta[sys.points().index(6, 6)] == doctest::Approx(eps).epsilon(1e-3));
}
