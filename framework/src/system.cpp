// Set-up of the discretised plate (grid, bond family, pre-cracks, loads) and the per-step
// operations integrators call (system.hpp).
#include "pdlab/system.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/core.h>

#include "pdlab/comm.hpp"
#include "pdlab/error.hpp"
#include "pdlab/finite.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/neighbors.hpp"
#include "pdlab/cloud_neighbors.hpp"
#include "pdlab/cracks.hpp"
#include "pdlab/point_source.hpp"
#include "pdlab/shapes.hpp"

namespace pdlab {

// A plugin by name. A plugin's own refusal of its parameters (an InputError without a file) is
// given the experiment file's name, so that the CLI prints it as one line naming both.
template <class Base>
static std::unique_ptr<Base> make_plugin(const std::string& name, const ParamValues& params, const std::string& file) {
  const auto* info = Registry<Base>::instance().find(name);
  if (!info) throw InputError(file, 0, name, "unknown plugin");
  try {
    return info->make(params);
  } catch (const InputError& e) {
    if (!e.file().empty()) throw;
    throw InputError(file, e.line(), e.key(), e.message());
  }
}

// Rows of the cell-centred lattice (build_lattice, shapes.cpp).
static int grid_rows(const ExperimentConfig& cfg) {
  const double rows = cfg.geometry.width / cfg.discretization.dx;
  const bool cut = cfg.discretization.cut_volume;
  return std::max(1, static_cast<int>(cut ? std::ceil(rows - 1e-9) : std::lround(rows)));
}

std::optional<InputError> decomposition_refusal(const ExperimentConfig& cfg, int ranks) {
  if (!make_plugin<Integrator>(cfg.time.integrator, cfg.time.params, cfg.file)->can_decompose())
    return InputError(cfg.file, 0, "time.integrator",
                      fmt::format("expected an integrator that runs over MPI ranks (velocity_verlet, arkode) in a run over {} "
                                  "ranks ('{}' runs on one process only)", ranks, cfg.time.integrator));
  const RightHandSide::Capabilities caps = make_plugin<RightHandSide>(cfg.model.rhs, cfg.model.rhs_params, cfg.file)->capabilities();
  if (caps.precompute && !caps.decomposes_precompute)  // its pass would read stale ghosts
    return InputError(cfg.file, 0, "model.rhs",
                      fmt::format("expected a model that runs over MPI ranks ('{}' has a precompute pass that does not fill "
                                  "its ghosts: RightHandSide::SetupContext::fill_ghosts)", cfg.model.rhs));
  if (cfg.geometry.from_points()) {  // ranges of its curve order (decomposition.hpp): a point per rank
    if (const size_t n = cfg.geometry.cloud->size(); static_cast<size_t>(ranks) > n)
      return InputError(cfg.file, 0, "geometry.file",
                        fmt::format("expected at least one point per MPI rank: {} ranks, {} points", ranks, n));
    return std::nullopt;
  }
  if (const int rows = grid_rows(cfg); ranks > rows)
    return InputError(cfg.file, 0, "discretization.dx",
                      fmt::format("expected at least one grid row per MPI rank: {} ranks, {} rows", ranks, rows));
  return std::nullopt;
}

static double point_segment_distance(double px, double py, double ax, double ay, double bx, double by) {
  const double vx = bx - ax, vy = by - ay;
  const double l2 = vx * vx + vy * vy;
  double t = l2 > 0 ? ((px - ax) * vx + (py - ay) * vy) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double cx = ax + t * vx - px, cy = ay + t * vy - py;
  return std::sqrt(cx * cx + cy * cy);
}

namespace {
// Adds the wall time of its scope to a counter.
struct ScopeTimer {
  double& total;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  ~ScopeTimer() { total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};
}  // namespace

System::System(const ExperimentConfig& cfg) : cfg_(cfg) {
  register_builtin_plugins();
  disc_.delta_ = cfg.discretization.horizon;
  build_grid();
  build_material();
  decompose();  // one rank's part of the plate under mpirun (system_decomposed.cpp)
  const size_t n = disc_.points_.n;
  if (disc_.points_.h.empty())
    disc_.spacing_.assign(n, disc_.points_.dx);
  else
    disc_.spacing_ = disc_.points_.h;
  disc_.horizon_.assign(n, disc_.delta_);
  build_bonds();
  cut_precracks();
  mark_unbreakable();
  setup_model();
  build_loads();
  state_.y_.assign(4 * n, 0.0);
  state_.held_ = n;
  state_.owned_ = disc_.owned();
  state_.broken_ = &disc_.bonds_.broken;
  energy_W_.assign(n, 0.0);
  disc_.bonds_.row_broke.assign(n, 1);  // damage_ is counted from scratch at its first use
  tip_broken_ = tip_rows_broken();
}

// The body's cell-centred lattice (model.hpp, shapes.hpp), or the points of its mesh or point
// file, in the Hilbert order the experiment was read with (config.hpp), on no lattice.
void System::build_grid() {
  Points& P = disc_.points_;
  if (const auto& cloud = cfg_.geometry.cloud) {
    const PointCloud& c = *cloud;
    P.n = c.size();
    P.on_lattice = false;
    P.nx = P.ny = 0;
    P.dx = cfg_.discretization.dx;
    P.thickness = cfg_.geometry.thickness;
    P.x0 = cfg_.geometry.bounds.x0, P.y0 = cfg_.geometry.bounds.y0;
    P.x = c.x, P.y = c.y;
    P.vol.resize(P.n), P.h.resize(P.n);
    for (size_t k = 0; k < P.n; ++k) P.vol[k] = c.area[k] * P.thickness, P.h[k] = std::sqrt(c.area[k]);
    P.rho.resize(P.n), P.E.resize(P.n), P.G0.resize(P.n);
    disc_.lattice_.reset();
    return;
  }
  build_lattice(cfg_, P);
  P.rho.resize(P.n), P.E.resize(P.n), P.G0.resize(P.n);
  disc_.lattice_ = Lattice{P.nx, P.ny, P.dx, P.x0, P.y0, P.full_grid()};
}

// [material] over the lattice's extent from its corner, and each [[material.region]] over its
// region's bounding box; each point's region is the last material region holding it.
void System::build_material() {
  Points& P = disc_.points_;
  std::unique_ptr<MaterialField>& material = model_.material_;
  const int axis = cfg_.material.axis == "x" ? 0 : 1;
  // A lattice's extent is its cells' (nx dx); a point set's, the box its cells span.
  const double extent = !P.on_lattice ? (axis == 0 ? cfg_.geometry.length : cfg_.geometry.width) : axis == 0 ? P.nx * P.dx : P.ny * P.dx;
  material = std::make_unique<MaterialField>(make_plugin<GradientLaw>(cfg_.material.gradient, cfg_.material.params, cfg_.file),
                                             axis, extent, cfg_.material.from, cfg_.material.to, axis == 0 ? P.x0 : P.y0);
  if (!cfg_.material.regions.empty()) {
    for (const auto& r : cfg_.material.regions) {
      std::unique_ptr<Shape> where = region_shape(cfg_, r.region);
      const Box b = where->bounds();
      const int ax = r.axis == "x" ? 0 : 1;
      material->add_region(std::move(where), make_plugin<GradientLaw>(r.gradient, r.params, cfg_.file), ax,
                           ax == 0 ? b.x0 : b.y0, ax == 0 ? b.x1 - b.x0 : b.y1 - b.y0, r.from, r.to);
    }
  }
  disc_.region_.assign(P.n, -1);
  const PointCloud* cloud = cfg_.geometry.cloud.get();
  for (size_t k = 0; k < P.n; ++k) {
    disc_.region_[k] = material->region_at(P.x[k], P.y[k]);
    MaterialProps m = material->at(P.x[k], P.y[k]);
    if (cloud && !cloud->E.empty()) m.E = cloud->E[k];  // a point file's own values win over the laws
    if (cloud && !cloud->rho.empty()) m.rho = cloud->rho[k];
    if (cloud && !cloud->G0.empty()) m.G0 = cloud->G0[k];
    P.E[k] = m.E, P.rho[k] = m.rho, P.G0[k] = m.G0;
    if (!(m.E > 0 && m.rho > 0 && m.G0 > 0 && std::isfinite(m.E + m.rho + m.G0)))
      throw InputError(cfg_.file, 0, "material.gradient",
                       fmt::format("the gradient law gives a non-positive or non-finite property at "
                                   "({:.4g}, {:.4g}) m: E = {}, rho = {}, G0 = {}", P.x[k], P.y[k], m.E, m.rho, m.G0));
  }
}

// The family of every point within the horizon (cell list), its partial volumes, and the twins.
void System::build_bonds() {
  const Points& P = disc_.points_;
  const double horizon = disc_.delta_;
  const std::optional<Decomposition>& decomp = disc_.decomp_;
  const bool pv = cfg_.discretization.partial_volume;
  // A point set on no lattice: its pairs within d + (h_i + h_j) / 2, the partial volume over the
  // pair's mean side (cloud_neighbors.hpp); on a lattice h_i = h_j = dx and both rules agree.
  Families fam = P.on_lattice ? cell_list_families(P.x, P.y, search_radius(horizon, P.dx, pv))
                              : cloud_families(P.x, P.y, P.h, horizon, pv);
  BondFamily& B = disc_.bonds_;
  B.offset.assign(P.n + 1, 0);
  for (size_t i = 0; i < P.n; ++i) {
    if (decomp && !decomp->owns(i)) {  // a ghost: no family of its own
      B.offset[i + 1] = static_cast<uint32_t>(B.nbr.size());
      continue;
    }
    for (uint32_t k = fam.offset[i]; k < fam.offset[i + 1]; ++k) {
      const uint32_t j = fam.nbr[k];
      const double r = std::hypot(P.x[j] - P.x[i], P.y[j] - P.y[i]);
      const double beta = P.on_lattice ? partial_volume_factor(r, horizon, P.dx, pv) : cloud_partial_volume(r, horizon, P.h[i], P.h[j], pv);
      if (beta <= 0) continue;
      B.nbr.push_back(j);
      B.len.push_back(r);
      B.beta.push_back(beta);
      B.wv.push_back(beta * P.vol[j]);
    }
    B.offset[i + 1] = static_cast<uint32_t>(B.nbr.size());
  }
  const size_t nb = B.size();
  B.twin.resize(nb);
  for (size_t i = 0; i < P.n; ++i)
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      const uint32_t j = B.nbr[k];
      auto first = B.nbr.begin() + B.offset[j], last = B.nbr.begin() + B.offset[j + 1];
      auto it = std::lower_bound(first, last, static_cast<uint32_t>(i));
      B.twin[k] = it != last && *it == i ? static_cast<uint32_t>(it - B.nbr.begin()) : BondFamily::kNoTwin;
    }
  B.broken.assign(nb, 0);
  B.breakable.assign(nb, 1);
}

// Pre-cracks: every bond whose reference line crosses a segment is removed; points within a
// horizon of a crack tip and points next to a crack are marked.
void System::cut_precracks() {
  const Points& P = disc_.points_;
  BondFamily& B = disc_.bonds_;
  const double horizon = disc_.delta_;
  std::vector<uint8_t>& near_tip = disc_.near_tip_;
  std::vector<uint8_t>& crack_seed = disc_.crack_seed_;
  size_t& precrack_bonds = disc_.precrack_bonds_;
  near_tip.assign(P.n, 0);
  crack_seed.assign(P.n, 0);
  for (const auto& c : cfg_.cracks) {
    // Each pair is tested once (i < j) and removed with its twin: where a crack end lies on a
    // bond line, the crossing test's round-off depends on the bond's direction, and testing both
    // directions could remove i -> j but keep j -> i (unbalanced forces). A bond whose twin is
    // not held (decomposition.hpp) is tested alone, in the same direction, from its lower end.
    for (size_t i = 0; i < P.n; ++i)
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
        const uint32_t j = B.nbr[k], tw = B.twin[k];
        const size_t lo = std::min<size_t>(i, j), hi = std::max<size_t>(i, j);
        if ((j > i || tw == BondFamily::kNoTwin) && !B.broken[k] &&
            segments_cross(c.from[0], c.from[1], c.to[0], c.to[1], P.x[lo], P.y[lo], P.x[hi], P.y[hi])) {
          B.broken[k] = 1;
          ++precrack_bonds;
          if (tw != BondFamily::kNoTwin) B.broken[tw] = 1, ++precrack_bonds;
        }
      }
    // A crack end is a tip unless it lies on the body's edge (a mouth, cracks.hpp).
    for (const auto& e : {c.from, c.to}) {
      if (on_body_edge(grid(), e)) continue;
      for (size_t i = 0; i < P.n; ++i)
        if (std::hypot(P.x[i] - e[0], P.y[i] - e[1]) <= horizon) near_tip[i] = 1;
    }
    for (size_t i = 0; i < P.n; ++i)
      if (point_segment_distance(P.x[i], P.y[i], c.from[0], c.from[1], c.to[0], c.to[1]) <= P.spacing(i)) crack_seed[i] = 1;
  }
}

// Bonds that never break: fracture off, or touching a no_fail box or region.
void System::mark_unbreakable() {
  const Points& P = disc_.points_;
  BondFamily& B = disc_.bonds_;
  if (!cfg_.model.fracture) {
    std::fill(B.breakable.begin(), B.breakable.end(), 0);
    return;
  }
  if (cfg_.no_fail.empty()) return;
  std::vector<uint8_t> guard(P.n, 0);
  const Regions regions(cfg_);
  for (const auto& sel : cfg_.no_fail)
    for (size_t i = 0; i < P.n; ++i)
      if (sel.region.empty() ? sel.box.contains(P.x[i], P.y[i]) : regions.get(sel.region).contains(P.x[i], P.y[i])) guard[i] = 1;
  for (size_t i = 0; i < P.n; ++i)
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k)
      if (guard[i] || guard[B.nbr[k]]) B.breakable[k] = 0;
}

// The model's plugins fill their own bond constants.
void System::setup_model() {
  model_.kernel_ = make_plugin<MicromodulusKernel>(cfg_.model.micromodulus, cfg_.model.micromodulus_params, cfg_.file);
  model_.rule_ = make_plugin<BondRule>(cfg_.model.bond, cfg_.model.bond_params, cfg_.file);
  model_.failure_ = make_plugin<BondFailure>(cfg_.model.failure, cfg_.model.failure_params, cfg_.file);
  model_.rhs_ = make_plugin<RightHandSide>(cfg_.model.rhs, cfg_.model.rhs_params, cfg_.file);
  model_.rhs_->setup(model_context());
}

// The model sees the discretization's bonds writable: its passes set the broken flags (the
// state's, stored with the families for its loops: discretization.hpp).
RightHandSide::SetupContext System::model_context() {
  RightHandSide::SetupContext c{disc_.points_, disc_.bonds_, disc_.delta_, *model_.material_,
                                *model_.kernel_,  *model_.rule_,  *model_.failure_, {}};
  if (decomposed()) c.fill_ghosts = [this](double* data, size_t comps) { exchange_points(data, comps); };
  return c;
}

void System::bonds_changed() {
  model_.rhs_->setup(model_context());
  std::fill(disc_.bonds_.row_broke.begin(), disc_.bonds_.row_broke.end(), 1);
  tip_broken_ = tip_rows_broken();
  energy_valid_ = false;
}

void System::set_broken(std::vector<uint8_t> broken) {
  if (broken.size() != disc_.bonds_.size())
    throw std::invalid_argument(fmt::format("set_broken: {} flags for {} directed bonds", broken.size(), disc_.bonds_.size()));
  disc_.bonds_.broken = std::move(broken);
  state_.broken_ = &disc_.bonds_.broken;
  bonds_changed();
}

void System::restore(const SavedSystem& saved, const std::function<void()>& restart) {
  if (saved.y.size() != state_.y_.size() || saved.broken.size() != disc_.bonds_.size())
    throw std::runtime_error(fmt::format("a checkpoint of {} state values and {} bonds for a System of {} and {}",
                                         saved.y.size(), saved.broken.size(), state_.y_.size(), disc_.bonds_.size()));
  state_.y_ = saved.y;
  set_broken(saved.broken);
  if (restart) restart();
  counters_.rhs_evaluations = saved.rhs_evaluations;
  counters_.broken_directed = saved.broken_directed;
  counters_.initiation_time = saved.initiation_time;
}

// Each [[load]]'s plugin selects its points. Two motion loads may not prescribe the same
// component of one point.
void System::build_loads() {
  const Points& G = grid();  // decomposed: the whole plate's points, then mapped to the held ones
  std::vector<LoadSlot>& loads = loads_;
  std::vector<uint8_t> held(G.n, 0);
  for (size_t l = 0; l < cfg_.loads.size(); ++l) {
    const LoadSpec& spec = cfg_.loads[l];
    LoadSlot slot;
    slot.load = make_plugin<Load>(spec.kind, spec.params, cfg_.file);
    const std::string key = fmt::format("load[{}]", l);
    slot.idx = slot.load->select({G, cfg_, spec, key});
    slot.prescribed = slot.load->prescribed();
    slot.stores_energy = !slot.prescribed && slot.load->stores_energy();
    if (slot.prescribed) {
      slot.reaction.assign(2 * slot.idx.size(), 0.0);
      for (uint32_t i : slot.idx) {
        if (held[i] & slot.prescribed)
          throw InputError(cfg_.file, spec.line, key,
                           fmt::format("prescribes the motion of the point at ({:.6g}, {:.6g}) m that an earlier load "
                                       "prescribes too: give each point's component one motion load",
                                       G.x[i], G.y[i]));
        held[i] |= slot.prescribed;
      }
    }
    load_points_.insert(load_points_.end(), slot.idx.begin(), slot.idx.end());
    loads.push_back(std::move(slot));
  }
  std::sort(load_points_.begin(), load_points_.end());
  load_points_.erase(std::unique(load_points_.begin(), load_points_.end()), load_points_.end());
  if (decomposed()) map_loads_to_local();
  for (auto& L : loads) {
    L.a.assign(2 * L.idx.size(), 0.0);
    if (L.prescribed) L.u.assign(2 * L.idx.size(), 0.0), L.v.assign(2 * L.idx.size(), 0.0);
  }
  v_half_.resize(2 * load_points_.size());
}

std::vector<double> System::load_breakpoints() const {
  std::vector<double> t;
  for (const auto& L : loads_)
    if (L.prescribed)
      for (double b : L.load->breakpoints())
        if (b > 0 && b < cfg_.time.end) t.push_back(b);
  std::sort(t.begin(), t.end());
  return t;
}

// A load's stiffness k_i (a spring's force density -k u) in the Silling-Askari estimate. Their
// von Neumann analysis of the central-difference (velocity Verlet) update of
// rho_i u_i'' = sum_j C_ij (u_j - u_i) V_j - k_i u_i, with u_i^n = zeta^n exp(i kappa . x_i), gives
// rho_i (zeta - 2 + 1/zeta) / dt^2 = -M, M = sum_j C_ij V_j (1 - cos kappa . xi_ij) + k_i, stable
// for dt^2 M / rho_i <= 4; with 1 - cos <= 2, M <= 2 sum_j C_ij V_j + k_i, so
// dt_i = 2 sqrt(rho_i / (2 sum_j C_ij V_j + k_i)) = sqrt(2 rho_i / (sum_j C_ij V_j + k_i / 2))
// (Silling & Askari 2005's stability analysis, with the spring's k_i added to the point's
// stiffness 2 sum_j C_ij V_j). A block on springs alone (C = 0) gets dt = 2 / omega, omega = sqrt(k / rho):
// the harmonic oscillator's bound for the central difference.
static void add_load_stiffness(const System& S, std::vector<double>& ksum, std::vector<double>& k) {
  for (const auto& L : S.loads()) {
    k.resize(L.idx.size());
    if (L.prescribed || !L.load->stiffness({L.idx, S.points(), S.u(), S.v()}, k.data())) continue;
    for (size_t q = 0; q < L.idx.size(); ++q)
      if (S.owned_begin() <= L.idx[q] && L.idx[q] < S.owned_end()) ksum[L.idx[q]] += 0.5 * k[q];
  }
}

double System::stable_dt() const {
  std::vector<double> ksum, k;
  model_.stiffness_sum(ksum);
  add_load_stiffness(*this, ksum, k);
  const Points& P = disc_.points_;
  double dt = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < P.n; ++i)
    if (ksum[i] > 0) dt = std::min(dt, std::sqrt(2.0 * P.rho[i] / ksum[i]));
  return comm::min(dt);  // ghosts have no bonds (ksum 0)
}

size_t System::model_evaluation(double t, const double* u, double* a, bool breaking) {
  if (!breaking) {
    model_.evaluate(u, a);
    return 0;
  }
  const size_t nb = model_.break_and_evaluate(u, a);
  record_breaks(t, nb);  // reads the broken flags only: the same after the force pass as before
  return nb;
}

void System::acceleration(double t, const double* u, double* a) {
  const ScopeTimer timer{counters_.model_seconds};
  if (decomposed()) exchange_halo(const_cast<double*>(u));  // the integrator's own state (velocity Verlet)
  ++counters_.rhs_evaluations;
  evaluation_without_energy();
  model_evaluation(t, u, a, false);
  add_loads(t, u, a);
}

void System::apply_initial_velocity(double t0, double* v) const {
  for (const auto& L : loads_) {
    if (const auto v0 = L.load->initial_velocity())
      for (uint32_t i : L.idx) v[2 * i] = (*v0)[0], v[2 * i + 1] = (*v0)[1];
    if (!L.prescribed) continue;
    L.load->motion(t0, view(L, u(), v), L.u.data(), L.v.data(), L.a.data());
    for (size_t q = 0; q < L.idx.size(); ++q)
      for (int c = 0; c < 2; ++c)
        if (L.prescribed >> c & 1) v[2 * L.idx[q] + c] = L.v[2 * q + c];
  }
}

// Force loads add their body force density / rho (each load's per point, filled once); then
// motion loads set a = the prescribed acceleration on their components and keep the reaction
// that takes: m (a_prescribed - a_without_it).
void System::add_loads(double t, const double* uu, double* a) {
  const Points& points = disc_.points_;
  for (const auto& L : loads_) {
    double factor = 1;
    if (L.prescribed || !L.load->force_density(t, view(L, uu, v()), L.a.data(), factor)) continue;
    for (size_t q = 0; q < L.idx.size(); ++q) {
      const uint32_t i = L.idx[q];
      const double inv = factor / points.rho[i];
      a[2 * i] += L.a[2 * q] * inv;
      a[2 * i + 1] += L.a[2 * q + 1] * inv;
    }
  }
  for (auto& L : loads_) {
    if (!L.prescribed) continue;
    L.load->motion(t, view(L, uu, v()), L.u.data(), L.v.data(), L.a.data());
    for (size_t q = 0; q < L.idx.size(); ++q) {
      const uint32_t i = L.idx[q];
      const double m = points.rho[i] * points.vol[i];
      for (int c = 0; c < 2; ++c) {
        if (!(L.prescribed >> c & 1)) continue;
        L.reaction[2 * q + c] = m * (L.a[2 * q + c] - a[2 * i + c]);
        a[2 * i + c] = L.a[2 * q + c];
      }
    }
  }
}

void System::enforce_motion(double t) {
  double* uu = u();
  double* vv = v();
  const Points& points = disc_.points_;
  const std::optional<Decomposition>& decomp = disc_.decomp_;
  for (const auto& L : loads_) {
    if (!L.prescribed) continue;
    L.load->motion(t, view(L, uu, vv), L.u.data(), L.v.data(), L.a.data());
    for (size_t q = 0; q < L.idx.size(); ++q) {
      const uint32_t i = L.idx[q];
      const double m = points.rho[i] * points.vol[i];
      for (int c = 0; c < 2; ++c) {
        if (!(L.prescribed >> c & 1)) continue;
        const size_t k = 2 * i + c;
        const double pv = L.v[2 * q + c];
        const double w = 0.5 * m * (pv * pv - vv[k] * vv[k]);
        if (!decomp)
          impulse_work_ += w;
        else if (decomp->owns(i))
          impulse_terms_.push_back(w);
        uu[k] = L.u[2 * q + c];
        vv[k] = pv;
      }
    }
  }
  if (decomp) decomposed_impulse();
}

void System::step_accepted(long step, double t) {
  enforce_motion(t);
  if (after_step_) after_step_(step, t, u(), v());
}

void System::break_and_accelerate(double t, const double* u, double* a) {
  const ScopeTimer timer{counters_.model_seconds};
  if (decomposed()) exchange_halo(const_cast<double*>(u));
  ++counters_.rhs_evaluations;
  evaluation_without_energy();
  model_evaluation(t, u, a, cfg_.model.fracture);
  add_loads(t, u, a);
  if (t == energy_wanted_t_ && u == this->u()) {  // the accepted state at a sample: its energy now
    model_.energy_density(u, energy_W_.data());
    energy_valid_ = true;
  }
}

bool System::fused_verlet_step(double t1, double kick0, double drift, double kick1, double* a) {
  if (!model_.capabilities().fused_verlet || decomposed()) return false;  // decomposed: the halo comes between drift and force
  const ScopeTimer timer{counters_.model_seconds};
  ++counters_.rhs_evaluations;
  evaluation_without_energy();
  const bool want_W = t1 == energy_wanted_t_;
  double* uu = u();
  double* vv = v();
  RightHandSide::VerletStep st{uu, vv, a, kick0, drift, kick1, cfg_.model.fracture, want_W ? energy_W_.data() : nullptr};
  // The half-kicked velocity of the loaded points, by the same operation as the model's: their
  // closing kick is redone below with the loads' part of a(n+1).
  for (size_t q = 0; q < load_points_.size(); ++q) {
    const uint32_t i = load_points_[q];
    v_half_[2 * q] = vv[2 * i] + kick0 * a[2 * i];
    v_half_[2 * q + 1] = vv[2 * i + 1] + kick0 * a[2 * i + 1];
  }
  if (!model_.rhs_->verlet_step(st))
    throw std::logic_error(fmt::format("the right-hand side '{}' offers a fused velocity-Verlet step but did not take it",
                                       cfg_.model.rhs));
  record_breaks(t1, st.broken);
  // The loads read their points' velocities as the unfused step leaves them here: v(n+1/2).
  for (size_t q = 0; q < load_points_.size(); ++q) {
    const uint32_t i = load_points_[q];
    vv[2 * i] = v_half_[2 * q], vv[2 * i + 1] = v_half_[2 * q + 1];
  }
  add_loads(t1, uu, a);
  uint32_t bad = st.nonfinite ? 1 : 0;
  for (size_t q = 0; q < load_points_.size(); ++q) {
    const uint32_t i = load_points_[q];
    vv[2 * i] = v_half_[2 * q] + kick1 * a[2 * i];
    vv[2 * i + 1] = v_half_[2 * q + 1] + kick1 * a[2 * i + 1];
    bad |= nonfinite_bit(vv[2 * i]) | nonfinite_bit(vv[2 * i + 1]);
  }
  energy_valid_ = want_W;
  set_state_check(bad != 0);
  return true;
}

// The crack initiates at the first pass in which a point within a horizon of a pre-crack tip
// loses a bond: one that raises the count of broken bonds in those points' rows (counted only
// until then, and only after a pass that broke bonds).
void System::record_breaks(double t, size_t nb) {
  if (nb == 0) return;
  counters_.broken_directed += nb;
  if (counters_.initiation_time) return;
  const size_t now = tip_rows_broken();
  if (now != tip_broken_) counters_.initiation_time = t;
  tip_broken_ = now;
}

size_t System::tip_rows_broken() const {
  const std::vector<uint8_t>& near_tip = disc_.near_tip_;
  const BondFamily& bonds = disc_.bonds_;
  size_t c = 0;
  for (size_t i = 0; i < near_tip.size(); ++i)
    if (near_tip[i])
      for (uint32_t k = bonds.offset[i]; k < bonds.offset[i + 1]; ++k) c += bonds.broken[k];
  return c;
}

size_t System::break_bonds(double t, const double* u) {
  const ScopeTimer timer{counters_.model_seconds};
  if (!cfg_.model.fracture) return 0;
  if (decomposed()) exchange_halo(const_cast<double*>(u));
  evaluation_without_energy();
  const size_t nb = model_.break_bonds(u);
  record_breaks(t, nb);
  return nb;
}

const std::vector<double>& System::damage() {
  const BondFamily& B = disc_.bonds_;
  std::vector<uint8_t>& flag = disc_.bonds_.row_broke;
  const size_t n = disc_.points_.n;
  damage_.resize(n);
  size_t changed = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!flag[i]) continue;
    flag[i] = 0;
    ++changed;
    double all = 0, intact = 0;
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      all += B.wv[k];
      if (!B.broken[k]) intact += B.wv[k];
    }
    damage_[i] = all > 0 ? 1.0 - intact / all : 0.0;
  }
  // A right-hand side that breaks bonds without marking their rows would leave damage stale.
  if (counters_.broken_directed != damage_broken_ && changed == 0)
    throw std::logic_error(fmt::format("the right-hand side '{}' broke bonds without setting BondFamily::row_broke "
                                       "(pdlab/plugins.hpp, break_bonds)", cfg_.model.rhs));
  damage_broken_ = counters_.broken_directed;
  return damage_;
}

void System::strain_energy_density(std::vector<double>& W) const {
  if (energy_valid_) {
    W = energy_W_;
    return;
  }
  W.resize(disc_.points_.n);
  model_.energy_density(u(), W.data());
}

// Energies: sums over the points in index order, continued from rank to rank where decomposed
// (comm::ordered_sum), so bit for bit the one-process sums.
double System::kinetic_energy() const {
  const double* vv = v();
  const Points& points = disc_.points_;
  return comm::ordered_sum([&](double e) {
    for (size_t i = owned_begin(); i < owned_end(); ++i)
      e += 0.5 * points.rho[i] * points.vol[i] * (vv[2 * i] * vv[2 * i] + vv[2 * i + 1] * vv[2 * i + 1]);
    return e;
  });
}

double System::strain_energy() const {
  if (!energy_valid_) model_.energy_density(u(), energy_W_.data());
  const Points& points = disc_.points_;
  return comm::ordered_sum([&](double e) {
    for (size_t i = owned_begin(); i < owned_end(); ++i) e += energy_W_[i] * points.vol[i];
    return e;
  });
}

double System::load_power(double t, const double* vv) const {
  if (decomposed()) return decomposed_load_power(t, vv);
  const Points& points = disc_.points_;
  double p = 0;
  for (const auto& L : loads_) {
    if (L.prescribed) {
      for (size_t q = 0; q < L.idx.size(); ++q)
        for (int c = 0; c < 2; ++c) p += L.reaction[2 * q + c] * vv[2 * L.idx[q] + c];
      continue;
    }
    double f = 1;
    if (L.stores_energy || !L.load->force_density(t, view(L, u(), vv), L.a.data(), f)) continue;  // no force: no power
    for (size_t q = 0; q < L.idx.size(); ++q) {
      const uint32_t i = L.idx[q];
      p += f * points.vol[i] * (L.a[2 * q] * vv[2 * i] + L.a[2 * q + 1] * vv[2 * i + 1]);
    }
  }
  return p;
}

double System::spring_energy() const {
  if (decomposed()) return decomposed_spring_energy();
  const Points& points = disc_.points_;
  double e = 0;
  for (const auto& L : loads_) {
    if (!L.stores_energy) continue;
    L.load->energy_density(view(L, u(), v()), L.a.data());
    for (size_t q = 0; q < L.idx.size(); ++q) e += L.a[q] * points.vol[L.idx[q]];
  }
  return e;
}

}  // namespace pdlab
