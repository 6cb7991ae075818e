// System's parts (system.hpp): the discretization's per-point arrays and lattice, the state's
// owned and held views, the counters, and a checkpoint's restore as one call that leaves the
// System as the saved run had it.
#include <doctest/doctest.h>

#include <random>
#include <stdexcept>

#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/system.hpp"

using namespace pdlab;

namespace {

// 12 x 8 cells of 1 mm, a square material region of 4 x 4 cells in one corner, a pre-crack.
const std::string kPlate = R"([experiment]
name = "system_parts"
[geometry]
length = 0.012
width = 0.008
[discretization]
dx = 1.0e-3
m = 3
[material]
gradient = "homogeneous"
E = 8.0e9
rho = 1000.0
G0 = 5.0
[[region]]
name = "corner"
box = [[0.0, 0.0], [0.004, 0.004]]
[[material.region]]
region = "corner"
gradient = "homogeneous"
E = 16.0e9
rho = 2000.0
G0 = 5.0
[[crack]]
from = [0.006, 0.0]
to = [0.006, 0.003]
[[load]]
kind = "velocity"
box = [[0.0, 0.007], [0.012, 0.008]]
velocity = [0.0, 20.0]
[model]
rhs = "bond_based"
[time]
end = 4.0e-7
dt = 2.0e-8
)";

}  // namespace

TEST_CASE("system: the discretization holds per point the spacing, horizon and region; the lattice") {
  register_builtin_plugins();
  const System S(load_experiment_text(kPlate, "system_parts.toml"));
  const Discretization& D = S.disc();
  REQUIRE(D.n() == 96);  // 12 x 8 cells, one point each (model.hpp's grid rule)
  REQUIRE(D.lattice().has_value());
  CHECK(D.lattice()->nx == 12);
  CHECK(D.lattice()->ny == 8);
  CHECK(D.lattice()->full);
  CHECK(D.lattice()->length() == doctest::Approx(0.012));
  const double delta = S.config().discretization.horizon;
  CHECK(delta == doctest::Approx(3.0e-3));  // m dx
  size_t in_corner = 0;
  for (size_t i = 0; i < D.n(); ++i) {
    CHECK(D.spacing()[i] == 1.0e-3);
    CHECK(D.horizon()[i] == delta);
    const bool corner = D.points().x[i] < 0.004 && D.points().y[i] < 0.004;
    CHECK(D.region()[i] == (corner ? 0 : -1));
    CHECK(D.points().E[i] == (corner ? 16.0e9 : 8.0e9));  // the region's law where its id says so
    in_corner += corner;
  }
  CHECK(in_corner == 16);
  CHECK(D.precrack_bonds() > 0);
  CHECK(D.owned().begin == 0);
  CHECK(D.owned().end == D.n());  // one process: every held point is owned
  CHECK(&D.whole() == &D.points());
}

TEST_CASE("system: the state's owned and held views cover the right points") {
  register_builtin_plugins();
  System S(load_experiment_text(kPlate, "system_parts.toml"));
  const State& st = S.state();
  CHECK(st.held() == S.n());
  CHECK(st.y().size() == 4 * S.n());
  CHECK(st.u_held().data() == S.u());
  CHECK(st.v_held().data() == S.v());
  CHECK(st.u_owned().size() == 2 * (S.owned_end() - S.owned_begin()));
  CHECK(st.broken().size() == S.bonds().size());
  size_t cut = 0;
  for (uint8_t b : st.broken()) cut += b;
  CHECK(cut == S.disc().precrack_bonds());  // before any step, the broken flags are the pre-cracks'
  std::vector<uint8_t> wrong(S.bonds().size() + 1, 0);
  CHECK_THROWS_AS(S.set_broken(wrong), std::invalid_argument);
}

TEST_CASE("system: restore gives back the saved state, broken flags and counters; the restart is not counted") {
  register_builtin_plugins();
  const ExperimentConfig cfg = load_experiment_text(kPlate, "system_parts.toml");
  const double dt = *cfg.time.dt;
  System A(cfg);
  auto ia = Registry<Integrator>::instance().find(cfg.time.integrator)->make(cfg.time.params);
  A.apply_initial_velocity(0.0, A.v());
  ia->init(A, 0.0, dt);
  ia->advance_to(10 * dt);
  // Cut a few bonds by hand (twins together), as a run that cracked would have.
  std::vector<uint8_t> broken = A.bonds().broken;
  std::mt19937_64 rng(5);
  for (size_t k = 0; k < broken.size(); ++k)
    if (A.bonds().twin[k] > k && A.bonds().twin[k] != BondFamily::kNoTwin && rng() % 13 == 0)
      broken[k] = broken[A.bonds().twin[k]] = 1;
  A.set_broken(broken);
  const SavedSystem saved{A.state().y(), A.bonds().broken, A.counters().rhs_evaluations + 7, 42, 3.5e-7};

  System B(cfg);
  auto ib = Registry<Integrator>::instance().find(cfg.time.integrator)->make(cfg.time.params);
  long during = -1;
  B.restore(saved, [&] {
    ib->init(B, 10 * dt, dt);  // evaluates a at the restored state
    during = B.counters().rhs_evaluations;
  });
  CHECK(during > 0);  // the restart evaluated ...
  CHECK(B.counters().rhs_evaluations == saved.rhs_evaluations);  // ... and the saved count stands
  CHECK(B.counters().broken_directed == 42);
  CHECK(B.counters().initiation_time == 3.5e-7);
  CHECK(B.state().y() == A.state().y());
  CHECK(B.bonds().broken == A.bonds().broken);
  // The model was set up on the restored bonds: the same force and energy as the run's own.
  std::vector<double> aA(2 * A.n()), aB(2 * B.n()), WA, WB;
  A.acceleration(10 * dt, A.u(), aA.data());
  B.acceleration(10 * dt, B.u(), aB.data());
  CHECK(aA == aB);
  A.strain_energy_density(WA);
  B.strain_energy_density(WB);
  CHECK(WA == WB);
  CHECK(A.damage() == B.damage());
  SavedSystem short_state = saved;
  short_state.y.pop_back();
  CHECK_THROWS_AS(B.restore(short_state), std::runtime_error);
}
