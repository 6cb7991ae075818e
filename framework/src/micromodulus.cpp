// Kernel moments by composite Gauss-Legendre quadrature, and the calibration that follows from them.
#include "pdlab/micromodulus.hpp"

#include <cmath>
#include <numbers>

namespace pdlab {

KernelMoments kernel_moments(const MicromodulusKernel& k) {
  // 4-point Gauss-Legendre on 256 panels: exact for polynomials up to degree 7 per panel and
  // accurate to ~1e-12 for kernels with a kink or a smooth decay.
  static const double xg[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                               0.8611363115940526};
  static const double wg[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                               0.3478548451374538};
  const int panels = 256;
  const double hpan = 1.0 / panels;
  KernelMoments m;
  for (int p = 0; p < panels; ++p) {
    const double mid = (p + 0.5) * hpan;
    for (int g = 0; g < 4; ++g) {
      const double q = mid + 0.5 * hpan * xg[g];
      const double w = 0.5 * hpan * wg[g] * k.shape(q);
      m.m2 += w * q * q;
      m.m3 += w * q * q * q;
    }
  }
  return m;
}

double micromodulus_c0(const KernelMoments& m, double E, double d, double h) {
  return 2.0 * E / ((1.0 - kPoisson2D) * std::numbers::pi * h * d * d * d * m.m2);
}

double critical_stretch(const KernelMoments& m, double E, double G0, double d) {
  // G0 = h c0 s0^2 d^4 M3 with h c0 independent of h.
  const double hc0 = micromodulus_c0(m, E, d, 1.0);
  return std::sqrt(G0 / (hc0 * d * d * d * d * m.m3));
}

}  // namespace pdlab
