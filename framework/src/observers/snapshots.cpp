// Field snapshots: at every snapshot time, the requested output.fields (fields.hpp) into
// fields.h5 with its XDMF index fields.xmf (output.hpp), or into RunResult with keep_results.
// A snapshot at t = 0 is taken at the start. On resume, fields.h5 is reopened and cut back to the
// snapshots the checkpoint had written.
#include <filesystem>

#include <fmt/core.h>

#include "pdlab/observer.hpp"
#include "pdlab/fields.hpp"
#include "pdlab/output.hpp"

namespace pdlab {
namespace {

class SnapshotObserver final : public Observer {
public:
  std::string name() const override { return "snapshots"; }
  Phase phase() const override { return Phase::record; }

  void start(RunContext& c) override {
    const auto& out = c.cfg.output;
    keep_ = c.result && (c.opt.keep_results || !c.writes_files());
    if (out.snapshots.empty() || out.fields.empty()) return;
    specs_.clear();
    const std::vector<FieldSpec> all = run_fields(c.sys.model().rhs());  // the framework's and the model's
    for (const auto& f : out.fields)
      for (const auto& spec : all)
        if (spec.name == f) specs_.push_back(spec);
    FieldWriter::Reopen ro;  // resuming: the snapshots the checkpoint had written
    ro.times = times_;
    for (const FieldSpec& f : specs_) ro.fields.push_back({f.name, f.components});
    if (c.writes_files()) file_ = c.ranks.open_fields(c.opt.out_dir, "fields", c.resumed ? &ro : nullptr);
    if (keep_) {
      const Points& P = c.sys.points();
      c.result->coordinates.resize(2 * c.sys.n());
      c.result->spacing.resize(c.sys.n());
      c.result->area.resize(c.sys.n());
      for (size_t i = 0; i < c.sys.n(); ++i) {
        c.result->coordinates[2 * i] = P.x[i], c.result->coordinates[2 * i + 1] = P.y[i];
        c.result->spacing[i] = P.spacing(i), c.result->area[i] = P.vol[i] / P.thickness;
      }
    }
    if (!c.resumed && out.snapshots.front() <= 0) take(c, c.integ.time());
  }

  void sample(RunContext& c, const Stop& s) override {
    if (s.snapshot && !specs_.empty()) take(c, s.t);
  }

  void save(nlohmann::json& m, Checkpoint&, const std::string&) const override { m = {{"times", times_}}; }
  void restore(const nlohmann::json& m, const Checkpoint&, const std::string&) override {
    times_ = m.at("times").get<std::vector<double>>();
  }

  void finish(RunContext&, RunEnd&) override {
    if (file_) file_->close();
  }

private:
  void take(RunContext& c, double t) {
    bufs_.resize(specs_.size());
    std::vector<FieldData> data;
    for (size_t k = 0; k < specs_.size(); ++k) {
      specs_[k].compute(c.system, bufs_[k]);
      data.push_back({specs_[k].name, specs_[k].components, bufs_[k].data(), specs_[k].unit});
    }
    if (file_) {
      try {
        file_->write_snapshot(t, data);
      } catch (const std::exception& e) {
        throw std::runtime_error(fmt::format("cannot write snapshot {} (t = {:.6g} s): {}", times_.size(), t, e.what()));
      }
    }
    if (keep_) {
      RunResult::Snapshot snap;
      snap.time = t;
      for (size_t k = 0; k < specs_.size(); ++k) snap.fields[specs_[k].name] = bufs_[k];
      c.result->snapshots.push_back(std::move(snap));
    }
    times_.push_back(t);
  }

  std::vector<FieldSpec> specs_;
  std::vector<std::vector<double>> bufs_;
  std::unique_ptr<Ranks::FieldFile> file_;  // fields.h5, where the run writes files
  std::vector<double> times_;  // snapshots taken so far (checkpoints record them)
  bool keep_ = false;
};

}  // namespace

void register_snapshots_observer() {
  Registry<Observer>::instance().add({.name = "snapshots",
                                      .summary = "fields.h5 / fields.xmf: output.fields at output.snapshots",
                                      .citation = "",
                                      .params = {},
                                      .make = [](const ParamValues&) { return std::make_unique<SnapshotObserver>(); },
                                      .check = nullptr,
                                      .in_every_run = true});
}

}  // namespace pdlab
