// The System's part in a run over MPI ranks (system.hpp, decomposition.hpp, comm.hpp): the
// strips, the loads' points mapped to the held ones, the halo exchange, and the sums of the whole
// plate, each in the order one process takes it, so that results are bit for bit the same on
// any number of ranks.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

#include <fmt/core.h>

#include "pdlab/comm.hpp"
#include "pdlab/error.hpp"
#include "pdlab/neighbors.hpp"
#include "pdlab/system.hpp"

namespace pdlab {

// Under mpirun with two or more ranks: this rank's part of the body built so far (build_grid,
// build_material), the whole plate's kept as Discretization::whole(). A lattice is cut into
// strips of rows; points not on a lattice (numbered along a Hilbert curve) into ranges of that
// order, balanced by their bonds, each rank holding the points within the bond search radius.
void System::decompose() {
  if (comm::size() < 2) return;
  const int ranks = comm::size();
  if (auto refused = decomposition_refusal(cfg_, ranks)) throw *refused;
  Points& points = disc_.points_;
  Points& whole = disc_.whole_;
  std::optional<Decomposition>& decomp = disc_.decomp_;
  const double horizon = disc_.delta_;
  const bool pv = cfg_.discretization.partial_volume;
  const double radius = search_radius(horizon, points.dx, pv);
  const int halo = points.on_lattice ? static_cast<int>(std::floor(radius / points.dx)) : 0;  // rows within the radius
  whole = std::move(points);
  std::vector<int32_t> region = std::move(disc_.region_);
  if (!whole.on_lattice) {
    if (whole.n < static_cast<size_t>(ranks))
      throw InputError(cfg_.file, 0, "geometry.file",
                       fmt::format("expected at least one point per MPI rank: {} ranks, {} points", ranks, whole.n));
    decomp = make_cloud_ranges(whole, cloud_bonds_per_point(whole, horizon, pv), cloud_search_radius(whole, horizon, pv),
                               comm::rank(), ranks);
  } else if (whole.full_grid()) {
    decomp = make_strips(whole.nx, whole.ny, halo, comm::rank(), ranks, anchor_point(whole));
  } else {  // a body's rows, balanced by the bonds of their points (the lattice cells in the radius)
    const Points& G = whole;
    std::vector<size_t> first(static_cast<size_t>(G.ny) + 1, 0);
    for (size_t k = 0; k < G.n; ++k) ++first[static_cast<size_t>(G.row(k)) + 1];
    for (size_t j = 1; j < first.size(); ++j) first[j] += first[j - 1];
    std::vector<std::pair<int, int>> stencil;
    for (int b = -halo; b <= halo; ++b)
      for (int a = -halo; a <= halo; ++a)
        if ((a || b) && partial_volume_factor(std::hypot(a, b) * G.dx, horizon, G.dx, cfg_.discretization.partial_volume) > 0)
          stencil.emplace_back(a, b);
    std::vector<double> bonds(G.n, 0.0);
    for (size_t k = 0; k < G.n; ++k)
      for (const auto& [a, b] : stencil) bonds[k] += G.at(G.col(k) + a, G.row(k) + b) >= 0;
    const std::vector<int> rows = balanced_rows(first, bonds, ranks);
    for (int r = 0; r < ranks; ++r)
      if (first[static_cast<size_t>(rows[static_cast<size_t>(r) + 1])] == first[static_cast<size_t>(rows[static_cast<size_t>(r)])])
        throw InputError(cfg_.file, 0, "discretization.dx",
                         fmt::format("expected at least one point per MPI rank: rank {} of {} gets lattice rows [{}, {}), "
                                     "which hold none; use fewer ranks", r, ranks, rows[static_cast<size_t>(r)],
                                     rows[static_cast<size_t>(r) + 1]));
    decomp = make_strips(first, rows, G.nx, halo, comm::rank(), ranks, anchor_point(whole));
  }
  points = held_points(whole, *decomp);
  disc_.region_.resize(points.n);
  for (size_t i = 0; i < points.n; ++i) disc_.region_[i] = region[decomp->global_of(i)];
}

// The loads selected their points on the whole plate (build_loads): each keeps its held ones,
// in local indices and in the same (ascending) order; the owned counts of every load on every
// rank order the loads' sums (decomposed_load_power).
void System::map_loads_to_local() {
  const Decomposition& d = *disc_.decomp_;
  std::vector<LoadSlot>& loads = loads_;
  grid_load_points_ = load_points_;
  load_points_.clear();
  std::vector<uint64_t> owned(loads.size(), 0);
  for (size_t l = 0; l < loads.size(); ++l) {
    LoadSlot& L = loads[l];
    std::vector<uint32_t> local;
    for (uint32_t g : L.idx)
      if (const auto i = d.held_local(g)) {
        local.push_back(static_cast<uint32_t>(*i));
        owned[l] += d.owns(*i);
      }
    L.idx = std::move(local);
    if (L.prescribed) L.reaction.assign(2 * L.idx.size(), 0.0);  // (the hooks' arrays are sized after this)
    load_points_.insert(load_points_.end(), L.idx.begin(), L.idx.end());
  }
  std::sort(load_points_.begin(), load_points_.end());
  load_points_.erase(std::unique(load_points_.begin(), load_points_.end()), load_points_.end());
  load_owned_ = comm::all_gather(owned);
}

void System::exchange_points(double* data, size_t comps) {
  const auto t0 = std::chrono::steady_clock::now();
  exchange_ghosts(*disc_.decomp_, data, comps);
  counters_.halo_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void System::exchange_halo(double* u) {
  const Decomposition& d = *disc_.decomp_;
  exchange_points(u, 2);
  const auto t0 = std::chrono::steady_clock::now();
  double a[2] = {u[2 * d.anchor_local], u[2 * d.anchor_local + 1]};
  comm::broadcast(a, 2, d.anchor_owner);
  u[2 * d.anchor_local] = a[0], u[2 * d.anchor_local + 1] = a[1];
  counters_.halo_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

namespace {
// terms: every rank's terms, rank after rank, each rank's load after load, counts[r][l] terms
// (count(r, l)). Their sum load after load, each load's over the ranks in order, from `acc`: the
// order of one process's loop over each load's (ascending) points.
template <class Count>
double by_load(const std::vector<double>& terms, int ranks, size_t loads, Count count, double acc) {
  std::vector<size_t> start(static_cast<size_t>(ranks) * loads + 1, 0);
  for (int r = 0; r < ranks; ++r)
    for (size_t l = 0; l < loads; ++l) {
      const size_t k = static_cast<size_t>(r) * loads + l;
      start[k + 1] = start[k] + count(r, l);
    }
  for (size_t l = 0; l < loads; ++l)
    for (int r = 0; r < ranks; ++r) {
      const size_t k = static_cast<size_t>(r) * loads + l;
      for (size_t q = start[k]; q < start[k + 1]; ++q) acc += terms[q];
    }
  return acc;
}
}  // namespace

// load_power's terms of the owned points, gathered on every rank and summed in its order.
double System::decomposed_load_power(double t, const double* vv) const {
  const Decomposition& d = *disc_.decomp_;
  const Points& points = disc_.points_;
  const std::vector<LoadSlot>& loads = loads_;
  power_terms_.clear();
  for (const auto& L : loads) {
    if (L.prescribed) {
      for (size_t q = 0; q < L.idx.size(); ++q)
        if (d.owns(L.idx[q]))
          for (int c = 0; c < 2; ++c) power_terms_.push_back(L.reaction[2 * q + c] * vv[2 * L.idx[q] + c]);
      continue;
    }
    if (L.stores_energy) continue;
    double f = 1;
    const bool force = L.load->force_density(t, view(L, u(), vv), L.a.data(), f);
    for (size_t q = 0; q < L.idx.size(); ++q) {
      const uint32_t i = L.idx[q];
      if (d.owns(i))
        power_terms_.push_back(force ? f * points.vol[i] * (L.a[2 * q] * vv[2 * i] + L.a[2 * q + 1] * vv[2 * i + 1]) : 0.0);
    }
  }
  const std::vector<double> all = comm::all_gather(power_terms_);
  const size_t nl = loads.size();
  return by_load(all, d.ranks, nl, [&](int r, size_t l) {
    const size_t per_point = loads[l].prescribed ? 2 : loads[l].stores_energy ? 0 : 1;
    return static_cast<size_t>(load_owned_[static_cast<size_t>(r) * nl + l]) * per_point;
  }, 0.0);
}

// spring_energy's terms of the owned points, gathered on every rank and summed in its order.
double System::decomposed_spring_energy() const {
  const Decomposition& d = *disc_.decomp_;
  const Points& points = disc_.points_;
  const std::vector<LoadSlot>& loads = loads_;
  power_terms_.clear();
  for (const auto& L : loads) {
    if (!L.stores_energy) continue;
    L.load->energy_density(view(L, u(), v()), L.a.data());
    for (size_t q = 0; q < L.idx.size(); ++q)
      if (d.owns(L.idx[q])) power_terms_.push_back(L.a[q] * points.vol[L.idx[q]]);
  }
  const std::vector<double> all = comm::all_gather(power_terms_);
  const size_t nl = loads.size();
  return by_load(all, d.ranks, nl, [&](int r, size_t l) {
    return loads[l].stores_energy ? static_cast<size_t>(load_owned_[static_cast<size_t>(r) * nl + l]) : size_t{0};
  }, 0.0);
}

// enforce_motion's impulse work of the owned points, added in one process's order.
void System::decomposed_impulse() {
  const std::vector<double> all = comm::all_gather(impulse_terms_);
  impulse_terms_.clear();
  const std::vector<LoadSlot>& loads = loads_;
  const size_t nl = loads.size();
  impulse_work_ = by_load(all, disc_.decomp_->ranks, nl, [&](int r, size_t l) {
    const int comps = (loads[l].prescribed & 1) + (loads[l].prescribed >> 1 & 1);
    return static_cast<size_t>(load_owned_[static_cast<size_t>(r) * nl + l]) * static_cast<size_t>(comps);
  }, impulse_work_);
}

size_t System::total_points() const { return comm::sum(static_cast<uint64_t>(owned_end() - owned_begin())); }
size_t System::total_directed_bonds() const { return comm::sum(static_cast<uint64_t>(bonds().size())); }
size_t System::total_precrack_bonds() const { return comm::sum(static_cast<uint64_t>(disc_.precrack_bonds())); }
size_t System::total_broken_directed() const { return comm::sum(static_cast<uint64_t>(counters_.broken_directed)); }

std::optional<double> System::global_initiation_time() const {
  const double inf = std::numeric_limits<double>::infinity();
  const double t = comm::min(counters_.initiation_time ? *counters_.initiation_time : inf);
  return t < inf ? std::optional<double>(t) : std::nullopt;
}

// The owned points' non-zero damage, gathered on rank 0 by index.
std::vector<double> System::grid_damage() {
  const std::vector<double>& D = damage();
  const std::optional<Decomposition>& decomp = disc_.decomp_;
  if (!decomp) return D;
  std::vector<double> val;
  std::vector<uint64_t> idx;
  for (size_t i = owned_begin(); i < owned_end(); ++i)
    if (D[i] != 0) val.push_back(D[i]), idx.push_back(decomp->global_of(i));
  const std::vector<double> all_val = comm::gather_to_root(val);
  const std::vector<uint64_t> all_idx = comm::gather_to_root(idx);
  if (!comm::root()) return {};
  std::vector<double> G(disc_.whole_.n, 0.0);
  for (size_t k = 0; k < all_idx.size(); ++k) G[all_idx[k]] = all_val[k];
  return G;
}

}  // namespace pdlab
