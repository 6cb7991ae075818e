// test_mpi_cloud_exchange's program: under mpirun, every rank takes its curve range of a jittered
// cloud renumbered along a Hilbert curve (decomposition.hpp, make_cloud_ranges), fills its owned
// points' values from their global index, and exchange_ghosts fills the ghosts from their owners:
// every held point must then hold its own global index's values, for 2 and then 1 components per
// point (the packed send runs' buffer reused at another size). Exit 0 on every rank, 1 on any
// mismatch.
#include <cmath>
#include <random>
#include <vector>

#include <fmt/core.h>

#include "pdlab/cloud_neighbors.hpp"
#include "pdlab/comm.hpp"
#include "pdlab/decomposition.hpp"

namespace {

pdlab::Points hilbert_cloud(int nx, int ny, double dx) {
  std::mt19937 gen(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::vector<double> x, y;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) x.push_back((i + 0.5 + u(gen)) * dx), y.push_back((j + 0.5 + u(gen)) * dx);
  pdlab::Points P;
  P.on_lattice = false, P.dx = dx, P.n = x.size();
  for (uint32_t k : pdlab::hilbert_order(x, y)) {
    P.x.push_back(x[k]), P.y.push_back(y[k]), P.vol.push_back(dx * dx), P.h.push_back(dx);
    P.rho.push_back(1), P.E.push_back(1), P.G0.push_back(1);
  }
  return P;
}

// Ghosts filled with NaN, owned points with value(global, c); after the exchange, the mismatches.
size_t mismatches(const pdlab::Decomposition& d, size_t comps) {
  const auto value = [](size_t g, size_t c) { return static_cast<double>(g) * (c ? -1.0 : 1.0) + 0.25 * c; };
  std::vector<double> data(comps * d.points(), NAN);
  for (size_t l = d.owned_begin; l < d.owned_end; ++l)
    for (size_t c = 0; c < comps; ++c) data[comps * l + c] = value(d.global_of(l), c);
  pdlab::exchange_ghosts(d, data.data(), comps);
  size_t bad = 0;
  for (size_t l = 0; l < d.held; ++l)
    for (size_t c = 0; c < comps; ++c) bad += data[comps * l + c] != value(d.global_of(l), c);
  return bad;
}

}  // namespace

int main(int argc, char** argv) {
  pdlab::comm::start(&argc, &argv);
  const pdlab::Points P = hilbert_cloud(40, 30, 1e-3);
  const double horizon = 3.015e-3;
  const pdlab::Decomposition d =
      pdlab::make_cloud_ranges(P, pdlab::cloud_bonds_per_point(P, horizon, true),
                               pdlab::cloud_search_radius(P, horizon, true), pdlab::comm::rank(), pdlab::comm::size());
  size_t runs = 0;
  for (size_t k = 1; k < d.sends.size(); ++k) runs += d.sends[k].peer == d.sends[k - 1].peer;
  const size_t bad = mismatches(d, 2) + mismatches(d, 1) + mismatches(d, 2);
  const uint64_t all_bad = pdlab::comm::sum(static_cast<uint64_t>(bad));
  const uint64_t all_runs = pdlab::comm::sum(static_cast<uint64_t>(runs));
  const uint64_t ghosts = pdlab::comm::sum(static_cast<uint64_t>(d.held - d.owned()));
  if (pdlab::comm::root())
    fmt::print("{} ranks: {} ghosts in all, {} extra send runs packed, {} mismatches\n", pdlab::comm::size(), ghosts,
               all_runs, all_bad);
  // More than one rank must have had ghosts and packed runs to exchange, or the test checked nothing.
  const bool ok = all_bad == 0 && (pdlab::comm::size() < 2 || (ghosts > 0 && all_runs > 0));
  pdlab::comm::stop();
  return ok ? 0 : 1;
}
