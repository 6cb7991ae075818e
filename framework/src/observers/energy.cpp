// The energy account and guard: the work done by the loads (trapezoid rule over the steps), the
// kinetic and strain energy and the energy the springs hold (System::spring_energy) at every
// history sample, the energy dissipated (work + initial energy - kinetic - strain - spring: the
// energy broken bonds held, and the integrator's own error), and the
// guard that stops a run whose total energy exceeds energy_bound times what the loads put in
// (a blow-up). The last state that
// passed the guard is kept; an unstable run writes it to last_good.h5.
// A quasi-static run (Integrator::quasi_static: a sequence of equilibria, v = 0 at each) has no
// power to integrate and no dynamic balance to guard: the work of the loads is the integrator's
// own account (Integrator::load_work: the trapezoid rule over the equilibria in displacement),
// and the guard is off.
#include <algorithm>

#include <fmt/core.h>

#include "pdlab/observer.hpp"
#include "pdlab/error.hpp"
#include "pdlab/fields.hpp"
#include "pdlab/output.hpp"

namespace pdlab {
namespace {

class EnergyAccount final : public Observer {
public:
  std::string name() const override { return "energy"; }

  void start(RunContext& c) override {
    if (c.resumed) return;
    const System& S = c.sys;
    K_ = S.kinetic_energy(), U_ = S.strain_energy(), S_ = S.spring_energy();
    const double t0 = c.integ.time();
    last_power_ = S.load_power(t0, S.v()), last_t_ = t0;
    e_floor_ref_ = K_ + U_ + S_;
    good_state_ = S.state().y(), good_t_ = t0, good_step_ = 0;
  }

  void step(RunContext& c, long, double t) override {
    if (c.integ.quasi_static()) return quasi_static_step(c, t);
    const double p = c.sys.load_power(t, c.sys.v());
    work_ += 0.5 * (p + last_power_) * (t - last_t_) + c.system.take_impulse_work();
    last_power_ = p, last_t_ = t;
  }

  void sample(RunContext& c, const Stop& s) override {
    if (!s.history) return;
    const System& S = c.sys;
    K_ = S.kinetic_energy(), U_ = S.strain_energy(), S_ = S.spring_energy();
    // Total energy never exceeds what the loads put in plus the initial energy, in exact arithmetic.
    const double bound = c.cfg.time.energy_bound * std::max({work_ + e_floor_ref_, e_floor_ref_, 1e-30});
    if (K_ + U_ + S_ > bound && !c.integ.quasi_static())
      throw UnstableError(fmt::format("total energy {:.4g} J exceeds {} x the work done by loads plus the initial energy "
                                      "({:.4g} J + {:.4g} J) at step {}, t = {:.6g} s; likely cause: {}",
                                      K_ + U_ + S_, c.cfg.time.energy_bound, work_, e_floor_ref_, c.integ.steps(), s.t,
                                      c.fault_cause),
                          c.integ.steps(), s.t);
    good_state_ = S.state().y(), good_t_ = s.t, good_step_ = c.integ.steps();
  }

  void columns(std::vector<HistoryColumn>& cols) override {
    cols.push_back({"kinetic_energy", "J", [this] { return std::optional<double>(K_); }});
    cols.push_back({"strain_energy", "J", [this] { return std::optional<double>(U_); }});
    cols.push_back({"spring_energy", "J", [this] { return std::optional<double>(S_); }});
    cols.push_back({"external_work", "J", [this] { return std::optional<double>(work_); }});
    cols.push_back({"dissipated", "J", [this] { return std::optional<double>(work_ + e_floor_ref_ - K_ - U_ - S_); }});
  }

  void save(nlohmann::json& m, Checkpoint& ck, const std::string& prefix) const override {
    m = {{"work", work_}, {"last_power", last_power_}, {"last_t", last_t_}, {"e_floor_ref", e_floor_ref_},
         {"good_t", good_t_}, {"good_step", good_step_}, {"K", K_}, {"U", U_}, {"S", S_}};
    ck.put(prefix + "good_state", good_state_);
  }
  void restore(const nlohmann::json& m, const Checkpoint& ck, const std::string& prefix) override {
    work_ = m.at("work").get<double>(), last_power_ = m.at("last_power").get<double>();
    last_t_ = m.at("last_t").get<double>(), e_floor_ref_ = m.at("e_floor_ref").get<double>();
    good_t_ = m.at("good_t").get<double>(), good_step_ = m.at("good_step").get<long>();
    K_ = m.at("K").get<double>(), U_ = m.at("U").get<double>(), S_ = m.value("S", 0.0);
    good_state_ = ck.get<double>(prefix + "good_state");
  }

  // An unstable run: the last good state, for inspection (the files already written hold good
  // data only).
  void finish(RunContext& c, RunEnd& end) override {
    if (end.status != "unstable" || !c.writes_files()) return;
    System& S = c.system;
    std::vector<double> u3, v3;
    vector3(good_state_.data(), S.n(), u3);
    vector3(good_state_.data() + 2 * S.n(), S.n(), v3);
    const std::vector<FieldData> fields = {{"displacement", 3, u3.data(), "m"},
                                           {"velocity", 3, v3.data(), "m/s"},
                                           {"damage", 1, S.damage().data(), "1"}};
    if (const auto failed = c.ranks.write_fields_once(c.opt.out_dir, "last_good", good_t_, fields)) {
      end.message += fmt::format(" (last_good.h5 could not be written: {})", *failed);
      return;
    }
    end.message += fmt::format(" (last good state: t = {:.6g} s, step {}, in last_good.h5)", good_t_, good_step_);
  }

  void summarize(const RunContext& c, nlohmann::json& s) const override {
    const double K = c.sys.kinetic_energy(), U = c.sys.strain_energy(), Sp = c.sys.spring_energy();
    s["energy"] = {{"kinetic", K}, {"strain", U}, {"external_work", work_}, {"initial", e_floor_ref_},
                   {"dissipated", work_ + e_floor_ref_ - K - U - Sp}, {"spring", Sp}};
  }

private:
  // The integrator's own account of the loads' work (Integrator::load_work).
  void quasi_static_step(RunContext& c, double t) {
    c.system.take_impulse_work();  // the prescribed velocities the step sets carry no work here
    work_ = c.integ.load_work().value_or(0.0);
    last_t_ = t;
  }

  double work_ = 0, last_power_ = 0, last_t_ = 0, e_floor_ref_ = 0;  // e_floor_ref_: the initial energy K0 + U0
  double K_ = 0, U_ = 0, S_ = 0;  // at the last sample (S_: the springs' energy)
  std::vector<double> good_state_;
  double good_t_ = 0;
  long good_step_ = 0;
};

}  // namespace

void register_energy_observer() {
  Registry<Observer>::instance().add({.name = "energy",
                                      .summary = "work of the loads, kinetic and strain energy, the energy guard, last_good.h5",
                                      .citation = "",
                                      .params = {},
                                      .make = [](const ParamValues&) { return std::make_unique<EnergyAccount>(); },
                                      .check = nullptr,
                                      .in_every_run = true});
}

}  // namespace pdlab
