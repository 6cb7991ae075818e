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

#include <fmt/core.h>

#include "pdlab/observer.hpp"

namespace pdlab {
namespace {

using Clock = std::chrono::steady_clock;

class CheckpointObserver final : public Observer {
public:
  std::string name() const override { return "checkpoints"; }
  Phase phase() const override { return Phase::record; }  // after the fault check, with every observer's step done

  void start(RunContext&) override { last_ = Clock::now(); }

  void step(RunContext& c, long step, double) override {
    const double interval = c.opt.checkpoint_interval;
    if (interval < 0) return;
    const auto due = [&] { return std::chrono::duration<double>(Clock::now() - last_).count() >= interval ? 1 : 0; };
    if (!c.ranks.agree(step, due)) return;  // over MPI ranks: every rank at the same step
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
      end.message += "; final checkpoint " + c.ranks.checkpoint_words(path_, c.opt.out_dir);
    } catch (const std::exception& e) {
      end.message += fmt::format("; the final checkpoint could not be written: {}", e.what());
    }
  }

private:
  void write(RunContext& c) { path_ = c.ranks.write_checkpoint(c.opt.out_dir, c.integ.steps(), save_checkpoint(c)); }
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
  m["points"] = S.n(), m["directed_bonds"] = S.bonds().size(), m["integrator"] = c.cfg.time.integrator, m["dt"] = c.dt;
  m["step"] = c.integ.steps(), m["time"] = c.integ.time();
  c.ranks.describe_part(m);  // over MPI ranks its part of the plate: its strip
  nlohmann::json is;
  std::vector<double> ia;
  c.integ.save_state(is, ia);
  m["integrator_state"] = is;
  ck.put("integrator", ia);
  ck.put("state", S.state().y());
  ck.put("broken", S.bonds().broken);
  m["rhs_evaluations"] = S.counters().rhs_evaluations, m["broken_directed"] = S.counters().broken_directed;
  m["initiation_time"] = json_or_null(S.counters().initiation_time);
  m["stop_index"] = c.stop_index;
  m["wall_time_s"] = c.wall_time();
  m["model_time_s"] = c.model_before + S.counters().model_seconds;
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

void register_checkpoints_observer() {
  Registry<Observer>::instance().add({.name = "checkpoints",
                                      .summary = "restart files every --checkpoint-interval and when interrupted",
                                      .citation = "",
                                      .params = {},
                                      .make = [](const ParamValues&) { return std::make_unique<CheckpointObserver>(); },
                                      .check = nullptr,
                                      .in_every_run = true});
}

}  // namespace pdlab
