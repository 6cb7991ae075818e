// Clean stops: SIGINT and SIGTERM (and RunOptions::stop_requested) end the run after the step in
// progress, once that step's state passed the fault check; the driver then writes an
// "interrupted" summary, and the checkpoint observer a final checkpoint. The handlers are
// installed for the run's duration only.
#include <csignal>

#include "observers.hpp"
#include "pdlab/comm.hpp"

namespace pdlab {
namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

class InterruptObserver final : public Observer {
public:
  ~InterruptObserver() override { release(); }
  std::string name() const override { return "interrupt"; }

  void start(RunContext&) override {
    g_stop_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
    installed_ = true;
  }

  void step(RunContext& c, long step, double) override {
    if (comm::size() > 1) {  // over MPI ranks: all stop at the same step, seen every 64 steps
      if (step % 64 != 0) return;
      const int sig = comm::max(static_cast<int>(g_stop_signal));
      if (sig) throw Interrupted{sig};
      return;
    }
    if (g_stop_signal) throw Interrupted{static_cast<int>(g_stop_signal)};
    if (c.opt.stop_requested && c.opt.stop_requested()) throw Interrupted{0};
  }

  void finish(RunContext&, RunEnd&) override { release(); }

private:
  void release() {
    if (!installed_) return;
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
    installed_ = false;
  }
  struct sigaction old_int_ {}, old_term_ {};
  bool installed_ = false;
};

}  // namespace

std::unique_ptr<Observer> make_interrupt_observer() { return std::make_unique<InterruptObserver>(); }

}  // namespace pdlab
