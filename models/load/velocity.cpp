// Prescribed velocity [m/s] in a box (a driven edge, an impactor held at its speed): every point
// whose cell centre lies in the box moves with v(t) = velocity x factor(t) in both components,
// u(t) = velocity x int_0^t factor (the points start at rest in place). The reaction that holds
// the points on this path does work, which the run counts (System::load_power).
#include "pdlab/load_helpers.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

class Velocity final : public Load {
public:
  explicit Velocity(const ParamValues& p) : box_(box_of(p, "box")), v_(p.reals("velocity")), history_(history_of(p)) {}

  std::vector<uint32_t> select(const SetupContext& c) override {
    std::vector<uint32_t> idx = points_in_box(c.points, box_);
    if (idx.empty()) no_points_selected(c, "box", "no cell centre lies in the box");
    return idx;
  }

  Action at(double t) const override {
    Action a;
    const double f = history_.factor(t), r = history_.rate(t), i = history_.integral(t);
    for (int c = 0; c < 2; ++c) a.u[c] = v_[c] * i, a.v[c] = v_[c] * f, a.a[c] = v_[c] * r;
    return a;
  }
  uint8_t prescribed() const override { return 3; }
  std::vector<double> breakpoints() const override { return history_.corners(); }

private:
  Box box_;
  std::vector<double> v_;
  History history_;
};

void check(const ParamValues& p, const ExperimentConfig& c, Section& s) {
  check_box(p, "box", c, s);
  check_history(p, s);
}

}  // namespace

void register_velocity_load() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {"box", K::Pairs, std::nullopt, "m", "[[x0, y0], [x1, y1]]: the points whose cell centre lies in it", std::nullopt,
       std::nullopt, {}, false, 2},
      {"velocity", K::Reals, std::nullopt, "m/s", "[vx, vy]: the prescribed velocity at factor 1", std::nullopt,
       std::nullopt, {}, false, 2},
      history_param_spec(),
  };
  Registry<Load>::instance().add({"velocity", "prescribed velocity x history in a box (both components; work counted)",
                                  "a kinematic boundary condition (e.g. Silling 2003's Kalthoff-Winkler impact)",
                                  std::move(params), [](const ParamValues& p) { return std::make_unique<Velocity>(p); }, check});
}

}  // namespace pdlab
