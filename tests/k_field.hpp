// The analytic mode-I field the J-integral checks impose (test_j_integral, test_cloud_lattice_free):
// the Williams / Irwin near-tip displacement of stress intensity K in plane stress (Anderson,
// Fracture Mechanics, table 2.2), u = K / (2 mu) sqrt(r / 2 pi) (cos, sin)(theta / 2) (kappa -
// cos theta), kappa = (3 - nu) / (1 + nu), mu = E / (2 (1 + nu)), about a tip with the crack faces
// at theta = +-pi, set on every point with v = 0; then every probe of the file sampled once.
#pragma once
#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <string>

#include "pdlab/integrator.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/system.hpp"

namespace pdlab::test {

struct KFieldJ {
  double J = 0, area = 0, kinetic = 0;  // J, its area term and its kinetic terms [J/m^2]
  bool valid = false;
};

inline std::map<std::string, KFieldJ> sample_k_field(const ExperimentConfig& cfg, double K, double E, double nu,
                                                     std::array<double, 2> tip) {
  System S(cfg);
  const double mu = E / (2 * (1 + nu)), kappa = (3 - nu) / (1 + nu);
  for (size_t i = 0; i < S.n(); ++i) {
    const double x = S.points().x[i] - tip[0], y = S.points().y[i] - tip[1];
    const double r = std::hypot(x, y), th = std::atan2(y, x);
    const double a = K / (2 * mu) * std::sqrt(r / (2 * std::numbers::pi)) * (kappa - std::cos(th));
    S.u()[2 * i] = a * std::cos(0.5 * th), S.u()[2 * i + 1] = a * std::sin(0.5 * th);
    S.v()[2 * i] = S.v()[2 * i + 1] = 0;
  }
  auto integ = Registry<Integrator>::instance().find(cfg.time.integrator)->make(cfg.time.params);
  RunOptions opt;
  RunContext ctx(cfg, opt, S, *integ);
  std::map<std::string, KFieldJ> out;
  for (const ProbeSpec& p : cfg.probes) {
    auto probe = Registry<Probe>::instance().find(p.kind)->make(p.params);
    probe->start(ctx);
    nlohmann::json j;
    probe->summarize(ctx, j);
    KFieldJ v;
    v.valid = j.at("valid").get<bool>();
    if (v.valid)
      v.J = j.at("J").get<double>(), v.area = j.at("area_term").get<double>(), v.kinetic = j.at("kinetic_terms").get<double>();
    out[p.name] = v;
  }
  return out;
}

}  // namespace pdlab::test
