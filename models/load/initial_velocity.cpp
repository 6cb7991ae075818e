// An initial velocity [m/s] in a box (a projectile, a pre-set motion): every point whose cell
// centre lies in the box starts at t = 0 with the given velocity and moves freely afterwards.
// Its kinetic energy is the run's initial energy (energy.initial), not work.
#include "pdlab/load_helpers.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

class InitialVelocity final : public Load {
public:
  explicit InitialVelocity(const ParamValues& p) : box_(box_of(p, "box")), v_(p.reals("velocity")) {}

  std::vector<uint32_t> select(const SetupContext& c) override {
    std::vector<uint32_t> idx = points_in_box(c.points, box_);
    if (idx.empty()) no_points_selected(c, "box", "no cell centre lies in the box");
    return idx;
  }
  Action at(double) const override { return {}; }
  std::optional<std::array<double, 2>> initial_velocity() const override { return std::array<double, 2>{v_[0], v_[1]}; }

private:
  Box box_;
  std::vector<double> v_;
};

void check(const ParamValues& p, const ExperimentConfig& c, Section& s) { check_box(p, "box", c, s); }

}  // namespace

void register_initial_velocity_load() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {"box", K::Pairs, std::nullopt, "m", "[[x0, y0], [x1, y1]]: the points whose cell centre lies in it", std::nullopt,
       std::nullopt, {}, false, 2},
      {"velocity", K::Reals, std::nullopt, "m/s", "[vx, vy]: the velocity at t = 0", std::nullopt, std::nullopt, {}, false, 2},
  };
  Registry<Load>::instance().add({"initial_velocity", "a velocity at t = 0 in a box, free afterwards (initial energy)",
                                  "an initial condition", std::move(params),
                                  [](const ParamValues& p) { return std::make_unique<InitialVelocity>(p); }, check});
}

}  // namespace pdlab
