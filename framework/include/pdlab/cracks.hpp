// Crack measures from the damage field (docs/model.md sec. 9), in one place: the crack observer
// (framework/src/observers/cracks.cpp) applies them at every history sample, and tests check
// them on fields with known answers.
//
// A crack tip is a pre-crack end that does not lie on the plate's edge (an edge crack has one, a
// central crack two). Its damage front is the point of the damaged region connected to that
// pre-crack (damage >= level) furthest from the tip end in signed distance (negative behind the
// end, along the pre-crack), among the region's points on the tip's side (not more than a
// horizon plus a spacing behind the end, and nearer to it than to the crack's other tip),
// located below one grid spacing: between that point p and its neighbour q (damage below the
// level) whose direction from p is closest to the ray from the tip end through p, where the
// damage, linear between p and q, crosses the level. Near a tip fewer bonds are cut, so the front of a pre-crack's own band lies
// behind its end; the tip's growth is how far its front has moved beyond where it was at t = 0,
// so a crack's length, the pre-crack's length plus its tips' growth, reads the pre-crack's
// length at t = 0 at any grid spacing, and a straight crack's growth does not depend on how the
// band ends.
#pragma once
#include <array>
#include <deque>
#include <optional>
#include <utility>
#include <vector>

#include "pdlab/cloud_geometry.hpp"
#include "pdlab/model.hpp"

namespace pdlab {

// On a point set on no lattice (Points::on_lattice false) every "grid neighbour" below is a near
// point (cloud_geometry.hpp: within 1.75 times the pair's mean spacing) and every "spacing" the
// point's own, h_k; the functions that walk neighbours take the near points a caller built once
// (near_points(P)), and build them themselves where it passes none. On a lattice `near` is unused.

using Point2 = std::array<double, 2>;

// Whether a crack end lies on the body's edge (a mouth, not a tip): on the full grid within half a
// spacing of the plate's edge; on any other body, some lattice cell within one spacing of it (or
// off the lattice) holds no point; on no lattice, some place within one spacing of it is covered
// by no point (on_cloud_edge, cloud_geometry.hpp).
bool on_body_edge(const Points& P, const Point2& e);

// The points of the damaged region connected to the points next to a crack segment (within dx of
// it, damage >= level), through the grid's 8-neighbourhood: region[i] = 1.
std::vector<uint8_t> crack_region(const Points& P, const std::vector<double>& D, double level, const Point2& from,
                                  const Point2& to, const NearPoints* near = nullptr);

struct DamageFront {
  Point2 position{};  // the interpolated front [m]
  double distance = 0;  // its signed distance from the tip end [m] (negative: behind it)
};
// The damage front of the tip at `end` (growth direction `dir`, a unit vector: the pre-crack's,
// pointing out of the crack), within `region`; `other` the crack's other tip, if it has one.
// nullopt when no point of the region lies on the tip's side.
std::optional<DamageFront> damage_front(const Points& P, const std::vector<double>& D, double level,
                                        const std::vector<uint8_t>& region, const Point2& end, const Point2& dir,
                                        const std::optional<Point2>& other, double horizon,
                                        const NearPoints* near = nullptr);

// Where the tip's damaged region splits into two branches: the region's points on the tip's side
// are binned by their distance from the tip end (bins of max(2 dx, horizon)); a bin holds two
// branches when its points form two or more groups (8-neighbourhood within the bin) whose
// centroids lie more than two horizons apart. A branch is reported when the two outermost
// non-empty bins both hold two branches; the place is the centroid of the last bin before the
// split that holds one group (the tip end if none). nullopt without branching.
std::optional<Point2> branch_point(const Points& P, const std::vector<uint8_t>& region, const Point2& end,
                                   const Point2& dir, const std::optional<Point2>& other, double horizon,
                                   const NearPoints* near = nullptr);

// What the crack observer tells the observers that run after it (a J-integral probe that follows
// a tip): the tips of pre-crack `crack` (on_body_edge ends excluded) as measured at the last
// history sample: their pre-crack end, growth direction, damage front and growth. Measured on
// the writer rank (Ranks::writer); the other ranks hold the tips as they stood at t = 0.
struct TipState {
  Point2 end{}, dir{}, position{};
  double growth = 0;
};
class CrackTips {
public:
  virtual ~CrackTips() = default;
  virtual std::vector<TipState> tips(size_t crack) const = 0;
};

// The least-squares slope of (t, value) samples; 0 with fewer than two distinct times.
double least_squares_slope(const std::deque<std::pair<double, double>>& samples);

}  // namespace pdlab
