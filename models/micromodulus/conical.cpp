// Conical micromodulus, c(xi) = c0 (1 - |xi|/d) (Ha & Bobaru 2010, 2D plane stress):
// c0 = 36E/(pi h d^3), s0 = sqrt(5 pi G0 / (9 E d)), derived from the shape's moments.
#include "pdlab/plugins.hpp"

namespace pdlab {
namespace {
class ConicalKernel final : public MicromodulusKernel {
public:
  double shape(double q) const override { return q < 1.0 ? 1.0 - q : 0.0; }
};
}  // namespace

void register_conical_kernel() {
  Registry<MicromodulusKernel>::instance().add(
      {"conical", "conical micromodulus c(xi) = c0 (1 - |xi|/delta)", "Ha & Bobaru 2010 (2D plane stress)", {},
       [](const ParamValues&) { return std::make_unique<ConicalKernel>(); }});
}
}  // namespace pdlab
