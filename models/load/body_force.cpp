// A body force density [N/m^3] in a box (gravity, an inertial load): every point whose cell centre
// lies in the box carries force x factor(t) per unit volume.
#include "pdlab/load_helpers.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

class BodyForce final : public Load {
public:
  explicit BodyForce(const ParamValues& p) : box_(box_of(p, "box")), b_(p.reals("force")), history_(history_of(p)) {}

  std::vector<uint32_t> select(const SetupContext& c) override {
    std::vector<uint32_t> idx = points_in_box(c.points, box_);
    if (idx.empty()) no_points_selected(c, "box", "no cell centre lies in the box");
    return idx;
  }
  Action at(double t) const override {
    Action a;
    a.force = {b_[0], b_[1]};
    a.factor = history_.factor(t);
    return a;
  }

private:
  Box box_;
  std::vector<double> b_;
  History history_;
};

void check(const ParamValues& p, const ExperimentConfig& c, Section& s) {
  check_box(p, "box", c, s);
  check_history(p, s);
}

}  // namespace

void register_body_force_load() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {"box", K::Pairs, std::nullopt, "m", "[[x0, y0], [x1, y1]]: the points whose cell centre lies in it", std::nullopt,
       std::nullopt, {}, false, 2},
      {"force", K::Reals, std::nullopt, "N/m^3", "[bx, by]: the body force density at factor 1", std::nullopt,
       std::nullopt, {}, false, 2},
      history_param_spec(),
  };
  Registry<Load>::instance().add({"body_force", "a body force density [N/m^3] x history in a box",
                                  "Silling 2000, eq. of motion's b", std::move(params),
                                  [](const ParamValues& p) { return std::make_unique<BodyForce>(p); }, check});
}

}  // namespace pdlab
