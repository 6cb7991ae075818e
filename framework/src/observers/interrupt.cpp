// Clean stops: SIGINT and SIGTERM (and RunOptions::stop_requested) end the run after the step in
// progress, once that step's state passed the fault check; the driver then writes an
// "interrupted" summary, and the checkpoint observer a final checkpoint. The handlers are
// installed for the run's duration only. Over MPI ranks the ranks agree every 64 steps whether
// any of them was signalled or asked to stop (stop_requested is called there only), and all stop
// at that step.
#include <csignal>
#include <mutex>

#include "observers.hpp"
#include "pdlab/comm.hpp"

namespace pdlab {
namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

// Runs in one process at once (a study run in-process) share the handlers: the first to start
// installs them, the last to finish puts the previous ones back, and a signal stops them all.
std::mutex g_mutex;
int g_runs = 0;
struct sigaction g_old_int {}, g_old_term {};

class InterruptObserver final : public Observer {
public:
  ~InterruptObserver() override { release(); }
  std::string name() const override { return "interrupt"; }

  void start(RunContext&) override {
    std::lock_guard<std::mutex> g(g_mutex);
    if (g_runs++ == 0) {
      g_stop_signal = 0;
      struct sigaction sa {};
      sa.sa_handler = on_stop_signal;
      sigemptyset(&sa.sa_mask);
      sigaction(SIGINT, &sa, &g_old_int);
      sigaction(SIGTERM, &sa, &g_old_term);
    }
    installed_ = true;
  }

  void step(RunContext& c, long step, double) override {
    if (comm::size() > 1) {  // over MPI ranks: all stop at the same step, seen every 64 steps
      if (step % kRankAgreementSteps != 0) return;
      // A signal on any rank (its number + 1), else a request on any rank (1), else 0.
      const bool requested = c.opt.stop_requested && c.opt.stop_requested();
      const int mine = g_stop_signal ? static_cast<int>(g_stop_signal) + 1 : requested ? 1 : 0;
      const int agreed = comm::max(mine);
      if (agreed) throw Interrupted{agreed - 1};
      return;
    }
    if (g_stop_signal) throw Interrupted{static_cast<int>(g_stop_signal)};
    if (c.opt.stop_requested && c.opt.stop_requested()) throw Interrupted{0};
  }

  void finish(RunContext&, RunEnd&) override { release(); }

private:
  void release() {
    if (!installed_) return;
    std::lock_guard<std::mutex> g(g_mutex);
    if (--g_runs == 0) {
      sigaction(SIGINT, &g_old_int, nullptr);
      sigaction(SIGTERM, &g_old_term, nullptr);
    }
    installed_ = false;
  }
  bool installed_ = false;
};

}  // namespace

std::unique_ptr<Observer> make_interrupt_observer() { return std::make_unique<InterruptObserver>(); }

}  // namespace pdlab
