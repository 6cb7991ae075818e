// Ordinary state-based PD: the linear peridynamic solid (LPS; Silling, Epton, Weckner, Xu &
// Askari 2007) in 2D, plane stress or plane strain, in the form of Le, Silling & Bobaru (2014,
// "A two-dimensional ordinary, state-based peridynamic model for linearly elastic solids", Int. J.
// Numer. Meth. Engng 98, 547-561): an in-plane dilatation, a 2D bulk modulus k' and the 2D deviatoric modulus
// alpha = 8 mu / m. Per point i, with w_ij the influence function, beta V_j the partial volume
// (BondFamily::wv) and e_ij = |y_ij| - |xi_ij| the extension of bond i -> j:
//   m_i     = sum_j w |xi|^2 beta V_j                    weighted volume (every bond of the family)
//   theta_i = (2 / m_i) sum_j w |xi| e beta V_j          dilatation (intact bonds)
//   W_i     = k'_i theta_i^2 / 2 + (4 / m_i) sum_j mu_ij w (e - theta_i |xi| / 2)^2 beta V_j
// with k' = E / (2 (1 - nu)) in plane stress (= 9 kappa mu / (3 kappa + 4 mu)) and
// E / (2 (1 + nu) (1 - 2 nu)) in plane strain (= kappa + mu / 3), mu = E / (2 (1 + nu)). For a
// homogeneous strain this is Hooke's W = k' (tr eps)^2 / 2 + mu |dev eps|^2 at an interior point
// whose family is isotropic to second order (theta = tr eps exactly on a symmetric grid family)
// and to fourth order in the mean (the deviatoric term, to within the grid's cubic anisotropy).
// The force density is the derivative of sum_i V_i W_i: rho_i a_i = sum_j (T_ij + T_ji) beta V_j M_ij,
// M the deformed bond's direction and
//   T_ij = w |xi| X_i + (8 mu_ij / m_i) w e  - (4 mu_ij / m_i) w |xi| theta_i,
//   X_i  = (2 / m_i) (k'_i theta_i - (4 / m_i) D_i),  D_i = sum_intact mu w (e - theta_i |xi| / 2) |xi| beta V,
// D_i = R_i - theta_i N_i / 2 with R_i = sum_intact mu w |xi| e beta V, N_i = sum_intact mu w |xi|^2 beta V.
// D_i vanishes for a homogeneous point with every bond intact (N = mu m); it is the exact
// derivative where bonds broke (m stays that of the whole family) or mu varies across the family.
//
// Choices of this model (docs/model.md, "state-based model"):
//  - The influence function is w = shape(|xi|/delta) delta / |xi|, shape the [model] micromodulus
//    kernel's. At nu = 1/3 in plane stress k' = 2 mu, the dilatation terms cancel, and the model
//    is the pairwise bond-based model with micromodulus c = 16 mu w / m = c0 shape(|xi|/delta)
//    for the continuum m: the same kernel name means the same pair stiffness.
//  - The [model] bond rule gives each pair a modulus E_b (and G0_b); the pair's shear modulus
//    mu_ij = E_b / (2 (1 + nu)) enters the deviatoric sum, the point's own k'_i (from E_i) the
//    dilatation term (a point quantity).
//  - m_i counts every bond of the family, pre-cracked and broken ones too: a bond that is cut
//    (before or during the run) only stops contributing to theta, so set-up after a restore
//    rebuilds the same model from the BondFamily as it stands.
//  - Fracture by critical stretch with s0 calibrated from G0 for this model: the energy to break
//    every bond across a line (crossing bonds at stretch s0, the others at rest; the derivation
//    of Silling & Askari 2005 for the bond-based model, done for the LPS energy above as Madenci &
//    Oterkus 2014 do for their ordinary state-based model) is
//      G0 = s0^2 delta (4 mu A1 + (2 k' - 4 mu) A2),  A1 = 2 int_0^1 r(z) dz, A2 = 2 int_0^1 r(z)^2 dz,
//    r(z) the share of m carried by bonds crossing a line at distance z delta (lps_moments below).
//    At nu = 1/3 plane stress it is the bond-based s0 (A1 = 3 / (2 pi) for the constant kernel).
//
// Loops: state_kernels.hpp (two passes, mixed precision on row templates, vectorised, bitwise
// identical across instruction sets and threads). precision = "double" runs the same loops in
// double (the reference). The strain energy density is computed in double.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <string>

#include <fmt/core.h>

#include "common.hpp"
#include "pdlab/error.hpp"
#include "state_kernels.hpp"

namespace pdlab {
namespace {

// A1 and A2 of the fracture-energy calibration for a kernel shape (header comment). With delta = 1
// and w = shape(q) / q: m = 2 pi F(0), F(a) = int_a^1 shape(q) q^2 dq, and the crossing bonds of a
// point at distance z from the line carry I(z) = 2 int_{asin z}^{pi/2} F(z / sin phi) dphi.
struct LpsMoments {
  double A1 = 0, A2 = 0;
};
LpsMoments lps_moments(const MicromodulusKernel& k) {
  const int nq = 4096, nz = 400, nphi = 400;
  std::vector<double> F(nq + 1, 0.0);  // F at q = i / nq, trapezoid rule from q = 1 down
  for (int i = nq - 1; i >= 0; --i) {
    const double a = static_cast<double>(i) / nq, b = static_cast<double>(i + 1) / nq;
    F[i] = F[i + 1] + 0.5 * (b - a) * (k.shape(a) * a * a + k.shape(b) * b * b);
  }
  const auto Fat = [&](double q) {
    if (q >= 1.0) return 0.0;
    const double s = q * nq;
    const int i = static_cast<int>(s);
    return F[i] + (s - i) * (F[i + 1] - F[i]);
  };
  const double m = 2 * std::numbers::pi * F[0];
  LpsMoments out;
  for (int iz = 0; iz < nz; ++iz) {
    const double z = (iz + 0.5) / nz, phi0 = std::asin(z), hphi = (0.5 * std::numbers::pi - phi0) / nphi;
    double I = 0;
    for (int ip = 0; ip < nphi; ++ip) I += Fat(z / std::sin(phi0 + (ip + 0.5) * hphi));
    const double r = 2 * I * hphi / m;
    out.A1 += 2 * r / nz;
    out.A2 += 2 * r * r / nz;
  }
  return out;
}

// The loops' arrays in one precision (state_kernels.hpp), built from the model's double
// constants and the BondFamily at the first evaluation after set-up: the shared row templates
// and work units (common.hpp) with 8 / |xi| beside each template's |xi|.
template <class Real>
struct Loops {
  rhs::Layout<Real> layout;
  bondk::avec<Real> c8;                  // per template entry
  bondk::avec<Real> kd, kmu, thr;        // per bond
  bondk::avec<Real> ux, uy, im, X, Z;    // per point
  statek::Rows<Real> R;
};

template <class Real>
class StateBased final : public RightHandSide {
public:
  StateBased(double nu, bool strain, bondk::Isa isa) : nu_(nu), strain_(strain), kern_(statek::kernels<Real>(isa)) {}

  // The 2D bulk and shear moduli for Young's modulus E (header comment).
  double bulk2d(double E) const {
    return strain_ ? E / (2 * (1 + nu_) * (1 - 2 * nu_)) : E / (2 * (1 - nu_));
  }
  double shear(double E) const { return E / (2 * (1 + nu_)); }

  void setup(const SetupContext& ctx) override {
    prepared_ = false;
    P_ = &ctx.points;
    B_ = &ctx.bonds;
    fill_ = ctx.fill_ghosts;
    weighted_volumes(ctx);
    bond_constants(ctx);
    const Points& P = *P_;
    const BondFamily& B = *B_;
    N_.assign(P.n, 0.0);
    for (size_t i = 0; i < P.n; ++i)
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k)
        if (!B.broken[k]) N_[i] += kmu_len_[k];
    inv_rho_ = rhs::inverse_density(P);
    theta_.assign(P.n, 0.0);
  }

  // Over MPI ranks the ghosts' 1/m (set-up), tau (stable step) and X, Z (each evaluation, between
  // the two passes) come from their owners.
  Capabilities capabilities() const override {
    return {.precompute = true, .fused_break_force = true, .decomposes_precompute = true};
  }

  void precompute(const double* u) override { run(u, true, false, false, nullptr); }
  void acceleration(const double* u, double* a) const override { run(u, false, false, true, a); }
  size_t break_bonds(const double* u) override { return run(u, true, true, false, nullptr); }
  // Breaking in the dilatation pass (a bond past s0 breaks, with its twin, before it is counted),
  // then the force pass: exactly break_bonds, precompute, acceleration.
  size_t break_and_accelerate(const double* u, double* a) override { return run(u, true, true, true, a); }

  void strain_energy_density(const double* u, double* W) const override;
  void stiffness_sum(std::vector<double>& out) const override;

  // Long-wave in-plane P-wave speed: sqrt(M / rho) with the P-wave modulus M = k' + mu, i.e.
  // E / (1 - nu^2) in plane stress and E (1 - nu) / ((1 + nu)(1 - 2 nu)) in plane strain.
  double wave_speed(double E, double rho) const override { return std::sqrt((bulk2d(E) + shear(E)) / rho); }
  const std::vector<double>* bond_array(const std::string& name) const override {
    if (name == "influence_volume") return &om_;       // w beta V_j [m^3]
    if (name == "shear_modulus") return &mu_;          // mu_ij [Pa]
    if (name == "critical_stretch") return &s0_;       // s0 [1]
    if (name == "force_constant") return &kb_;         // 8 mu w beta V_j (1/m_i + 1/m_j) [N/m^4]
    if (name == "dilatation_constant") return &kd_;    // w |xi| beta V_j [m^4]
    return nullptr;
  }

  // The dilatation theta_i (header comment) as a field of fields.h5, in double at u.
  std::vector<PointField> point_fields() const override {
    return {{"dilatation", "1", "weighted volume change theta of the point's family (state-based PD)"}};
  }
  void point_field(const std::string& name, const double* u, std::vector<double>& out) const override {
    if (name != "dilatation") return;
    const BondFamily& B = *B_;
    const double* X = P_->x.data();
    const double* Y = P_->y.data();
    for (size_t i = 0; i < P_->n; ++i) {
      double S = 0;
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
        const uint32_t j = B.nbr[k];
        const double ex = (X[j] - X[i]) + (u[2 * j] - u[2 * i]), ey = (Y[j] - Y[i]) + (u[2 * j + 1] - u[2 * i + 1]);
        if (!B.broken[k]) S += kd_[k] * (std::sqrt(ex * ex + ey * ey) - B.len[k]);
      }
      out[i] = 2 * S * inv_m_[i];
    }
  }

private:
  void weighted_volumes(const SetupContext& ctx);
  void bond_constants(const SetupContext& ctx);
  void prepare() const;
  size_t run(const double* u, bool dil, bool brk, bool force, double* a) const;
  size_t passes(const double* u, bool dil, bool brk, bool force, double* a) const;

  double nu_;
  bool strain_;
  statek::Kernels<Real> kern_;
  const Points* P_ = nullptr;
  BondFamily* B_ = nullptr;
  std::function<void(double*, size_t)> fill_;  // decomposed: the ghosts' values from their owners
  mutable std::vector<double> ghost_buf_;
  // Per point: m, 1/m, k', N (kept up to date by the loops where rows lose bonds), theta, 1/rho.
  std::vector<double> m_, inv_m_, kp_, inv_rho_;
  mutable std::vector<double> N_, theta_;
  // Per directed bond, CSR order: w beta V_j, kd = w |xi| beta V_j, kmu = mu kd, kb, mu, s0,
  // thr = |xi|^2 s0 (2 + s0) (+inf where the bond never breaks), kmu |xi|.
  std::vector<double> om_, kd_, kmu_, kb_, mu_, s0_, thr_, kmu_len_;
  mutable bool prepared_ = false;
  mutable uint32_t centre_ = 0;
  mutable Loops<Real> L_;
};

// m_i over every bond of the family, k'_i, and the influence function times the partial volume.
template <class Real>
void StateBased<Real>::weighted_volumes(const SetupContext& ctx) {
  const Points& P = ctx.points;
  const BondFamily& B = ctx.bonds;
  const double d = ctx.horizon;
  om_.assign(B.size(), 0.0);
  m_.assign(P.n, 0.0), inv_m_.assign(P.n, 0.0), kp_.assign(P.n, 0.0);
  for (size_t i = 0; i < P.n; ++i) {
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      const double q = std::min(B.len[k] / d, 1.0);
      om_[k] = ctx.kernel.shape(q) * (d / B.len[k]) * B.wv[k];
      m_[i] += om_[k] * B.len[k] * B.len[k];
    }
    inv_m_[i] = m_[i] > 0 ? 1.0 / m_[i] : 0.0;
    kp_[i] = bulk2d(P.E[i]);
  }
  if (ctx.fill_ghosts) ctx.fill_ghosts(inv_m_.data(), 1);  // a ghost's family is its owner's
}

// Per pair (the bond rule's E_b, G0_b), the same constants for both directions.
template <class Real>
void StateBased<Real>::bond_constants(const SetupContext& ctx) {
  const BondFamily& B = ctx.bonds;
  const size_t nb = B.size();
  const double d = ctx.horizon;
  const LpsMoments A = lps_moments(ctx.kernel);
  for (auto* v : {&kd_, &kmu_, &kb_, &mu_, &s0_, &thr_, &kmu_len_}) v->assign(nb, 0.0);
  // Each pair once, from its lower end (common.hpp), for both held directions.
  rhs::for_each_pair(ctx, [&](const rhs::Pair& pr) {
    const double len = B.len[pr.k];
    const double mu = shear(pr.props.E), kpb = bulk2d(pr.props.E);
    const double calibrated = std::sqrt(pr.props.G0 / (d * (4 * mu * A.A1 + (2 * kpb - 4 * mu) * A.A2)));
    const double s0 = ctx.failure.critical_stretch({pr.props.E, pr.props.G0, len, d, calibrated});
    const double thr = B.breakable[pr.k] ? len * len * s0 * (2 + s0) : std::numeric_limits<double>::infinity();
    rhs::for_each_direction(pr, [&](uint32_t kk, uint32_t) {
      mu_[kk] = mu, s0_[kk] = s0, thr_[kk] = thr;
      kd_[kk] = om_[kk] * B.len[kk];
      kmu_[kk] = mu * kd_[kk];
      kb_[kk] = 8 * mu * om_[kk] * (inv_m_[pr.lo] + inv_m_[pr.hi]);
      kmu_len_[kk] = kmu_[kk] * B.len[kk];
    });
  });
}

// W_i in double (header comment), theta from the intact bonds at u; each bond's extension once.
template <class Real>
void StateBased<Real>::strain_energy_density(const double* u, double* W) const {
  const BondFamily& B = *B_;
  const double* X = P_->x.data();
  const double* Y = P_->y.data();
  const long n = static_cast<long>(P_->n);
  uint32_t widest = 0;
  for (long i = 0; i < n; ++i) widest = std::max(widest, B.offset[i + 1] - B.offset[i]);
#pragma omp parallel
  {
    std::vector<double> ext(widest);
#pragma omp for schedule(static)
    for (long i = 0; i < n; ++i) {
      const uint32_t k0 = B.offset[i], k1 = B.offset[i + 1];
      double S = 0;
      for (uint32_t k = k0; k < k1; ++k) {
        const uint32_t j = B.nbr[k];
        const double ex = (X[j] - X[i]) + (u[2 * j] - u[2 * i]);
        const double ey = (Y[j] - Y[i]) + (u[2 * j + 1] - u[2 * i + 1]);
        const double e = std::sqrt(ex * ex + ey * ey) - B.len[k];
        ext[k - k0] = e;
        if (!B.broken[k]) S += kd_[k] * e;
      }
      const double th = 2 * S * inv_m_[i];
      double w = 0;
      for (uint32_t k = k0; k < k1; ++k)
        if (!B.broken[k]) {
          const double ed = ext[k - k0] - 0.5 * th * B.len[k];
          w += mu_[k] * om_[k] * ed * ed;
        }
      W[i] = 0.5 * kp_[i] * th * th + 4 * inv_m_[i] * w;
    }
  }
}

// A Gershgorin bound on the linearised force operator's rows, in the Silling-Askari form the
// System's stable step expects (sum of |d f_i / d u_p| over p = 2 S_i): the pairwise part
// sum_j kb, and the dilatation coupling sum_j (|c_i| tau_i + |c_j| tau_j) with c_i = d g_ij / d
// theta_i = (2 kd k'_i - 4 kmu) / m_i and tau_i = (2 / m_i) sum_j kd (half of sum_p |d theta_i / d u_p|).
// At nu = 1/3 plane stress c = 0, and this is the bond-based sum.
template <class Real>
void StateBased<Real>::stiffness_sum(std::vector<double>& out) const {
  const BondFamily& B = *B_;
  const size_t n = P_->n;
  std::vector<double> tau(n, 0.0);
  for (size_t i = 0; i < n; ++i) {
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k)
      if (!B.broken[k]) tau[i] += kd_[k];
    tau[i] *= 2 * inv_m_[i];
  }
  if (fill_) fill_(tau.data(), 1);
  out.assign(n, 0.0);
  for (size_t i = 0; i < n; ++i)
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      if (B.broken[k]) continue;
      const uint32_t j = B.nbr[k];
      const double ci = (2 * kd_[k] * kp_[i] - 4 * kmu_[k]) * inv_m_[i];
      const double cj = (2 * kd_[k] * kp_[j] - 4 * kmu_[k]) * inv_m_[j];
      out[i] += kb_[k] + std::abs(ci) * tau[i] + std::abs(cj) * tau[j];
    }
}

// The loops' arrays from the double constants and the broken flags as they stand.
template <class Real>
void StateBased<Real>::prepare() const {
  if (prepared_) return;
  const BondFamily& B = *B_;
  const Points& P = *P_;
  const uint32_t n = static_cast<uint32_t>(P.n);
  const rhs::Layout<Real>& T = L_.layout;
  L_.layout.build(P, B);
  L_.c8.resize(T.len.size());
  for (size_t e = 0; e < T.len.size(); ++e) L_.c8[e] = Real(8) / T.len[e];
  T.stream(L_.kd, Real(0)), T.stream(L_.kmu, Real(0)), T.stream(L_.thr, std::numeric_limits<Real>::infinity());
  T.for_each_bond(B, [&](uint32_t, uint32_t k, uint32_t p) {
    if (B.broken[k]) return;
    L_.kd[p] = static_cast<Real>(kd_[k] * statek::kKdScale), L_.kmu[p] = static_cast<Real>(kmu_[k]);
    L_.thr[p] = static_cast<Real>(thr_[k]);
  });
  centre_ = rhs::relative_anchor(P);
  for (auto* v : {&L_.ux, &L_.uy, &L_.im, &L_.X, &L_.Z}) v->assign(n + bondk::kLanes, Real(0));
  for (uint32_t i = 0; i < n; ++i) L_.im[i] = static_cast<Real>(inv_m_[i]);
  statek::Rows<Real>& R = L_.R;
  R = {};
  R.off = B.offset.data();
  R.units = T.units.data();
  R.dj = T.dj.data(), R.xx = T.xx.data(), R.xy = T.xy.data(), R.len = T.len.data(), R.len2 = T.len2.data();
  R.c8 = L_.c8.data();
  R.kd = L_.kd.data(), R.kmu = L_.kmu.data(), R.thr = L_.thr.data();
  R.ux = L_.ux.data(), R.uy = L_.uy.data(), R.im = L_.im.data(), R.X = L_.X.data(), R.Z = L_.Z.data();
  R.inv_m = inv_m_.data(), R.kp = kp_.data(), R.N = N_.data(), R.theta = theta_.data(), R.inv_rho = inv_rho_.data();
  R.kmu_len = kmu_len_.data();
  R.broken = B_->broken.data();
  R.row_broke = B_->row_broke.data();
  prepared_ = true;
}

// One evaluation. Over MPI ranks the force pass reads the ghosts' X and Z, which their owners'
// dilatation pass computes: the dilatation pass, the exchange, then the force pass.
template <class Real>
size_t StateBased<Real>::run(const double* u, bool dil, bool brk, bool force, double* a) const {
  prepare();
  if (!fill_ || !dil) return passes(u, dil, brk, force, a);
  const size_t count = passes(u, true, brk, false, nullptr);
  const size_t n = P_->n;
  ghost_buf_.resize(2 * n);
  for (size_t i = 0; i < n; ++i) ghost_buf_[2 * i] = L_.X[i], ghost_buf_[2 * i + 1] = L_.Z[i];
  fill_(ghost_buf_.data(), 2);
  for (size_t i = 0; i < n; ++i) L_.X[i] = static_cast<Real>(ghost_buf_[2 * i]), L_.Z[i] = static_cast<Real>(ghost_buf_[2 * i + 1]);
  if (force) passes(u, false, false, true, a);
  return count;
}

// The passes over the rows, each thread on its own contiguous range of work units (of about equal
// cost, the same in both passes; common.hpp): the copy u - u_c in Real (u_c the anchor point's
// displacement) and the dilatation pass (with the break test where `brk`), then the force pass.
template <class Real>
size_t StateBased<Real>::passes(const double* u, bool dil, bool brk, bool force, double* a) const {
  statek::Rows<Real>& R = L_.R;
  R.a = a;
  const long n = static_cast<long>(P_->n);
  const double cx = n > 0 ? u[2 * centre_] : 0.0, cy = n > 0 ? u[2 * centre_ + 1] : 0.0;
  const statek::DilFn<Real> dfn = brk ? kern_.break_dilatation : kern_.dilatation;
  size_t count = 0;
#pragma omp parallel reduction(+ : count)
  {
    const auto [u0, u1] = L_.layout.thread_units(omp_get_thread_num(), omp_get_num_threads());
    if (dil) {
      rhs::copy_relative(u, cx, cy, L_.ux.data(), L_.uy.data(), n);
      statek::Tally tl;
      dfn(R, u0, u1, tl);
      count += tl.broken;
    }
    if (force) {
      if (dil) {
#pragma omp barrier
      }
      kern_.force(R, u0, u1);
    }
  }
  return count;
}

// plane and nu, checked together (the admissible range depends on the plane).
std::unique_ptr<RightHandSide> make_state_based(const ParamValues& p) {
  const double nu = p.real("nu");
  const bool strain = p.string("plane") == "strain";
  const double top = strain ? 0.5 : 1.0;
  if (!(nu > -1.0 && nu < top))
    throw InputError("", 0, "model.state_based.nu",
                     fmt::format("expected a Poisson ratio in (-1, {}) for plane {} (a positive-definite 2D "
                                 "elastic energy), got {}",
                                 strain ? "0.5" : "1", strain ? "strain" : "stress", nu));
  const bondk::Isa isa = rhs::isa_param(p, "model.state_based.simd");
  if (p.string("precision") == "double") return std::make_unique<StateBased<double>>(nu, strain, isa);
  return std::make_unique<StateBased<float>>(nu, strain, isa);
}
}  // namespace

void register_state_based_rhs() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "nu", .kind = K::Real, .default_value = "0.3333333333333333", .unit = "1",
       .doc = "Poisson's ratio: in (-1, 1) for plane stress, (-1, 0.5) for plane strain"},
      {.name = "plane", .kind = K::String, .default_value = "stress",
       .doc = "the 2D reduction: stress (thin plate) or strain (thick specimen)", .choices = {"stress", "strain"}},
      rhs::precision_param(
          "bond arithmetic: mixed (Real = float per bond, sums in double; vectorised) or double (the same loops in double)"),
      rhs::simd_param(),
  };
  Registry<RightHandSide>::instance().add(
      {"state_based", "ordinary state-based PD (linear peridynamic solid), 2D plane stress or strain, free Poisson ratio",
       "Silling et al. 2007; Le, Silling & Bobaru 2014", std::move(params), make_state_based});
}
}  // namespace pdlab
