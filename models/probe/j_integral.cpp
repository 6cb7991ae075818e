// The J-integral probe ([[probe]] kind = "j_integral"): the energy release rate J [J/m^2] of a
// crack tip from a domain integral over the disk of `radius` around a fixed `point` or around
// the tip of pre-crack `crack` as the crack observer tracks it (its first tip), and the
// stress intensity K = sign(J) sqrt(|J| E') [Pa sqrt(m)] with E' the model's plane-stress (E)
// or plane-strain (E / (1 - nu^2)) modulus at the centre. docs/model.md ("J-integral probe")
// gives the form: the equivalent domain integral of Moran & Shih (1987) with the kinetic and
// inertia terms, the area term of Eischen (1987) for graded material, and in it the model's own
// peridynamic quantities per point: its strain energy density, the stress of its force state
// (Lehoucq & Silling 2008: sum over the intact bonds of the force state times xi) and the
// nonlocal gradients of u, v, E and rho over the intact family (Silling's shape tensor).
// Evaluated at history samples only, over the points of the disk (and, state-based, their
// families' dilatations): nothing in the step loop.
// summary.json: probes.<name>.J, K, valid, note, centre, direction, radius, E_prime,
// area_term, kinetic_terms; history.csv: probe_<name>_J [J/m^2], probe_<name>_K [Pa*sqrt(m)]
// (empty where the probe is invalid: its disk leaves the body or meets another crack).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/core.h>

#include "pdlab/cloud_geometry.hpp"
#include "pdlab/cracks.hpp"
#include "pdlab/error.hpp"
#include "pdlab/micromodulus.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/toml_reader.hpp"

namespace pdlab {
namespace {

using V2 = std::array<double, 2>;
using M2 = std::array<std::array<double, 2>, 2>;  // [row][column]

double dist_to_segment(const V2& p, const V2& a, const V2& b) {
  const double vx = b[0] - a[0], vy = b[1] - a[1], l2 = vx * vx + vy * vy;
  const double t = l2 > 0 ? std::clamp(((p[0] - a[0]) * vx + (p[1] - a[1]) * vy) / l2, 0.0, 1.0) : 0.0;
  return std::hypot(a[0] + t * vx - p[0], a[1] + t * vy - p[1]);
}

// The lattice columns (or rows) [first, last] whose cells may hold points within [lo, hi] of
// the lattice's axis (corner x0, spacing dx, n cells), clamped to the lattice.
std::array<int, 2> cells(double lo, double hi, double x0, double dx, int n) {
  const auto clamp = [&](double c) { return std::isnan(c) ? -1 : static_cast<int>(std::clamp(c, -1.0, static_cast<double>(n))); };
  return {clamp(std::floor((lo - x0) / dx)), clamp(std::ceil((hi - x0) / dx))};
}

// On no lattice: whether every place of the disk of radius R around `centre` on a square grid of
// `step` (half the mean spacing) through the centre is covered by the points (PointIndex::covers):
// the disk lies in the body to within the points' resolution, as on a lattice every cell whose
// centre lies within R holding a point lets it reach half a spacing past the body's edge.
bool disk_covered(const PointIndex& index, const V2& centre, double R, double step) {
  const long m = static_cast<long>(std::ceil(R / step));
  for (long b = -m; b <= m; ++b)
    for (long a = -m; a <= m; ++a) {
      const double x = centre[0] + static_cast<double>(a) * step, y = centre[1] + static_cast<double>(b) * step;
      if (std::hypot(x - centre[0], y - centre[1]) < R && !index.covers(x, y)) return false;
    }
  return true;
}

// The domain weight: q = 1 within half the radius, a half cosine down to 0 at the radius.
struct Weight {
  double R = 0;
  double q(double r) const {
    if (r <= 0.5 * R) return 1.0;
    if (r >= R) return 0.0;
    return 0.5 * (1 + std::cos(std::numbers::pi * (r - 0.5 * R) / (0.5 * R)));
  }
  double dq(double r) const {  // dq/dr
    if (r <= 0.5 * R || r >= R) return 0.0;
    return -0.5 * std::numbers::pi / (0.5 * R) * std::sin(std::numbers::pi * (r - 0.5 * R) / (0.5 * R));
  }
};

// Where the probe integrates at a sample, and whether it can.
struct Frame {
  V2 centre{}, dir{1, 0};
  int status = 0;  // 0 valid; 1 the disk leaves the body; 2 + k: it meets crack k
};

// The model's per-point quantities at the state (u, v): the force state's stress P = sum t (x) xi,
// the strain energy density W, the internal force density f and the nonlocal gradients.
struct PointTerms {
  M2 P{}, H{}, L{};  // stress [Pa], grad u, grad v [1/s]
  V2 f{}, gE{}, grho{};
  double W = 0;
  bool ok = false;
};

// The constants of the right-hand side the probe needs (bond arrays, RightHandSide::bond_array).
class ModelTerms {
public:
  void setup(const System& S) {
    S_ = &S;
    state_ = S.config().model.rhs == "state_based";
    if (state_) {
      om_ = S.model().rhs().bond_array("influence_volume");
      kd_ = S.model().rhs().bond_array("dilatation_constant");
      mu_ = S.model().rhs().bond_array("shear_modulus");
      const ParamValues& p = S.config().model.rhs_params;
      nu_ = p.real("nu"), strain_ = p.string("plane") == "strain";
      if (!om_ || !kd_ || !mu_) throw std::runtime_error("j_integral: the state-based model lacks its bond arrays");
      dil_.assign(4 * S.n(), 0.0);
    } else {
      cv_ = S.model().rhs().bond_array("micromodulus_volume");
      nu_ = kPoisson2D;
      if (!cv_) throw std::runtime_error("j_integral: the model has no bond array micromodulus_volume");
    }
  }
  // E' from E: plane stress E, plane strain E / (1 - nu^2).
  double e_prime(double E) const { return strain_ ? E / (1 - nu_ * nu_) : E; }
  // State-based: the dilatation terms of the owned points `ring` (those within a horizon of the
  // disk), then their ghosts' from their owners (Ranks::with_ghosts): what at() reads of a point
  // and of its family. Nothing for the bond-based model.
  void prepare(const Ranks& ranks, const std::vector<size_t>& ring, const double* u);
  PointTerms at(size_t i, const double* u, const double* v) const;

private:
  struct Dil {
    double theta = 0, X = 0, inv_m = 0, kp = 0;
  };
  Dil dilatation(size_t i, const double* u) const;
  Dil dil_at(size_t i) const { return {dv_[4 * i], dv_[4 * i + 1], dv_[4 * i + 2], dv_[4 * i + 3]}; }
  double bulk2d(double E) const { return strain_ ? E / (2 * (1 + nu_) * (1 - 2 * nu_)) : E / (2 * (1 - nu_)); }
  double extension(size_t i, uint32_t k, const double* u, V2* M = nullptr) const {
    const Points& P = S_->points();
    const uint32_t j = S_->bonds().nbr[k];
    const double ex = (P.x[j] - P.x[i]) + (u[2 * j] - u[2 * i]), ey = (P.y[j] - P.y[i]) + (u[2 * j + 1] - u[2 * i + 1]);
    const double l = std::sqrt(ex * ex + ey * ey);
    if (M) *M = {ex / l, ey / l};
    return l - S_->bonds().len[k];
  }
  const System* S_ = nullptr;
  bool state_ = false, strain_ = false;
  double nu_ = kPoisson2D;
  const std::vector<double>*cv_ = nullptr, *om_ = nullptr, *kd_ = nullptr, *mu_ = nullptr;
  std::vector<double> dil_, dil_buf_;  // state-based: theta, X, 1/m, k' per held point
  const double* dv_ = nullptr;         // dil_ with the ghosts' values
};

void ModelTerms::prepare(const Ranks& ranks, const std::vector<size_t>& ring, const double* u) {
  if (!state_) return;
  for (size_t i : ring) {
    const Dil d = dilatation(i, u);
    dil_[4 * i] = d.theta, dil_[4 * i + 1] = d.X, dil_[4 * i + 2] = d.inv_m, dil_[4 * i + 3] = d.kp;
  }
  dv_ = ranks.with_ghosts(dil_.data(), 4, dil_buf_);
}

// The state-based point quantities (state_based.cpp's header): m, theta, X = (2/m)(k' theta - (4/m) D).
ModelTerms::Dil ModelTerms::dilatation(size_t i, const double* u) const {
  Dil d;
  const BondFamily& B = S_->bonds();
  double m = 0, s = 0;
  for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
    m += (*kd_)[k] * B.len[k];
    if (!B.broken[k]) s += (*kd_)[k] * extension(i, k, u);
  }
  d.inv_m = m > 0 ? 1 / m : 0;
  d.theta = 2 * s * d.inv_m;
  double D = 0;
  for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k)
    if (!B.broken[k]) D += (*mu_)[k] * (*kd_)[k] * (extension(i, k, u) - 0.5 * d.theta * B.len[k]);
  d.kp = bulk2d(S_->points().E[i]);
  d.X = 2 * d.inv_m * (d.kp * d.theta - 4 * d.inv_m * D);
  return d;
}

// The inverse of a symmetric 2x2 matrix; false where it is singular.
bool invert(const M2& K, M2& out) {
  const double det = K[0][0] * K[1][1] - K[0][1] * K[1][0];
  const double scale = K[0][0] * K[1][1] + K[0][1] * K[0][1];
  if (!(std::abs(det) > 1e-12 * scale)) return false;
  out = {{{K[1][1] / det, -K[0][1] / det}, {-K[1][0] / det, K[0][0] / det}}};
  return true;
}

PointTerms ModelTerms::at(size_t i, const double* u, const double* v) const {
  const Points& P = S_->points();
  const BondFamily& B = S_->bonds();
  PointTerms o;
  M2 K{}, A{}, Bv{};
  V2 dE{}, dR{};
  const Dil di = state_ ? dil_at(i) : Dil{};
  double wdev = 0;
  for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
    if (B.broken[k]) continue;
    const uint32_t j = B.nbr[k];
    const V2 xi{P.x[j] - P.x[i], P.y[j] - P.y[i]};
    const V2 eta{u[2 * j] - u[2 * i], u[2 * j + 1] - u[2 * i + 1]}, dv{v[2 * j] - v[2 * i], v[2 * j + 1] - v[2 * i + 1]};
    const double w = B.wv[k];
    for (int a = 0; a < 2; ++a) {
      dE[a] += w * (P.E[j] - P.E[i]) * xi[a], dR[a] += w * (P.rho[j] - P.rho[i]) * xi[a];
      for (int b = 0; b < 2; ++b) K[a][b] += w * xi[a] * xi[b], A[a][b] += w * eta[a] * xi[b], Bv[a][b] += w * dv[a] * xi[b];
    }
    V2 M;
    const double e = extension(i, k, u, &M), len = B.len[k];
    double t = 0, pair = 0;  // the force state's magnitude on i (times beta V_j), the pair force
    if (state_) {
      const double mu = (*mu_)[k], om = (*om_)[k], kd = (*kd_)[k];
      t = kd * di.X + 8 * mu * om * e * di.inv_m - 4 * mu * kd * di.theta * di.inv_m;
      const double ed = e - 0.5 * di.theta * len;
      wdev += mu * om * ed * ed;
      // j's force state on the bond, T_ji beta V_j, with this bond's w beta V_j (w, beta and mu
      // are the pair's) and j's dilatation terms.
      const Dil dj = dil_at(j);
      pair = t + kd * dj.X + 8 * mu * om * e * dj.inv_m - 4 * mu * kd * dj.theta * dj.inv_m;
    } else {
      const double s = e / len;
      pair = (*cv_)[k] * s, t = 0.5 * pair;
      o.W += 0.25 * (*cv_)[k] * s * s * len;
    }
    for (int a = 0; a < 2; ++a) {
      o.f[a] += pair * M[a];
      for (int b = 0; b < 2; ++b) o.P[a][b] += t * M[a] * xi[b];
    }
  }
  if (state_) o.W = 0.5 * di.kp * di.theta * di.theta + 4 * di.inv_m * wdev;
  M2 Ki;
  if (!invert(K, Ki)) return o;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      for (int c = 0; c < 2; ++c) {
        o.H[a][b] += A[a][c] * Ki[c][b], o.L[a][b] += Bv[a][c] * Ki[c][b];
        if (a == 0) o.gE[b] += dE[c] * Ki[c][b], o.grho[b] += dR[c] * Ki[c][b];
      }
  o.ok = true;
  return o;
}

class JIntegral final : public Probe {
public:
  JIntegral(std::optional<V2> point, long crack, double radius) : point_(point), crack_(crack), weight_{radius} {}

  void start(RunContext& c) override {
    model_.setup(c.sys);
    const Points& G = c.sys.grid();
    if (!G.on_lattice && c.ranks.writer()) index_.emplace(G);
    pad_ = G.dx;  // on no lattice the largest spacing: a bond reaches the horizon plus the pair's mean side
    for (size_t k = 0; k < G.n && !G.on_lattice; ++k) pad_ = std::max(pad_, G.spacing(k));
    measure(c);
  }
  void sample(RunContext& c, const Stop& s) override {
    if (s.history) measure(c);
  }
  // What a resumed run needs to report J at initiation as the uninterrupted run does.
  nlohmann::json save() const override { return {json_or_null(J_init_), json_or_null(t_prev_), json_or_null(J_prev_)}; }
  void restore(const nlohmann::json& j) override {
    if (!j.is_array() || j.size() != 3) return;
    J_init_ = opt_of(j[0]), t_prev_ = opt_of(j[1]), J_prev_ = opt_of(j[2]);
  }
  void columns(std::vector<HistoryColumn>& cols) override {
    cols.push_back({"J", "J/m^2", [this] { return valid() ? std::optional<double>(J_) : std::nullopt; }, 6});
    cols.push_back({"K", "Pa*sqrt(m)", [this] { return valid() ? std::optional<double>(K_) : std::nullopt; }, 6});
  }
  void summarize(const RunContext& c, nlohmann::json& mine) const override {
    const auto num = [&](double x) { return valid() ? nlohmann::json(x) : nlohmann::json(nullptr); };
    mine = {{"J", num(J_)},
            {"K", num(K_)},
            {"valid", valid()},
            {"note", note(c)},
            {"centre", {frame_.centre[0], frame_.centre[1]}},
            {"direction", {frame_.dir[0], frame_.dir[1]}},
            {"radius", weight_.R},
            {"E_prime", Eprime_},
            {"area_term", num(area_)},
            {"kinetic_terms", num(kinetic_)},
            {"G0_at_centre", G0_},
            {"J_at_initiation", json_or_null(J_init_)}};
    if (crack_ >= 0) mine["crack"] = crack_;
  }

private:
  bool valid() const { return frame_.status == 0; }
  std::string note(const RunContext& c) const {
    if (frame_.status == 1) return fmt::format("the disk of radius {} m around the centre leaves the body", weight_.R);
    if (frame_.status >= 2) {
      const int k = frame_.status - 2;
      return k == crack_own_ ? "the disk holds the crack's other tip"
                             : fmt::format("the disk meets crack {} (from the file's line {})", k,
                                           c.cfg.cracks[static_cast<size_t>(k)].line);
    }
    return "";
  }
  Frame locate(const RunContext& c);
  int check_disk(const RunContext& c, const Frame& f, int own) const;
  int check_cracks(const RunContext& c, const Frame& f, int own) const;
  void measure(RunContext& c);

  std::optional<V2> point_;
  long crack_;
  Weight weight_;
  ModelTerms model_;
  Frame frame_;
  int crack_own_ = -1;  // the crack whose tip the disk holds (-1: none)
  double J_ = 0, K_ = 0, area_ = 0, kinetic_ = 0, Eprime_ = 0, G0_ = 0;
  // J at the crack's initiation (System::global_initiation_time), linear between the valid samples
  // around it; the last valid sample (time, J).
  std::optional<double> J_init_, t_prev_, J_prev_;
  void note_initiation(const RunContext& c);
  std::vector<size_t> domain_;  // local indices of the owned points of the disk
  std::vector<size_t> ring_;    // and of those within a horizon of it
  std::vector<double> vbuf_;
  std::optional<PointIndex> index_;  // on no lattice, on the writer: the whole body's points
  double pad_ = 0;                   // how far past the horizon a bond reaches [m]
};

// The tips of crack k: the crack observer's (their damage fronts once grown), else the
// pre-crack's ends off the body's edge, `to` first.
std::vector<TipState> tips_of(const RunContext& c, size_t k) {
  for (const Observer* o : c.observers)
    if (const auto* t = dynamic_cast<const CrackTips*>(o)) {
      auto tips = t->tips(k);
      if (!tips.empty()) return tips;
    }
  const CrackSpec& cs = c.cfg.cracks[k];
  const double l = std::hypot(cs.to[0] - cs.from[0], cs.to[1] - cs.from[1]);
  const V2 u{(cs.to[0] - cs.from[0]) / l, (cs.to[1] - cs.from[1]) / l};
  std::vector<TipState> out;
  if (!on_body_edge(c.sys.grid(), cs.to)) out.push_back({cs.to, u, cs.to, 0});
  if (!on_body_edge(c.sys.grid(), cs.from)) out.push_back({cs.from, {-u[0], -u[1]}, cs.from, 0});
  return out;
}

// On the writer: the centre and direction now (crack = k: that crack's first tip; point: the tip
// nearest the point within the radius gives the direction), and whether the disk lies in the
// body, meets no other crack and holds no other tip of its own crack; every rank gets the
// writer's.
Frame JIntegral::locate(const RunContext& c) {
  Frame f;
  int own = -1;
  size_t own_tip = 0;
  if (c.ranks.writer()) {
    if (crack_ >= 0) {
      own = static_cast<int>(crack_);
      const auto tips = tips_of(c, static_cast<size_t>(crack_));
      if (tips.empty()) f.status = 1;
      else f.centre = tips[0].growth > 0 ? tips[0].position : tips[0].end, f.dir = tips[0].dir;
    } else {
      f.centre = *point_;
      double best = weight_.R;
      for (size_t k = 0; k < c.cfg.cracks.size(); ++k) {
        const auto tips = tips_of(c, k);
        for (size_t m = 0; m < tips.size(); ++m) {
          const double d = std::hypot(tips[m].end[0] - f.centre[0], tips[m].end[1] - f.centre[1]);
          if (d < best) best = d, own = static_cast<int>(k), own_tip = m, f.dir = tips[m].dir;
        }
      }
    }
    if (f.status == 0) f.status = check_disk(c, f, own);
    if (f.status == 0 && own >= 0) {
      const auto tips = tips_of(c, static_cast<size_t>(own));
      for (size_t m = 0; m < tips.size(); ++m)
        if (m != own_tip) {
          const V2& at = tips[m].growth > 0 ? tips[m].position : tips[m].end;
          if (std::hypot(at[0] - f.centre[0], at[1] - f.centre[1]) < weight_.R) f.status = 2 + own;
        }
    }
  }
  const auto share = [&](double x) { return *c.ranks.from_owner(c.ranks.writer() ? std::optional<double>(x) : std::nullopt); };
  f.centre = {share(f.centre[0]), share(f.centre[1])}, f.dir = {share(f.dir[0]), share(f.dir[1])};
  f.status = static_cast<int>(share(f.status));
  crack_own_ = static_cast<int>(share(own));
  return f;
}

// 1 where a lattice cell within the radius holds no point (on no lattice: where a place within
// the radius is covered by no point, disk_covered); 2 + k where crack k (not `own`, the
// one whose tip the disk holds) passes within the radius plus a horizon, its tips' growth
// included; else 0.
int JIntegral::check_disk(const RunContext& c, const Frame& f, int own) const {
  const Points& G = c.sys.grid();
  const double R = weight_.R, dx = G.dx;
  if (!std::isfinite(f.centre[0]) || !std::isfinite(f.centre[1])) return 1;
  if (!G.on_lattice) {
    if (!disk_covered(*index_, f.centre, R, 0.5 * dx)) return 1;
    return check_cracks(c, f, own);
  }
  const auto [i0, i1] = cells(f.centre[0] - R, f.centre[0] + R, G.x0, dx, G.nx);
  const auto [j0, j1] = cells(f.centre[1] - R, f.centre[1] + R, G.y0, dx, G.ny);
  if (f.centre[0] - R < G.x0 || f.centre[1] - R < G.y0 || f.centre[0] + R > G.x0 + G.nx * dx || f.centre[1] + R > G.y0 + G.ny * dx)
    return 1;  // off the lattice
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const double x = G.x0 + (i + 0.5) * dx, y = G.y0 + (j + 0.5) * dx;
      if (std::hypot(x - f.centre[0], y - f.centre[1]) < R && G.at(i, j) < 0) return 1;
    }
  return check_cracks(c, f, own);
}

// 2 + k where crack k (not `own`) passes within the radius plus a horizon, its tips' growth
// included; else 0.
int JIntegral::check_cracks(const RunContext& c, const Frame& f, int own) const {
  const double reach = weight_.R + c.sys.horizon();
  for (size_t k = 0; k < c.cfg.cracks.size(); ++k) {
    if (static_cast<int>(k) == own) continue;
    const CrackSpec& cs = c.cfg.cracks[k];
    if (dist_to_segment(f.centre, cs.from, cs.to) < reach) return 2 + static_cast<int>(k);
    for (const Observer* o : c.observers)
      if (const auto* t = dynamic_cast<const CrackTips*>(o))
        for (const TipState& s : t->tips(k))
          if (s.growth > 0 && dist_to_segment(f.centre, s.end, s.position) < reach) return 2 + static_cast<int>(k);
  }
  return 0;
}

// J = sum over the disk's points of V/h [ (P_ab du_a/de - (W + T) e_b) dq/dx_b
//      + (f . du/de - rho v . dv/de) q - (W dE/de / E + T drho/de / rho) q ]   (docs/model.md)
void JIntegral::measure(RunContext& c) {
  frame_ = locate(c);
  const System& S = c.sys;
  const MaterialProps at_centre = S.model().material().at(frame_.centre[0], frame_.centre[1]);
  Eprime_ = model_.e_prime(at_centre.E), G0_ = at_centre.G0;
  if (!valid()) {
    (void)S.global_initiation_time();  // collective: every rank calls it at every sample
    return;
  }
  const Points& G = S.grid();
  const double R = weight_.R, dx = G.dx;
  domain_.clear(), ring_.clear();
  const double reach = R + S.horizon() + pad_;  // every bond of a disk point (partial volumes reach past the horizon)
  const auto take = [&](size_t g) {
    const double r = std::hypot(G.x[g] - frame_.centre[0], G.y[g] - frame_.centre[1]);
    const auto l = r < reach ? c.ranks.owned_index(g) : std::nullopt;
    if (!l) return;
    ring_.push_back(*l);
    if (r < R) domain_.push_back(*l);
  };
  if (!G.on_lattice)  // on no lattice: every point, once per history sample
    for (size_t g = 0; g < G.n; ++g) take(g);
  const auto [i0, i1] = cells(frame_.centre[0] - reach, frame_.centre[0] + reach, G.x0, dx, G.nx);
  const auto [j0, j1] = cells(frame_.centre[1] - reach, frame_.centre[1] + reach, G.y0, dx, G.ny);
  for (int j = j0; j <= j1 && G.on_lattice; ++j)
    for (int i = i0; i <= i1; ++i) {
      const long g = G.at(i, j);
      if (g >= 0) take(static_cast<size_t>(g));
    }
  std::sort(domain_.begin(), domain_.end());
  const double* u = S.u();
  model_.prepare(c.ranks, ring_, u);
  const double* v = c.ranks.with_ghosts(S.v(), 2, vbuf_);
  const Points& P = S.points();
  const V2 e = frame_.dir;
  std::vector<std::array<double, 3>> parts(domain_.size());  // per point: all, area term, kinetic terms
  for (size_t n = 0; n < domain_.size(); ++n) {
    const size_t i = domain_[n];
    const PointTerms t = model_.at(i, u, v);
    if (!t.ok) continue;
    const double rx = P.x[i] - frame_.centre[0], ry = P.y[i] - frame_.centre[1], r = std::hypot(rx, ry);
    const double q = weight_.q(r), dq = weight_.dq(r);
    const V2 gq = r > 0 ? V2{dq * rx / r, dq * ry / r} : V2{0, 0};
    const double qe = gq[0] * e[0] + gq[1] * e[1];
    V2 du{}, dv{};
    for (int a = 0; a < 2; ++a) du[a] = t.H[a][0] * e[0] + t.H[a][1] * e[1], dv[a] = t.L[a][0] * e[0] + t.L[a][1] * e[1];
    double flux = 0;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) flux += t.P[a][b] * du[a] * gq[b];
    const double rho = P.rho[i], T = 0.5 * rho * (v[2 * i] * v[2 * i] + v[2 * i + 1] * v[2 * i + 1]);
    const double kin = -T * qe + (t.f[0] * du[0] + t.f[1] * du[1] - rho * (v[2 * i] * dv[0] + v[2 * i + 1] * dv[1])) * q;
    const double area = -(t.W * (t.gE[0] * e[0] + t.gE[1] * e[1]) / P.E[i] + T * (t.grho[0] * e[0] + t.grho[1] * e[1]) / rho) * q;
    const double w = P.vol[i] / P.thickness;
    parts[n] = {w * (flux - t.W * qe + kin + area), w * area, w * kin};
  }
  std::array<double, 3> sums{};
  for (int m = 0; m < 3; ++m) {
    size_t n = 0;  // domain_ in order: term(i) is the n-th point's part
    sums[m] = c.ranks.sum_listed(domain_, [&](size_t) { return parts[n++][m]; });
  }
  J_ = sums[0], area_ = sums[1], kinetic_ = sums[2];
  K_ = std::copysign(std::sqrt(std::abs(J_) * Eprime_), J_);
  note_initiation(c);
}

void JIntegral::note_initiation(const RunContext& c) {
  const double t = c.integ.time();
  const std::optional<double> init = c.sys.global_initiation_time();
  if (init && !J_init_) {
    if (t_prev_ && J_prev_ && *t_prev_ <= *init && t > *t_prev_)
      J_init_ = *J_prev_ + (J_ - *J_prev_) * (*init - *t_prev_) / (t - *t_prev_);
    else
      J_init_ = J_;
  }
  t_prev_ = t, J_prev_ = J_;
}

// Exactly one of point and crack; the crack must exist and have a tip; on the plain plate the disk
// around the point, or around the crack's tip, must lie inside it.
void check_probe(const ParamValues& p, const ExperimentConfig& c, Section& s) {
  const bool has_point = s.has("point"), has_crack = s.has("crack");
  if (has_point == has_crack)
    s.fail(has_point ? "crack" : "point", "expected exactly one of point = [x, y] (a fixed centre) and crack = k (a crack's tip)");
  const double R = p.real("radius");
  if (!std::isfinite(R)) s.fail("radius", fmt::format("expected a finite radius > 0 m, got {}", R));
  V2 centre{};
  if (has_crack) {
    const long k = p.integer("crack");
    if (k < 0 || static_cast<size_t>(k) >= c.cracks.size())
      s.fail("crack", fmt::format("expected the index of a [[crack]] of the file (0 to {}), got {}",
                                  static_cast<long>(c.cracks.size()) - 1, k));
    const CrackSpec& cs = c.cracks[static_cast<size_t>(k)];
    if (!c.geometry.plain()) return;
    const double L = c.geometry.length, W = c.geometry.width, h = 0.5 * c.discretization.dx;
    const auto edge = [&](const V2& q) { return q[0] < h || q[0] > L - h || q[1] < h || q[1] > W - h; };
    if (edge(cs.to) && edge(cs.from)) s.fail("crack", fmt::format("crack {} has no tip off the plate's edge", k));
    centre = edge(cs.to) ? cs.from : cs.to;
  } else {
    const auto& q = p.reals("point");
    if (q.size() != 2 || !std::isfinite(q[0]) || !std::isfinite(q[1]))
      s.fail("point", fmt::format("expected [x, y], two finite numbers, got {} numbers", q.size()));
    centre = {q[0], q[1]};
  }
  if (!c.geometry.plain()) return;  // any other body: checked on its lattice at every sample
  const double L = c.geometry.length, W = c.geometry.width;
  if (centre[0] - R < 0 || centre[0] + R > L || centre[1] - R < 0 || centre[1] + R > W)
    s.fail("radius", fmt::format("the disk of radius {} m around [{}, {}] leaves the plate [0, {}] x [0, {}] m", R,
                                 centre[0], centre[1], L, W));
}

}  // namespace

void register_j_integral_probe() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "point", .kind = K::Reals, .default_value = "[]", .unit = "m",
       .doc = "[x, y]: a fixed centre of the domain (instead of crack; not given: [])"},
      {.name = "crack", .kind = K::Integer, .default_value = "-1", .unit = "1",
       .doc = "index (from 0) of the [[crack]] whose first tip the domain follows (instead of point; not given: -1)"},
      {.name = "radius", .kind = K::Real, .unit = "m", .doc = "outer radius of the domain (q = 1 within half of it)",
       .min = 0.0, .min_exclusive = true},
  };
  Registry<Probe>::instance().add(
      {.name = "j_integral",
       .summary = "energy release rate J and K = sqrt(J E') of a crack tip, from a domain integral",
       .citation = "Moran & Shih 1987; Eischen 1987; Hu, Ha, Bobaru & Silling 2012; Lehoucq & Silling 2008",
       .params = std::move(params),
       .make =
           [](const ParamValues& p) {
             const auto& q = p.reals("point");
             std::optional<V2> point;
             if (q.size() == 2) point = V2{q[0], q[1]};
             return std::make_unique<JIntegral>(point, p.integer("crack"), p.real("radius"));
           },
       .check = check_probe,
       .in_every_run = false});
}

}  // namespace pdlab
