// Traction on an edge segment [Pa] (the paper's impact stress, Sec. 5.1): a force per unit length
// of edge and unit thickness, traction x (b - a) x h in total, shared by the outer layer of points
// of the edge with their position along it in span = [a, b] as one body force density on them
// all (shares in proportion to the points' volumes, equal on equal cells), times the history's
// factor. Given region = "name" instead of an edge: the body's boundary points in the region,
// traction x (boundary length inside it) x h in total.
#include <algorithm>

#include <fmt/core.h>

#include "pdlab/error.hpp"
#include "pdlab/load_helpers.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

class Traction final : public Load {
public:
  explicit Traction(const ParamValues& p)
      : edge_(p.string("edge")), span_(p.reals("span")), traction_(p.reals("traction")), history_(history_of(p)) {}

  std::vector<uint32_t> select(const SetupContext& c) override {
    if (!c.spec.region.empty()) {  // region = "name": the boundary points in it
      double scale = 0;
      std::vector<uint32_t> idx = region_boundary(c, scale);
      b_ = {traction_[0] * scale, traction_[1] * scale};
      return idx;
    }
    const double len = edge_length(c.cfg, edge_);
    const double a = span_.empty() ? 0.0 : span_[0], b = span_.empty() ? len : span_[1];
    std::vector<uint32_t> idx = points_on_edge(c.points, edge_, a, b);
    if (idx.empty())
      no_points_selected(c, c.spec.lines.count("span") ? "span" : "edge",
                         fmt::format("no cell centre of the {} edge lies in [{}, {}] m", edge_, a, b));
    // The layer's volume: n V where its cells are equal (in that form, whose rounding runs on a
    // lattice carry), else the sum of the points' volumes (cut cells, a point set on no lattice).
    double layer = static_cast<double>(idx.size()) * c.points.vol[idx[0]];
    if (std::any_of(idx.begin(), idx.end(), [&](uint32_t i) { return c.points.vol[i] != c.points.vol[idx[0]]; })) {
      layer = 0;
      for (uint32_t i : idx) layer += c.points.vol[i];
    }
    const double per_volume = (b - a) * c.points.thickness / layer;
    b_ = {traction_[0] * per_volume, traction_[1] * per_volume};
    return idx;
  }

  Action at(double t) const override {
    Action act;
    act.force = b_;
    act.factor = history_.factor(t);
    return act;
  }

private:
  std::string edge_;
  std::vector<double> span_, traction_;
  History history_;
  std::array<double, 2> b_{};  // the body force density at factor 1 [N/m^3]
};

void check(const ParamValues& p, const ExperimentConfig& c, Section& s) {
  check_history(p, s);
  if (!s.has("span")) return;
  const auto& sp = p.reals("span");
  if (sp.size() != 2) s.fail("span", fmt::format("expected [a, b] in m (two numbers), got {} numbers", sp.size()));
  const std::string& edge = p.string("edge");
  const double len = edge_length(c, edge), tol = 1e-9 * len;
  if (!(sp[1] > sp[0]) || sp[0] < -tol || sp[1] > len + tol)
    s.fail("span", fmt::format("expected [a, b] with 0 <= a < b <= {} m (along the {} edge), got [{}, {}]", len, edge, sp[0], sp[1]));
}

}  // namespace

void register_traction_load() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "edge", .kind = K::String, .doc = "the loaded edge", .choices = {"top", "bottom", "left", "right"}},
      {.name = "span", .kind = K::Reals, .default_value = "[]", .unit = "m",
       .doc = "[a, b]: the loaded segment, along the edge from its low end (none: the whole edge)"},
      {.name = "traction", .kind = K::Reals, .unit = "Pa", .doc = "[tx, ty]: the traction (force per unit edge area)", .size = 2},
      history_param_spec(),
  };
  Registry<Load>::instance().add({.name = "traction",
                                  .summary = "a traction [Pa] on an edge segment, shared by its outer layer of points",
                                  .citation = "Silling & Askari 2005 (loads as body forces on a boundary layer)",
                                  .params = std::move(params),
                                  .make = [](const ParamValues& p) { return std::make_unique<Traction>(p); },
                                  .check = check});
}

}  // namespace pdlab
