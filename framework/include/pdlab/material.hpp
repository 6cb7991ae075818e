// Per-point material from a gradient law: E, rho and K_IC (or G0) between the values at the low
// and high end of the graded axis. Where K_IC is given, G0 = K_IC^2 / E (plane stress; the
// paper's eq. 17 note), with K_IC itself following the law. Regions ([[material.region]]) may
// hold laws of their own, graded over their bounding boxes; the last region holding a point wins.
#pragma once
#include <memory>
#include <vector>

#include "pdlab/config.hpp"
#include "pdlab/model.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/shapes.hpp"

namespace pdlab {

class MaterialField {
public:
  // The law along axis (0 = x, 1 = y) from `low` (t = 0) to low + extent (t = 1) [m].
  MaterialField(std::unique_ptr<GradientLaw> law, int axis, double extent, PropsSpec from, PropsSpec to, double low = 0);
  MaterialProps at(double x, double y) const;
  // The region whose law gives the material at (x, y): its index in add_region's order (the last
  // holding the point), -1 where the base law does.
  int32_t region_at(double x, double y) const;
  const GradientLaw& law() const { return *base_.law; }
  // A region's own law (later regions win where they overlap).
  void add_region(std::unique_ptr<Shape> where, std::unique_ptr<GradientLaw> law, int axis, double low, double extent,
                  PropsSpec from, PropsSpec to);

private:
  struct Law {
    std::unique_ptr<GradientLaw> law;
    int axis;  // 0 = x, 1 = y
    double low, extent;
    PropsSpec from, to;
    MaterialProps at(double x, double y) const;
  };
  Law base_;
  std::vector<std::pair<std::unique_ptr<Shape>, Law>> regions_;
};

}  // namespace pdlab
