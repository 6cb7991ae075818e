// Constant micromodulus, c(xi) = c0 (Silling 2000; 2D plane-stress calibration of Ha & Bobaru
// 2010): c0 = 9E/(pi h d^3), s0 = sqrt(4 pi G0 / (9 E d)), derived from the shape's moments.
#include "pdlab/plugins.hpp"

namespace pdlab {
namespace {
class ConstantKernel final : public MicromodulusKernel {
public:
  double shape(double) const override { return 1.0; }
};
}  // namespace

void register_constant_kernel() {
  Registry<MicromodulusKernel>::instance().add(
      {"constant", "constant micromodulus c(xi) = c0", "Silling 2000; Ha & Bobaru 2010 (2D plane stress)", {},
       [](const ParamValues&) { return std::make_unique<ConstantKernel>(); }});
}
}  // namespace pdlab
