// Observers: everything a run does besides stepping, a plugin family (registry.hpp) like the
// loads: one file with a class derived from Observer and its registration, one line in
// models/plugins.def. The driver (run.cpp) advances the integrator from stop time to stop time
// and calls every observer of the run, in the order below, at each of:
//   start    once, before the first step (after a resume: after restore);
//   step     after every accepted step (cheap checks only: probes, work of loads, faults);
//   sample   at every stop time (a history sample, a snapshot, or both);
//   finish   once, however the run ended (close files, add to the message);
//   summarize  its part of summary.json.
// save / restore put everything an observer holds into a checkpoint and back, so that a resumed
// run continues bit for bit: a checkpoint holds every observer's state by construction
// (checkpointing.cpp saves the list). History columns are declared by the observer that computes
// them (columns), once; the history observer writes the header and the rows from that list.
//
// The order of the calls follows from what the observers declare, never from a list: first by
// phase (measurements, then the checks that may stop the run on what they saw, then the records
// that write what all the others hold), then within a phase each after the observers it names in
// after() (their results it reads: the crack observer's summary reads the energy observer's),
// the framework's own before the others, then by name (order_observers).
//
// Observers read the System through RunContext::sys (const) and reach the other ranks of a run
// over MPI only through RunContext::ranks (Ranks below): sums over the owned points, gathers to
// the writer, the value a point's owner holds, agreements every few steps, the run's files of
// fields and checkpoints. On one process each of those is the plain operation, so an observer
// never asks whether the run is decomposed.
#pragma once
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdlab/checkpoint.hpp"
#include "pdlab/comm.hpp"
#include "pdlab/config.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/output.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"

namespace pdlab {

class Observer;

// A stop time of the run and what is taken there.
struct Stop {
  double t = 0;
  bool history = false, snapshot = false;
};

// Over MPI ranks, the steps between the ranks' agreements (Ranks::agree): stop requests
// (interrupt.cpp) and due checkpoints (checkpointing.cpp) are agreed at the same steps, so a stop
// request and a due checkpoint are seen together.
inline constexpr long kRankAgreementSteps = 64;

// The collectives an observer needs, the same calls on one process (where each is the plain
// operation) and over the MPI ranks of a decomposed run (docs/scaling.md). Every call is
// collective (all ranks call it, in the same order) unless it says otherwise.
class Ranks {
public:
  explicit Ranks(const System& s) : sys_(s) {}
  // Not collective: whether this rank writes the run's single outputs (history.csv, summary.json,
  // progress lines, whole-plate measures): rank 0, and the one process of a plain run.
  bool writer() const { return comm::root(); }
  bool any(bool mine) const { return comm::any(mine); }
  double sum(double mine) const { return comm::sum(mine); }
  double max(double mine) const { return comm::max(mine); }
  double min(double mine) const { return comm::min(mine); }
  // sum over the owned points of term(i) (i a local index, as of sys.u()), added in point order
  // from rank to rank: bit for bit the sum one process adds over the whole plate.
  template <class F>
  double sum_owned(F&& term) const {
    const size_t b = sys_.owned_begin(), e = sys_.owned_end();
    return comm::ordered_sum([&](double acc) {
      for (size_t i = b; i < e; ++i) acc += term(i);
      return acc;
    });
  }
  // sum over `points` (local indices of owned points, ascending) of term(i), added in that order
  // from rank to rank: bit for bit the sum one process adds over the same points of the plate.
  // What a measure over a part of the plate (a probe's domain) sums at the cost of its points.
  template <class F>
  double sum_listed(const std::vector<size_t>& points, F&& term) const {
    return comm::ordered_sum([&](double acc) {
      for (size_t i : points) acc += term(i);
      return acc;
    });
  }
  // A per-point array of the held points (`comps` values each, as sys.v()) whose ghosts hold
  // their owners' values: `field` itself on one process; over MPI ranks a copy of it in `buf`
  // with the ghosts' values filled from their owners (what a gradient of the velocity at an owned
  // point next to a strip boundary reads).
  const double* with_ghosts(const double* field, size_t comps, std::vector<double>& buf) const;
  // Per-point values of the owned points (owned_end - owned_begin of them, `comps` each) -> the
  // whole plate's, in grid order, on the writer (empty elsewhere).
  std::vector<double> gather_owned(const std::vector<double>& owned) const { return comm::gather_to_root(owned); }
  // Not collective: the local index of the whole plate's point `grid_index` (System::grid) where
  // this rank owns it, else nullopt.
  std::optional<size_t> owned_index(size_t grid_index) const;
  // The value that one rank (a point's owner) holds, on every rank; nullopt where that rank holds
  // none. The other ranks pass nullopt. Bit for bit the owner's value.
  std::optional<double> from_owner(std::optional<double> mine) const;
  // The ranks agree, every kRankAgreementSteps steps, on the largest of their mine() (an integer
  // >= 0; 0 = nothing to do); at the other steps 0, mine() uncalled. On one process: mine() at
  // every step. What a stop request or a due checkpoint is decided by, at the same step on all.
  int agree(long step, const std::function<int()>& mine) const;
  // A file of per-point fields of the held points (`stem`.h5 and .xmf, output.hpp) in `dir`:
  // one file of the whole plate, written by every rank's part in turn over MPI ranks; `reopen`
  // resumes one (the snapshots a checkpoint recorded).
  class FieldFile;
  std::unique_ptr<FieldFile> open_fields(const std::string& dir, const std::string& stem,
                                         const FieldWriter::Reopen* reopen = nullptr) const;
  // One snapshot `fields` at t in a file of its own (`stem`.h5 in `dir`): nullopt when written, else
  // why not. Over MPI ranks a failure throws instead: a rank cannot go on alone, and the run's
  // main ends every rank.
  std::optional<std::string> write_fields_once(const std::string& dir, const std::string& stem, double t,
                                               const std::vector<FieldData>& fields) const;
  // The run's checkpoint of this step in `out_dir` (checkpoint.hpp): one file, or one file per rank
  // (the older steps' pruned once every rank wrote its own; a rank that failed makes every rank
  // throw). Returns its path (over ranks: the pattern of the files).
  std::string write_checkpoint(const std::string& out_dir, long step, const Checkpoint& ck) const;
  // Not collective: this rank's part of the plate in a checkpoint's metadata (rank, ranks), where
  // the run is decomposed; nothing on one process.
  void describe_part(nlohmann::json& meta) const;
  // Not collective: a checkpoint written at `path` (as write_checkpoint returned it) and how the
  // run in `out_dir` is continued from it, as a message says it.
  std::string checkpoint_words(const std::string& path, const std::string& out_dir) const;

private:
  const System& sys_;
};

class Ranks::FieldFile {
public:
  virtual ~FieldFile() = default;
  virtual void write_snapshot(double t, const std::vector<FieldData>& fields) = 0;
  virtual void close() = 0;
};

// What observers see of the run. Owned by the driver.
struct RunContext {
  RunContext(const ExperimentConfig& c, const RunOptions& o, System& s, Integrator& i)
      : cfg(c), opt(o), sys(s), system(s), integ(i), ranks(s) {}
  const ExperimentConfig& cfg;
  const RunOptions& opt;
  const System& sys;  // what observers read: the points, the state, the energies, the counts
  // The same System, writable, for the framework's observers that take from it what it counts
  // per step (impulse work, the state check) or bring its damage field up to date.
  System& system;
  Integrator& integ;
  Ranks ranks;
  double dt = 0, stable_dt = 0;
  std::string fault_cause;       // the likely cause a fault message names
  std::string source_file;       // the experiment file (across resumes: the first run's)
  bool resumed = false;
  std::string resumed_from;      // the checkpoint's path
  std::vector<Stop> stops;       // every stop time after t0, in order
  size_t stop_index = 0;         // the stop being integrated to (its sample not yet taken)
  std::chrono::steady_clock::time_point t_run0;  // when stepping began
  double wall_before = 0, model_before = 0;      // wall and model time of the runs before a resume
  std::vector<Observer*> observers;              // every observer, in call order
  RunResult* result = nullptr;                   // in-memory results (RunOptions::keep_results)
  bool writes_files() const { return !opt.out_dir.empty(); }
  double wall_time() const;  // wall_before + time since t_run0 [s]
};

// How the run ended; observers' finish() may add to the message (or, on failure, change it).
struct RunEnd {
  std::string status = "completed", message;
  int exit_code = kExitOk;
};

// Thrown by the interrupt observer (SIGINT, SIGTERM, RunOptions::stop_requested).
struct Interrupted {
  int signal;
};

// One column of history.csv: its name, its unit, and its value at the sample just taken
// (nullopt: empty, e.g. no crack tip yet).
struct HistoryColumn {
  std::string name, unit;
  std::function<std::optional<double>()> value;
  int digits = 9;  // significant digits after the point in the written value (%.{digits}e)
  bool integer = false;
};

class Observer {
public:
  virtual ~Observer() = default;
  virtual std::string name() const = 0;  // its registered name, and its key in checkpoints
  // Where it runs among the others (see the top of this file).
  enum class Phase { measure, check, record };
  virtual Phase phase() const { return Phase::measure; }
  // The observers (registered names) whose results it reads: they run before it at every call.
  // Each must be in the run, in this phase or an earlier one.
  virtual std::vector<std::string> after() const { return {}; }
  virtual void start(RunContext&) {}
  virtual void step(RunContext&, long /*step*/, double /*t*/) {}
  virtual void sample(RunContext&, const Stop&) {}
  virtual void columns(std::vector<HistoryColumn>&) {}
  virtual void save(nlohmann::json& /*meta*/, Checkpoint& /*ck*/, const std::string& /*prefix*/) const {}
  virtual void restore(const nlohmann::json& /*meta*/, const Checkpoint& /*ck*/, const std::string& /*prefix*/) {}
  virtual void finish(RunContext&, RunEnd&) {}
  virtual void summarize(const RunContext&, nlohmann::json& /*summary*/) const {}
};

// A probe kind ([[probe]] kind = "<name>", name = "<probe name>"; its other keys are the kind's
// parameters): a measurement at a place of the plate, hosted by the "probes" observer, which
// calls it as an observer is called. Its values go into summary.json as probes.<name>.<key>
// (summarize's `mine`) and into history.csv as probe_<name>_<quantity> [unit] (columns, each
// column named by its quantity only). restore, on a resume, comes before start.
class Probe {
public:
  virtual ~Probe() = default;
  virtual void start(RunContext&) {}
  virtual void step(RunContext&, long /*step*/, double /*t*/) {}
  virtual void sample(RunContext&, const Stop&) {}
  virtual void columns(std::vector<HistoryColumn>&) {}
  virtual nlohmann::json save() const { return nullptr; }
  virtual void restore(const nlohmann::json&) {}
  virtual void finish(RunContext&) {}
  virtual void summarize(const RunContext&, nlohmann::json& /*mine*/) const {}
};

// The checkpoint of a run as it stands (checkpointing.cpp): the System's state and counters, the
// integrator's state, the driver's stop index and every observer's save(). restore_observers
// gives every observer its part back (the driver restores the rest).
inline constexpr int kCheckpointVersion = 2;
Checkpoint save_checkpoint(const RunContext& c);
void restore_observers(RunContext& c, const Checkpoint& ck);

// The observers of a run of `cfg`, in call order: every registered observer that runs in every
// run (PluginInfo::in_every_run: energy account, cracks, probes, the state's fault check,
// interrupts, checkpoints, progress, history rows, field snapshots) and those the file names in
// [observer.<name>] tables, ordered by order_observers.
std::vector<std::unique_ptr<Observer>> make_observers(const ExperimentConfig& cfg, const RunOptions& opt);
// The call order of `obs` (see the top of this file); `framework` says which are the
// framework's own (in every run). Throws std::invalid_argument naming an observer whose after()
// names one not in the list or of a later phase, or a cycle.
std::vector<size_t> order_observers(const std::vector<const Observer*>& obs, const std::vector<bool>& framework);

// JSON null for an empty optional, and back.
inline nlohmann::json json_or_null(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }
inline std::optional<double> opt_of(const nlohmann::json& j) {
  return j.is_null() ? std::nullopt : std::optional<double>(j.get<double>());
}

}  // namespace pdlab
