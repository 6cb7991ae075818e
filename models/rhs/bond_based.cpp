// Bond-based PD right-hand side (Silling 2000, eq. 2 of the paper), 2D plane stress:
// rho_i a_i = sum_j c(|xi|) s (y / |y|) beta_ij V_j, s = (|y| - |xi|)/|xi|, for intact bonds.
// Bond constants come from the bond rule (E_b, G0_b per pair) and the kernel calibration, once at
// set-up; the loops below touch plain arrays only. Each row sums its own bonds in a fixed order,
// so results do not depend on the thread count. Twin bonds compute bitwise-negated separations,
// so their stretch tests agree and they break in the same pass.
#include <algorithm>
#include <cmath>

#include "pdlab/material.hpp"
#include "pdlab/micromodulus.hpp"
#include "pdlab/plugins.hpp"

namespace pdlab {
namespace {
class BondBased final : public RightHandSide {
public:
  void setup(const SetupContext& ctx) override {
    P_ = &ctx.points;
    B_ = &ctx.bonds;
    BondFamily& B = ctx.bonds;
    const Points& P = ctx.points;
    const size_t nb = B.size();
    B.cv.assign(nb, 0), B.kf.assign(nb, 0), B.rc2.assign(nb, 0), B.s0.assign(nb, 0);
    const KernelMoments mom = kernel_moments(ctx.kernel);
    const double d = ctx.horizon, h = P.thickness;
    const bool mid = ctx.rule.needs_midpoint();
    for (size_t i = 0; i < P.n; ++i) {
      const MaterialProps a{P.E[i], P.rho[i], P.G0[i]};
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
        const uint32_t j = B.nbr[k];
        if (j < i) continue;  // each pair once; the twin gets identical constants
        const MaterialProps b{P.E[j], P.rho[j], P.G0[j]};
        const MaterialProps m = mid ? ctx.material.at(0.5 * (P.x[i] + P.x[j]), 0.5 * (P.y[i] + P.y[j])) : a;
        const BondProps bp = ctx.rule.combine(a, b, m);
        const double c = micromodulus_c0(mom, bp.E, d, h) * ctx.kernel.shape(std::min(B.len[k] / d, 1.0));
        const double s0 = critical_stretch(mom, bp.E, bp.G0, d);
        const double rc = B.len[k] * (1.0 + s0);
        for (uint32_t kk : {k, B.twin[k]}) {
          const uint32_t other = kk == k ? j : static_cast<uint32_t>(i);
          B.cv[kk] = c * B.beta[kk] * P.vol[other];
          B.kf[kk] = B.broken[kk] ? 0.0 : B.cv[kk] / B.len[kk];
          B.s0[kk] = s0;
          B.rc2[kk] = rc * rc;
        }
      }
    }
    inv_rho_.resize(P.n);
    for (size_t i = 0; i < P.n; ++i) inv_rho_[i] = 1.0 / P.rho[i];
  }

  void acceleration(const double* u, double* a) const override {
    const BondFamily& B = *B_;
    const double* X = P_->x.data();
    const double* Y = P_->y.data();
    const uint32_t* off = B.offset.data();
    const uint32_t* nbr = B.nbr.data();
    const double* kf = B.kf.data();
    const double* len = B.len.data();
    const long n = static_cast<long>(P_->n);
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; ++i) {
      const double xi = X[i], yi = Y[i], ui = u[2 * i], vi = u[2 * i + 1];
      double fx = 0, fy = 0;
      for (uint32_t k = off[i]; k < off[i + 1]; ++k) {
        const uint32_t j = nbr[k];
        const double ex = (X[j] - xi) + (u[2 * j] - ui);
        const double ey = (Y[j] - yi) + (u[2 * j + 1] - vi);
        const double r = std::sqrt(ex * ex + ey * ey);
        const double f = kf[k] * (1.0 - len[k] / r);  // c s / |y| * beta V_j
        fx += f * ex;
        fy += f * ey;
      }
      a[2 * i] = fx * inv_rho_[i];
      a[2 * i + 1] = fy * inv_rho_[i];
    }
  }

  size_t break_bonds(const double* u, const std::vector<uint8_t>& near_tip, bool* tip_break) override {
    BondFamily& B = *B_;
    const double* X = P_->x.data();
    const double* Y = P_->y.data();
    const long n = static_cast<long>(P_->n);
    size_t count = 0;
    int tip = 0;
#pragma omp parallel for schedule(static) reduction(+ : count) reduction(| : tip)
    for (long i = 0; i < n; ++i) {
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
        if (B.broken[k]) continue;
        const uint32_t j = B.nbr[k];
        const double ex = (X[j] - X[i]) + (u[2 * j] - u[2 * i]);
        const double ey = (Y[j] - Y[i]) + (u[2 * j + 1] - u[2 * i + 1]);
        if (ex * ex + ey * ey > B.rc2[k]) {
          B.broken[k] = 1;
          B.kf[k] = 0.0;
          ++count;
          tip |= near_tip[i];
        }
      }
    }
    *tip_break = tip != 0;
    return count;
  }

  // The fused pass: a bond stretched past s0 breaks (it and its twin, which sees the same |y|^2)
  // and carries no force in this evaluation, exactly as break_bonds then acceleration.
  size_t break_and_accelerate(const double* u, double* a, const std::vector<uint8_t>& near_tip,
                              bool* tip_break) override {
    BondFamily& B = *B_;
    const double* X = P_->x.data();
    const double* Y = P_->y.data();
    const uint32_t* off = B.offset.data();
    const uint32_t* nbr = B.nbr.data();
    double* kf = B.kf.data();
    const double* len = B.len.data();
    const double* rc2 = B.rc2.data();
    uint8_t* broken = B.broken.data();
    const long n = static_cast<long>(P_->n);
    size_t count = 0;
    int tip = 0;
#pragma omp parallel for schedule(static) reduction(+ : count) reduction(| : tip)
    for (long i = 0; i < n; ++i) {
      const double xi = X[i], yi = Y[i], ui = u[2 * i], vi = u[2 * i + 1];
      double fx = 0, fy = 0;
      for (uint32_t k = off[i]; k < off[i + 1]; ++k) {
        const uint32_t j = nbr[k];
        const double ex = (X[j] - xi) + (u[2 * j] - ui);
        const double ey = (Y[j] - yi) + (u[2 * j + 1] - vi);
        const double r2 = ex * ex + ey * ey;
        if (r2 > rc2[k] && !broken[k]) [[unlikely]] {
          broken[k] = 1;
          kf[k] = 0.0;
          ++count;
          tip |= near_tip[i];
        }
        const double f = kf[k] * (1.0 - len[k] / std::sqrt(r2));
        fx += f * ex;
        fy += f * ey;
      }
      a[2 * i] = fx * inv_rho_[i];
      a[2 * i + 1] = fy * inv_rho_[i];
    }
    *tip_break = tip != 0;
    return count;
  }

  void strain_energy_density(const double* u, double* W) const override {
    const BondFamily& B = *B_;
    const double* X = P_->x.data();
    const double* Y = P_->y.data();
    const long n = static_cast<long>(P_->n);
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; ++i) {
      double w = 0;
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
        if (B.broken[k]) continue;
        const uint32_t j = B.nbr[k];
        const double ex = (X[j] - X[i]) + (u[2 * j] - u[2 * i]);
        const double ey = (Y[j] - Y[i]) + (u[2 * j + 1] - u[2 * i + 1]);
        const double s = (std::sqrt(ex * ex + ey * ey) - B.len[k]) / B.len[k];
        w += 0.25 * B.cv[k] * s * s * B.len[k];  // (1/2) sum_j (1/2) c s^2 |xi| beta V_j
      }
      W[i] = w;
    }
  }

  void stiffness_sum(std::vector<double>& out) const override {
    const BondFamily& B = *B_;
    out.assign(P_->n, 0.0);
    for (size_t i = 0; i < P_->n; ++i)
      for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) out[i] += B.cv[k] / B.len[k];
  }

private:
  const Points* P_ = nullptr;
  BondFamily* B_ = nullptr;
  std::vector<double> inv_rho_;
};
}  // namespace

void register_bond_based_rhs() {
  Registry<RightHandSide>::instance().add({"bond_based", "bond-based PD, pairwise force c s y/|y|, critical-stretch breaking",
                                           "Silling 2000; Silling & Askari 2005", {},
                                           [](const ParamValues&) { return std::make_unique<BondBased>(); }});
}
}  // namespace pdlab
