// Momentum observer: the plate's linear momentum P = sum_i rho_i V_i v_i [kg m/s] at every
// history sample, in the components its parameter names. By Newton's second law P changes only
// by the impulse of the external forces (the internal bond forces cancel in pairs), so it checks
// the loads and the integrator. history.csv: momentum_x [kg m/s], momentum_y [kg m/s];
// summary.json: momentum.x, momentum.y at the end. The docs/plugins.md walkthrough for an
// observer: it runs where the experiment file has its table [observer.momentum].
#include <array>
#include <memory>

#include "pdlab/observer.hpp"

namespace pdlab {
namespace {

class Momentum final : public Observer {
public:
  explicit Momentum(const std::vector<std::string>& components) {
    for (const auto& c : components) wanted_[c == "x" ? 0 : 1] = true;
  }
  std::string name() const override { return "momentum"; }

  void start(RunContext& c) override { measure(c); }
  void sample(RunContext& c, const Stop& s) override {
    if (s.history) measure(c);
  }
  void columns(std::vector<HistoryColumn>& cols) override {
    for (int d = 0; d < 2; ++d)
      if (wanted_[d])
        cols.push_back({d == 0 ? "momentum_x" : "momentum_y", "kg m/s", [this, d] { return std::optional<double>(P_[d]); }});
  }
  // Nothing to save: P is measured afresh at every sample, and at the start of a resumed run.
  void summarize(const RunContext& c, nlohmann::json& s) const override {
    nlohmann::json m = nlohmann::json::object();
    for (int d = 0; d < 2; ++d)
      if (wanted_[d]) m[d == 0 ? "x" : "y"] = momentum(c, d);
    s["momentum"] = m;
  }

private:
  // Over the owned points, in point order from rank to rank: the same sum on any rank count.
  static double momentum(const RunContext& c, int d) {
    const Points& P = c.sys.points();
    const double* v = c.sys.v();
    return c.ranks.sum_owned([&](size_t i) { return P.rho[i] * P.vol[i] * v[2 * i + d]; });
  }
  void measure(const RunContext& c) {
    for (int d = 0; d < 2; ++d) P_[d] = wanted_[d] ? momentum(c, d) : 0.0;
  }

  std::array<bool, 2> wanted_{};
  std::array<double, 2> P_{};
};

}  // namespace

void register_momentum_observer() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {"components", K::Strings, "[\"x\", \"y\"]", "", "the components of P to record", std::nullopt, std::nullopt,
       {"x", "y"}},
  };
  Registry<Observer>::instance().add({"momentum", "the plate's linear momentum sum rho V v at every history sample",
                                      "Newton's second law: dP/dt = the external forces", std::move(params),
                                      [](const ParamValues& p) { return std::make_unique<Momentum>(p.string_list("components")); }});
}

}  // namespace pdlab
