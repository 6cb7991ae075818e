// A pressure that varies along an edge [Pa] (a blast or contact pressure, a hydrostatic load):
// profile = [[s, p], ...], p(s) piecewise linear in the position s along the edge (measured as a
// traction's span is: x for top/bottom, y for left/right), zero outside [s_first, s_last];
// positive p pushes into the body, along the edge's inward normal. Each point of the edge's outer
// layer carries the pressure integrated over its cell's stretch of the edge, [s - dx/2, s + dx/2],
// times the thickness, as a body force density; so the total force is exactly the profile's
// integral over the edge x thickness, whatever the profile's points. On a point set on no lattice
// (whose layer's cells differ and may overlap along the edge) a point's stretch runs from halfway
// to the layer's previous point along the edge to halfway to its next, the first and last reaching
// half their own spacing beyond: the stretches tile the layer's span. Times the history's factor;
// its work is counted as a traction's is (force x v).
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/core.h>

#include "pdlab/error.hpp"
#include "pdlab/load_helpers.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

using Profile = std::vector<std::array<double, 2>>;
constexpr double kAll = std::numeric_limits<double>::infinity();  // the whole edge

// A layer point's stretch of the edge [lo, hi] on no lattice, found by its reference position.
struct Stretch {
  double x = 0, y = 0, lo = 0, hi = 0;
  bool operator<(const Stretch& o) const { return x < o.x || (x == o.x && y < o.y); }
};

// The stretches of the layer's points (sorted by position, for the look-up).
std::vector<Stretch> stretches(const Points& P, const std::vector<uint32_t>& idx, bool horiz) {
  std::vector<uint32_t> order = idx;
  const auto s = [&](uint32_t i) { return horiz ? P.x[i] : P.y[i]; };
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return s(a) < s(b) || (s(a) == s(b) && a < b); });
  std::vector<Stretch> out;
  for (size_t k = 0; k < order.size(); ++k) {
    const uint32_t i = order[k];
    const double lo = k == 0 ? s(i) - 0.5 * P.spacing(i) : 0.5 * (s(order[k - 1]) + s(i));
    const double hi = k + 1 == order.size() ? s(i) + 0.5 * P.spacing(i) : 0.5 * (s(i) + s(order[k + 1]));
    out.push_back({P.x[i], P.y[i], lo, hi});
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The integral of the piecewise-linear profile over [a, b] (zero outside its range) [Pa m].
double profile_integral(const Profile& P, double a, double b) {
  double sum = 0;
  for (size_t k = 0; k + 1 < P.size(); ++k) {
    const double s0 = P[k][0], s1 = P[k + 1][0], lo = std::max(a, s0), hi = std::min(b, s1);
    if (!(hi > lo)) continue;
    const double slope = (P[k + 1][1] - P[k][1]) / (s1 - s0);
    const double p_lo = P[k][1] + slope * (lo - s0), p_hi = P[k][1] + slope * (hi - s0);
    sum += 0.5 * (p_lo + p_hi) * (hi - lo);
  }
  return sum;
}

class PressureProfile final : public Load {
public:
  explicit PressureProfile(const ParamValues& p)
      : edge_(p.string("edge")), profile_(p.pairs("profile")), history_(history_of(p)) {
    const bool horiz = edge_ == "top" || edge_ == "bottom";
    const double sign = edge_ == "top" || edge_ == "right" ? -1.0 : 1.0;  // the inward normal
    normal_ = horiz ? std::array<double, 2>{0.0, sign} : std::array<double, 2>{sign, 0.0};
  }

  std::vector<uint32_t> select(const SetupContext& c) override {
    std::vector<uint32_t> idx = points_on_edge(c.points, edge_, -kAll, kAll);
    if (idx.empty()) no_points_selected(c, "edge", fmt::format("no outer layer on the {} edge", edge_));
    if (!c.points.on_lattice) stretches_ = stretches(c.points, idx, edge_ == "top" || edge_ == "bottom");
    return idx;
  }

  bool force_density(double t, const PointView& p, double* force, double& factor) const override {
    const bool horiz = edge_ == "top" || edge_ == "bottom";
    const double half = 0.5 * p.points.dx;
    for (size_t q = 0; q < p.idx.size(); ++q) {
      const uint32_t i = p.idx[q];
      const double s = horiz ? p.points.x[i] : p.points.y[i];
      double lo = s - half, hi = s + half;
      if (!stretches_.empty()) {
        const auto it = std::lower_bound(stretches_.begin(), stretches_.end(), Stretch{p.points.x[i], p.points.y[i]});
        if (it != stretches_.end() && it->x == p.points.x[i] && it->y == p.points.y[i]) lo = it->lo, hi = it->hi;
      }
      const double b = profile_integral(profile_, lo, hi) * p.points.thickness / p.points.vol[i];
      force[2 * q] = b * normal_[0], force[2 * q + 1] = b * normal_[1];
    }
    factor = history_.factor(t);
    return true;
  }

private:
  std::string edge_;
  Profile profile_;
  History history_;
  std::array<double, 2> normal_{};
  std::vector<Stretch> stretches_;  // on no lattice: each layer point's stretch
};

void check(const ParamValues& p, const ExperimentConfig& c, Section& s) {
  check_history(p, s);
  const Profile& P = p.pairs("profile");
  const std::string& edge = p.string("edge");
  const double len = edge_length(c, edge), tol = 1e-9 * len;
  if (P.size() < 2) s.fail("profile", "expected at least two [s, p] pairs (s in m along the edge, p in Pa)");
  for (size_t k = 0; k < P.size(); ++k) {
    if (!std::isfinite(P[k][0]) || !std::isfinite(P[k][1]))
      s.fail("profile", fmt::format("expected finite [s, p] pairs, got [{}, {}]", P[k][0], P[k][1]));
    if (P[k][0] < -tol || P[k][0] > len + tol)
      s.fail("profile", fmt::format("expected positions s in [0, {}] m (along the {} edge), got {}", len, edge, P[k][0]));
    if (k > 0 && !(P[k][0] > P[k - 1][0]))
      s.fail("profile", fmt::format("expected strictly increasing positions s, got {} after {}", P[k][0], P[k - 1][0]));
  }
}

}  // namespace

void register_pressure_profile_load() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "edge", .kind = K::String, .doc = "the loaded edge", .choices = {"top", "bottom", "left", "right"}},
      {.name = "profile", .kind = K::Pairs, .unit = "m, Pa",
       .doc = "[[s, p], ...]: the pressure p at position s along the edge, linear between points, zero outside them; "
              "p > 0 pushes into the body",
       .size = 2},
      history_param_spec(),
  };
  Registry<Load>::instance().add({.name = "pressure_profile",
                                  .summary = "a pressure [Pa] varying along an edge, piecewise linear in position",
                                  .citation = "Silling & Askari 2005 (loads as body forces on a boundary layer)",
                                  .params = std::move(params),
                                  .make = [](const ParamValues& p) { return std::make_unique<PressureProfile>(p); },
                                  .check = check});
}

}  // namespace pdlab
