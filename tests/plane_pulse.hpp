// The plane-pulse arrival measurement the wave-speed checks share (a traction step on one edge,
// two rows of probe points at known depths): the half-plateau arrival at each row.
#pragma once
#include <array>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "pdlab/integrator.hpp"
#include "pdlab/params.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/system.hpp"

namespace pdlab::test {

// The mean v_y over a row of probe points [m/s].
inline double mean_vy(const System& sys, const std::vector<uint32_t>& row) {
  double s = 0;
  for (uint32_t i : row) s += sys.v()[2 * i + 1];
  return s / static_cast<double>(row.size());
}

// Integrates sys with velocity Verlet at half its stable step from 0 to t_end and returns, per row
// of `probe`, the time its mean v_y first reaches plateau / 2, interpolated linearly between the
// steps on either side; -1 where it never does.
inline std::array<double, 2> half_plateau_arrivals(System& sys, const std::vector<uint32_t> (&probe)[2], double plateau,
                                                   double t_end) {
  std::array<double, 2> arrival = {-1, -1};
  double prev_t = 0, prev_v[2] = {0, 0};
  sys.set_after_step([&](long, double t, const double*, const double*) {
    for (int r = 0; r < 2; ++r) {
      const double v = mean_vy(sys, probe[r]);
      if (arrival[r] < 0 && v >= 0.5 * plateau)
        arrival[r] = prev_t + (t - prev_t) * (0.5 * plateau - prev_v[r]) / (v - prev_v[r]);
      prev_v[r] = v;
    }
    prev_t = t;
  });
  const auto* info = Registry<Integrator>::instance().find("velocity_verlet");
  if (!info) throw std::runtime_error("plane pulse: velocity_verlet is not registered");
  auto vv = info->make(default_params(info->params));
  vv->init(sys, 0.0, 0.5 * sys.stable_dt());
  vv->advance_to(t_end);
  sys.set_after_step(nullptr);
  return arrival;
}

}  // namespace pdlab::test
