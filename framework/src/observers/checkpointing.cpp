// Restart files (checkpoint.hpp): one every RunOptions::checkpoint_interval seconds of wall time,
// between accepted steps whose state passed the fault check, and a final one when the run is
// interrupted. A checkpoint holds the System's state and counters, the integrator's state, the
// driver's place among the stop times, and what every observer of the run saves: save_checkpoint
// walks the whole list, so no observer can be left out. run.cpp restores them in the same way.
//
// Over P >= 2 MPI ranks (checkpoint.hpp) every rank writes its own file of the same step: the
// interval is looked at every 64 steps, when the ranks agree whether any of them has reached it
// (their clocks differ), as interrupts are agreed (interrupt.cpp) -- with interval 0, at every
// 64th step; each rank drops its files of older steps only once all ranks wrote the new one.
#include <chrono>
#include <filesystem>

#include <fmt/core.h>

#include "observers.hpp"
#include "pdlab/comm.hpp"

namespace pdlab {
namespace {

using Clock = std::chrono::steady_clock;

class CheckpointObserver final : public Observer {
public:
  std::string name() const override { return "checkpoints"; }

  void start(RunContext&) override { last_ = Clock::now(); }

  void step(RunContext& c, long step, double) override {
    const double interval = c.opt.checkpoint_interval;
    if (interval < 0) return;
    const auto due = [&] { return std::chrono::duration<double>(Clock::now() - last_).count() >= interval; };
    if (c.sys.decomp) {  // every rank at the same step
      if (step % kRankAgreementSteps != 0 || (interval > 0 && !comm::any(due()))) return;
    } else if (!due()) {
      return;
    }
    write(c);
    last_ = Clock::now();
  }

  void finish(RunContext& c, RunEnd& end) override {
    if (end.status != "interrupted" || !c.writes_files()) return;
    if (!c.integ.can_checkpoint()) {
      end.message += fmt::format("; {} cannot checkpoint, so the run cannot be resumed", c.cfg.time.integrator);
      return;
    }
    try {
      write(c);
      if (c.sys.decomp)
        end.message += fmt::format("; final checkpoint {} (one file per rank, {} ranks), continue with: mpirun -np {} pdlab run "
                                   "--resume {}", path_, c.sys.decomp->ranks, c.sys.decomp->ranks, c.opt.out_dir);
      else
        end.message += fmt::format("; final checkpoint {}, continue with: pdlab run --resume {}", path_, c.opt.out_dir);
    } catch (const std::exception& e) {
      end.message += fmt::format("; the final checkpoint could not be written: {}", e.what());
    }
  }

private:
  void write(RunContext& c) {
    if (c.sys.decomp) return write_part(c);
    path_ = write_checkpoint(c.opt.out_dir, c.integ.steps(), save_checkpoint(c));
  }
  // Collective: this rank's file; once every rank wrote its own, the older steps' files go. A
  // rank that could not write makes every rank throw (its own message, or the others' note).
  void write_part(RunContext& c) {
    const Decomposition& d = *c.sys.decomp;
    std::string error;
    try {
      path_ = write_checkpoint_part(c.opt.out_dir, c.integ.steps(), save_checkpoint(c), d.rank, d.ranks);
    } catch (const std::exception& e) {
      error = e.what();
    }
    if (comm::any(!error.empty()))
      throw std::runtime_error(error.empty() ? "another rank could not write its checkpoint file" : error);
    prune_checkpoint_parts(c.opt.out_dir, d.rank, d.ranks);
    path_ = (std::filesystem::path(c.opt.out_dir) / kCheckpointDir /
             fmt::format("step_{:012d}.rank*-of-{}.ckpt", c.integ.steps(), d.ranks)).string();
  }
  Clock::time_point last_;
  std::string path_;
};

}  // namespace

Checkpoint save_checkpoint(const RunContext& c) {
  const System& S = c.sys;
  Checkpoint ck;
  auto& m = ck.meta;
  m["version"] = kCheckpointVersion;
  m["source_file"] = c.source_file;
  m["points"] = S.n(), m["directed_bonds"] = S.bonds.size(), m["integrator"] = c.cfg.time.integrator, m["dt"] = c.dt;
  m["step"] = c.integ.steps(), m["time"] = c.integ.time();
  if (S.decomp) m["rank"] = S.decomp->rank, m["ranks"] = S.decomp->ranks;  // its part of the plate: its strip
  nlohmann::json is;
  std::vector<double> ia;
  c.integ.save_state(is, ia);
  m["integrator_state"] = is;
  ck.put("integrator", ia);
  ck.put("state", S.state);
  ck.put("broken", S.bonds.broken);
  m["rhs_evaluations"] = S.rhs_evaluations, m["broken_directed"] = S.broken_directed;
  m["initiation_time"] = json_or_null(S.initiation_time);
  m["stop_index"] = c.stop_index;
  m["wall_time_s"] = c.wall_time();
  m["model_time_s"] = c.model_before + S.model_seconds;
  nlohmann::json obs = nlohmann::json::object();
  for (const Observer* o : c.observers) {
    nlohmann::json j;
    o->save(j, ck, o->name() + "/");
    obs[o->name()] = j;
  }
  m["observers"] = obs;
  return ck;
}

void restore_observers(RunContext& c, const Checkpoint& ck) {
  const auto& obs = ck.meta.at("observers");
  for (Observer* o : c.observers) {
    if (!obs.contains(o->name()))
      throw std::runtime_error(fmt::format("checkpoint: no state of the observer '{}'", o->name()));
    o->restore(obs.at(o->name()), ck, o->name() + "/");
  }
}

std::unique_ptr<Observer> make_checkpoint_observer() { return std::make_unique<CheckpointObserver>(); }

}  // namespace pdlab
