// Crack measures from the damage field (cracks.hpp).
#include "pdlab/cracks.hpp"

#include <algorithm>
#include <cmath>

#include "pdlab/cloud_geometry.hpp"

namespace pdlab {

namespace {

double segment_distance(double px, double py, const Point2& a, const Point2& b) {
  const double vx = b[0] - a[0], vy = b[1] - a[1];
  const double l2 = vx * vx + vy * vy;
  const double t = l2 > 0 ? std::clamp(((px - a[0]) * vx + (py - a[1]) * vy) / l2, 0.0, 1.0) : 0.0;
  return std::hypot(a[0] + t * vx - px, a[1] + t * vy - py);
}

// The near points of a point set on no lattice: `given`, else built into `own`; nullptr on a lattice.
const NearPoints* near_of(const Points& P, const NearPoints* given, std::optional<NearPoints>& own) {
  if (P.on_lattice || given) return given;
  own = near_points(P);
  return &*own;
}

// Calls f(k) for the lattice neighbours of point i that are points (8-neighbourhood); on no
// lattice, for its near points (cloud_geometry.hpp).
template <class F>
void for_neighbours(const Points& P, const NearPoints* near, size_t i, F&& f) {
  if (!P.on_lattice) {
    near->each(i, f);
    return;
  }
  const int ii = P.col(i), jj = P.row(i);
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di) {
      if (!di && !dj) continue;
      const long k = P.at(ii + di, jj + dj);
      if (k >= 0) f(static_cast<size_t>(k));
    }
}

double dist(const Points& P, size_t i, const Point2& e) { return std::hypot(P.x[i] - e[0], P.y[i] - e[1]); }

// Point i of the region lies on the side of the tip at `end`: not behind it (by more than half a
// spacing along the growth direction) and not nearer the crack's other tip.
bool on_tip_side(const Points& P, size_t i, const Point2& end, const Point2& dir, const std::optional<Point2>& other) {
  const double ax = (P.x[i] - end[0]) * dir[0] + (P.y[i] - end[1]) * dir[1];
  if (ax < -0.5 * P.spacing(i)) return false;
  return !other || dist(P, i, end) <= dist(P, i, *other);
}

}  // namespace

bool on_body_edge(const Points& P, const Point2& e) {
  if (!P.on_lattice) return on_cloud_edge(P, PointIndex(P), e[0], e[1]);
  if (P.full_grid()) {
    const double L = P.nx * P.dx, W = P.ny * P.dx;
    return std::min({e[0], L - e[0], e[1], W - e[1]}) <= 0.5 * P.dx;
  }
  const int ci = static_cast<int>(std::floor((e[0] - P.x0) / P.dx)), cj = static_cast<int>(std::floor((e[1] - P.y0) / P.dx));
  for (int b = cj - 2; b <= cj + 2; ++b)
    for (int a = ci - 2; a <= ci + 2; ++a) {
      const double x = P.x0 + (a + 0.5) * P.dx, y = P.y0 + (b + 0.5) * P.dx;
      if (std::hypot(x - e[0], y - e[1]) <= P.dx * (1 + 1e-9) && P.at(a, b) < 0) return true;
    }
  return false;
}

std::vector<uint8_t> crack_region(const Points& P, const std::vector<double>& D, double level, const Point2& from,
                                  const Point2& to, const NearPoints* given) {
  std::optional<NearPoints> own;
  const NearPoints* near = near_of(P, given, own);
  std::vector<uint8_t> region(P.n, 0);
  std::vector<size_t> stack;
  for (size_t i = 0; i < P.n; ++i)
    if (D[i] >= level && segment_distance(P.x[i], P.y[i], from, to) <= P.spacing(i)) region[i] = 1, stack.push_back(i);
  while (!stack.empty()) {
    const size_t i = stack.back();
    stack.pop_back();
    for_neighbours(P, near, i, [&](size_t k) {
      if (!region[k] && D[k] >= level) region[k] = 1, stack.push_back(k);
    });
  }
  return region;
}

std::optional<DamageFront> damage_front(const Points& P, const std::vector<double>& D, double level,
                                        const std::vector<uint8_t>& region, const Point2& end, const Point2& dir,
                                        const std::optional<Point2>& other, double horizon, const NearPoints* given) {
  // Signed distance from the tip end: negative behind it (along -dir).
  const auto signed_dist = [&](double x, double y) {
    const double d = std::hypot(x - end[0], y - end[1]);
    return (x - end[0]) * dir[0] + (y - end[1]) * dir[1] < 0 ? -d : d;
  };
  double best = -1e300;
  std::optional<size_t> p;
  for (size_t i = 0; i < P.n; ++i) {
    if (!region[i] || (other && dist(P, i, end) > dist(P, i, *other))) continue;
    const double ax = (P.x[i] - end[0]) * dir[0] + (P.y[i] - end[1]) * dir[1];
    if (ax < -(horizon + P.spacing(i))) continue;  // the pre-crack's band further back belongs to no front
    const double s = signed_dist(P.x[i], P.y[i]);
    if (s > best) best = s, p = i;
  }
  if (!p) return std::nullopt;
  const size_t i = *p;
  std::optional<NearPoints> own;
  const NearPoints* near = near_of(P, given, own);
  // The ray from the tip end through p (the growth direction where p is not ahead of the end).
  Point2 ray = dir;
  if (best > 1e-12 * P.dx) ray = {(P.x[i] - end[0]) / best, (P.y[i] - end[1]) / best};
  // q: the neighbour below the level whose direction from p is closest to the ray's.
  double along = 0;
  std::optional<size_t> q;
  for_neighbours(P, near, i, [&](size_t k) {
    const double ex = P.x[k] - P.x[i], ey = P.y[k] - P.y[i];
    const double a = (ex * ray[0] + ey * ray[1]) / std::hypot(ex, ey);
    if (D[k] < level && a > along) along = a, q = k;
  });
  DamageFront f{{P.x[i], P.y[i]}, best};
  if (q && D[i] > D[*q]) {
    const double s = (D[i] - level) / (D[i] - D[*q]);
    f.position = {P.x[i] + s * (P.x[*q] - P.x[i]), P.y[i] + s * (P.y[*q] - P.y[i])};
    f.distance = signed_dist(f.position[0], f.position[1]);
  }
  return f;
}

std::optional<Point2> branch_point(const Points& P, const std::vector<uint8_t>& region, const Point2& end,
                                   const Point2& dir, const std::optional<Point2>& other, double horizon,
                                   const NearPoints* given) {
  std::optional<NearPoints> own;
  const NearPoints* near = near_of(P, given, own);
  const double bin = std::max(2 * P.dx, horizon);
  std::vector<int> bin_of(P.n, -1);
  int nbins = 0;
  for (size_t i = 0; i < P.n; ++i)
    if (region[i] && on_tip_side(P, i, end, dir, other)) {
      bin_of[i] = static_cast<int>(dist(P, i, end) / bin);
      nbins = std::max(nbins, bin_of[i] + 1);
    }
  // Per bin: the centroids of its groups of points connected within the bin.
  std::vector<std::vector<Point2>> groups(static_cast<size_t>(nbins));
  std::vector<uint8_t> seen(P.n, 0);
  std::vector<size_t> stack;
  for (size_t i = 0; i < P.n; ++i) {
    if (bin_of[i] < 0 || seen[i]) continue;
    double sx = 0, sy = 0, m = 0;
    seen[i] = 1, stack.assign(1, i);
    while (!stack.empty()) {
      const size_t k = stack.back();
      stack.pop_back();
      sx += P.x[k], sy += P.y[k], m += 1;
      for_neighbours(P, near, k, [&](size_t q) {
        if (!seen[q] && bin_of[q] == bin_of[i]) seen[q] = 1, stack.push_back(q);
      });
    }
    groups[static_cast<size_t>(bin_of[i])].push_back({sx / m, sy / m});
  }
  const auto branches = [&](size_t b) {  // groups of bin b far enough apart to be two branches
    const auto& g = groups[b];
    for (size_t a = 0; a < g.size(); ++a)
      for (size_t c = a + 1; c < g.size(); ++c)
        if (std::hypot(g[a][0] - g[c][0], g[a][1] - g[c][1]) > 2 * horizon) return true;
    return false;
  };
  std::vector<size_t> filled;
  for (size_t b = 0; b < groups.size(); ++b)
    if (!groups[b].empty()) filled.push_back(b);
  if (filled.size() < 2 || !branches(filled.back()) || !branches(filled[filled.size() - 2])) return std::nullopt;
  size_t k = filled.size() - 1;
  while (k > 0 && branches(filled[k - 1])) --k;
  for (size_t b = k; b-- > 0;)
    if (groups[filled[b]].size() == 1) return groups[filled[b]][0];
  return end;
}

double least_squares_slope(const std::deque<std::pair<double, double>>& s) {
  if (s.size() < 2) return 0.0;
  double mt = 0, mv = 0;
  for (const auto& [t, v] : s) mt += t, mv += v;
  mt /= static_cast<double>(s.size()), mv /= static_cast<double>(s.size());
  double stt = 0, stv = 0;
  for (const auto& [t, v] : s) stt += (t - mt) * (t - mt), stv += (t - mt) * (v - mv);
  return stt > 0 ? stv / stt : 0.0;
}

}  // namespace pdlab
