// The state's fault check after every step: a NaN or Inf in u or v stops the run as unstable,
// naming the step, the time and the likely cause. Integrators that checked the new state on the
// way say so (System::take_state_check); otherwise the state is scanned here.
#include <fmt/core.h>

#include "pdlab/observer.hpp"
#include "pdlab/error.hpp"
#include "pdlab/finite.hpp"

namespace pdlab {
namespace {

class StateGuard final : public Observer {
public:
  std::string name() const override { return "state_guard"; }
  Phase phase() const override { return Phase::check; }

  void step(RunContext& c, long step, double t) override {
    uint32_t bad = 0;
    const System::StateCheck check = c.system.take_state_check();
    if (check == System::StateCheck::unchecked) {
      const double* y = c.sys.state().y().data();
      const long n = static_cast<long>(c.sys.state().y().size());
#pragma omp parallel for schedule(static) reduction(| : bad)
      for (long k = 0; k < n; ++k) bad |= nonfinite_bit(y[k]);
    } else {
      bad = check == System::StateCheck::nonfinite;
    }
    if (c.ranks.any(bad != 0))  // every rank of an MPI run stops at the same step
      throw UnstableError(fmt::format("the state became non-finite (NaN or Inf) at step {}, t = {:.6g} s; likely cause: {}",
                                      step, t, c.fault_cause), step, t);
  }
};

}  // namespace

void register_state_guard_observer() {
  Registry<Observer>::instance().add({.name = "state_guard",
                                      .summary = "stops the run as unstable when u or v becomes NaN or Inf",
                                      .citation = "",
                                      .params = {},
                                      .make = [](const ParamValues&) { return std::make_unique<StateGuard>(); },
                                      .check = nullptr,
                                      .in_every_run = true});
}

}  // namespace pdlab
