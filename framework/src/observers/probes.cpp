// The probes of a run: every [[probe]] table of the experiment file is a probe of its kind (a
// probe plugin, observer.hpp's Probe; models/probe/), made here and called as observers are.
// Each probe's summary goes into summary.json under probes.<name>, its columns into history.csv
// as probe_<name>_<quantity>, and its saved state into the checkpoint, in the file's order.
#include <fmt/core.h>

#include "pdlab/observer.hpp"

namespace pdlab {
namespace {

class ProbeObserver final : public Observer {
public:
  std::string name() const override { return "probes"; }
  // A probe may follow a crack tip the crack observer measured at the same sample.
  std::vector<std::string> after() const override { return {"cracks"}; }

  void start(RunContext& c) override {
    probes_.clear();
    for (size_t k = 0; k < c.cfg.probes.size(); ++k) {
      const ProbeSpec& spec = c.cfg.probes[k];
      const auto* info = Registry<Probe>::instance().find(spec.kind);
      if (!info) throw std::runtime_error(fmt::format("probe '{}': no probe kind \"{}\"", spec.name, spec.kind));
      probes_.push_back({spec.name, info->make(spec.params)});
      if (c.resumed && k < restored_.size()) probes_.back().probe->restore(restored_[k]);
      probes_.back().probe->start(c);
    }
  }

  void step(RunContext& c, long step, double t) override {
    for (auto& p : probes_) p.probe->step(c, step, t);
  }

  void sample(RunContext& c, const Stop& s) override {
    for (auto& p : probes_) p.probe->sample(c, s);
  }

  void columns(std::vector<HistoryColumn>& cols) override {
    for (auto& p : probes_) {
      std::vector<HistoryColumn> mine;
      p.probe->columns(mine);
      for (auto& col : mine) {
        col.name = "probe_" + p.name + "_" + col.name;
        cols.push_back(std::move(col));
      }
    }
  }

  // Each probe's state, in the file's order.
  void save(nlohmann::json& m, Checkpoint&, const std::string&) const override {
    m = nlohmann::json::array();
    for (const auto& p : probes_) m.push_back(p.probe->save());
  }
  void restore(const nlohmann::json& m, const Checkpoint&, const std::string&) override {
    restored_.clear();
    for (const auto& a : m) restored_.push_back(a);
  }

  void finish(RunContext& c, RunEnd&) override {
    for (auto& p : probes_) p.probe->finish(c);
  }

  void summarize(const RunContext& c, nlohmann::json& s) const override {
    nlohmann::json pj = nlohmann::json::object();
    for (const auto& p : probes_) {
      nlohmann::json mine = nlohmann::json::object();
      p.probe->summarize(c, mine);
      pj[p.name] = std::move(mine);
    }
    s["probes"] = pj;
  }

private:
  struct Hosted {
    std::string name;
    std::unique_ptr<Probe> probe;
  };
  std::vector<Hosted> probes_;
  std::vector<nlohmann::json> restored_;
};

}  // namespace

void register_probes_observer() {
  Registry<Observer>::instance().add({.name = "probes",
                                      .summary = "the [[probe]] tables of the file, each a probe plugin",
                                      .citation = "",
                                      .params = {},
                                      .make = [](const ParamValues&) { return std::make_unique<ProbeObserver>(); },
                                      .check = nullptr,
                                      .in_every_run = true});
}

}  // namespace pdlab
