// Crack tracking from the damage field, at every history sample, with the measures of
// pdlab/cracks.hpp: per pre-crack, each tip's damage front (located below a grid spacing), its
// growth beyond the front at t = 0, its speed (the least-squares slope of the growth over
// output.speed_window) and where it branches; the crack's length is the pre-crack's plus its
// tips' growth. At the end of the run each crack's path is a polyline (crack_path below), the
// one definition validation compares, and summary.json gets the energy dissipated per unit of
// new crack area beside the fracture energy G0 of the material at each tip.
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <numbers>
#include <queue>

#include <fmt/core.h>

#include "pdlab/observer.hpp"
#include "pdlab/cracks.hpp"
#include "pdlab/material.hpp"

namespace pdlab {
namespace {

double segment_distance(double px, double py, const std::array<double, 2>& a, const std::array<double, 2>& b) {
  const double vx = b[0] - a[0], vy = b[1] - a[1];
  const double l2 = vx * vx + vy * vy;
  const double t = l2 > 0 ? std::clamp(((px - a[0]) * vx + (py - a[1]) * vy) / l2, 0.0, 1.0) : 0.0;
  return std::hypot(a[0] + t * vx - px, a[1] + t * vy - py);
}

// Each damaged point (damage >= level) connected to a pre-crack belongs to the nearest pre-crack
// along the damaged region (multi-source Dijkstra over the 8-neighbourhood, seeded at damaged
// points within 1.5 dx of each segment); the points are binned by that distance in bins of
// max(dx, 1 mm), and each bin's centroid is one node of the crack's polyline, which starts at
// the pre-crack's `to` end. A pre-crack with a tip at each end (neither on the body's edge) has a
// wing at each: its seeds are split at the segment's middle, each wing binned on its own, and the
// polyline runs from the far end of the `from` wing through `from` and `to` to the far end of the
// `to` wing. On no lattice: over the near points (cloud_geometry.hpp), seeded
// within 1.5 of a point's own spacing, the steps their distances, the bins of max(mean spacing, 1 mm).
std::vector<std::vector<std::array<double, 2>>> crack_paths(const System& S, const std::vector<double>& D, double level,
                                                            const NearPoints* near) {
  const Points& P = S.grid();
  const auto& cracks = S.config().cracks;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> dist(P.n, inf);
  std::vector<int> label(P.n, -1);
  using Item = std::pair<double, size_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  // label 2 k: crack k's `to` wing (its only one unless both ends are tips), 2 k + 1: its `from` wing.
  std::vector<uint8_t> two_tips(cracks.size(), 0);
  for (size_t k = 0; k < cracks.size(); ++k) {
    const auto& c = cracks[k];
    two_tips[k] = !on_body_edge(P, c.from) && !on_body_edge(P, c.to);
    const double vx = c.to[0] - c.from[0], vy = c.to[1] - c.from[1], l2 = vx * vx + vy * vy;
    for (size_t i = 0; i < P.n; ++i)
      if (D[i] >= level && segment_distance(P.x[i], P.y[i], c.from, c.to) <= 1.5 * P.spacing(i)) {
        const bool from_half = two_tips[k] && l2 > 0 && ((P.x[i] - c.from[0]) * vx + (P.y[i] - c.from[1]) * vy) < 0.5 * l2;
        dist[i] = 0.0, label[i] = static_cast<int>(2 * k + (from_half ? 1 : 0));
        heap.push({0.0, i});
      }
  }
  while (!heap.empty()) {
    const double d = heap.top().first;  // not a structured binding: clang 14 lets no lambda capture one
    const size_t i = heap.top().second;
    heap.pop();
    if (d > dist[i]) continue;
    const auto relax = [&](size_t q, double w) {
      if (D[q] >= level && w < dist[q]) dist[q] = w, label[q] = label[i], heap.push({w, q});
    };
    if (!P.on_lattice) {
      near->each(i, [&](size_t q) { relax(q, d + std::hypot(P.x[q] - P.x[i], P.y[q] - P.y[i])); });
      continue;
    }
    const int ii = P.col(i), jj = P.row(i);
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        const long at = P.at(ii + di, jj + dj);
        if ((di == 0 && dj == 0) || at < 0) continue;
        relax(static_cast<size_t>(at), d + std::hypot(di, dj) * P.dx);
      }
  }
  const double bin = std::max(P.dx, 1.0e-3);
  // The nodes of one wing (label), bin 0 (the pre-crack's own band) left out.
  const auto wing = [&](int lab) {
    std::vector<std::array<double, 3>> acc;  // per bin: sum x, sum y, count
    for (size_t i = 0; i < P.n; ++i) {
      if (label[i] != lab) continue;
      const size_t b = static_cast<size_t>(dist[i] / bin);
      if (b >= acc.size()) acc.resize(b + 1, {0.0, 0.0, 0.0});
      acc[b][0] += P.x[i], acc[b][1] += P.y[i], acc[b][2] += 1;
    }
    std::vector<std::array<double, 2>> nodes;
    for (size_t b = 1; b < acc.size(); ++b)
      if (acc[b][2] > 0) nodes.push_back({acc[b][0] / acc[b][2], acc[b][1] / acc[b][2]});
    return nodes;
  };
  std::vector<std::vector<std::array<double, 2>>> paths(cracks.size());
  for (size_t k = 0; k < cracks.size(); ++k) {
    if (two_tips[k]) {
      const auto back = wing(static_cast<int>(2 * k + 1));
      paths[k].assign(back.rbegin(), back.rend());
      paths[k].push_back(cracks[k].from);
    }
    paths[k].push_back(cracks[k].to);
    for (const auto& p : wing(static_cast<int>(2 * k))) paths[k].push_back(p);
  }
  return paths;
}

struct Tip {
  Point2 end{}, dir{};            // the pre-crack's end and its outward direction
  std::optional<Point2> other;    // the crack's other tip, if it has one
  double front0 = 0;              // the damage front's distance at t = 0
  double growth = 0;              // the largest front - front0 so far [m]
  Point2 position{};              // the front now
  std::deque<std::pair<double, double>> samples;  // (t, growth) within the speed window
  double speed = 0, max_speed = 0;
  std::optional<double> branch_time;
  Point2 branch_at{};
};

struct Track {
  double length0 = 0;
  std::vector<Tip> tips;
  double length() const {
    double l = length0;
    for (const auto& t : tips) l += t.growth;
    return l;
  }
  const Tip* lead() const {  // the tip that grew most
    const Tip* b = nullptr;
    for (const auto& t : tips)
      if (!b || t.growth > b->growth) b = &t;
    return b;
  }
  double max_speed() const {
    double m = 0;
    for (const auto& t : tips) m = std::max(m, t.max_speed);
    return m;
  }
};

// The tips of a crack: its ends that do not lie on the body's edge (on_body_edge).
Track make_track(const CrackSpec& c, const Points& P) {
  Track tr;
  tr.length0 = std::hypot(c.to[0] - c.from[0], c.to[1] - c.from[1]);
  const auto inside = [&](const Point2& e) { return !on_body_edge(P, e); };
  const Point2 u{(c.to[0] - c.from[0]) / tr.length0, (c.to[1] - c.from[1]) / tr.length0};
  const bool a = inside(c.from), b = inside(c.to);
  const auto tip = [](const Point2& end, const Point2& dir, const std::optional<Point2>& other) {
    Tip t;
    t.end = end, t.dir = dir, t.other = other, t.position = end;
    return t;
  };
  if (b) tr.tips.push_back(tip(c.to, u, a ? std::optional<Point2>(c.from) : std::nullopt));
  if (a) tr.tips.push_back(tip(c.from, {-u[0], -u[1]}, b ? std::optional<Point2>(c.to) : std::nullopt));
  return tr;
}

nlohmann::json point_json(const Point2& p) { return {p[0], p[1]}; }
Point2 point_of(const nlohmann::json& j) { return {j.at(0).get<double>(), j.at(1).get<double>()}; }

// The angle [degrees] from the tip's outward direction to the chord from its end to its front,
// counter-clockwise positive; nullopt before the tip grew.
std::optional<double> tip_angle(const Tip& t) {
  if (t.growth <= 0) return std::nullopt;
  const double bx = t.position[0] - t.end[0], by = t.position[1] - t.end[1];
  return std::atan2(t.dir[0] * by - t.dir[1] * bx, t.dir[0] * bx + t.dir[1] * by) * 180.0 / std::numbers::pi;
}

class CrackObserver final : public Observer, public CrackTips {
public:
  std::vector<TipState> tips(size_t crack) const override {
    std::vector<TipState> out;
    if (crack < tracks_.size())
      for (const Tip& t : tracks_[crack].tips) out.push_back({t.end, t.dir, t.position, t.growth});
    return out;
  }
  std::string name() const override { return "cracks"; }
  // Its summary reads the energy the energy observer's summary wrote (energy.dissipated).
  std::vector<std::string> after() const override { return {"energy"}; }

  void start(RunContext& c) override {
    sys_ = &c.sys;
    if (c.resumed) return;
    tracks_.clear();
    for (const auto& cs : c.cfg.cracks) tracks_.push_back(make_track(cs, c.sys.points()));
    broken_ = c.sys.total_broken_directed();
    measure(c, c.integ.time(), true);
  }

  void sample(RunContext& c, const Stop& s) override {
    if (!s.history) return;
    broken_ = c.sys.total_broken_directed();
    measure(c, s.t, false);
  }

  void columns(std::vector<HistoryColumn>& cols) override {
    cols.push_back({"broken_bonds", "1", [this] { return std::optional<double>(static_cast<double>(broken_ / 2)); }, 0, true});
    cols.push_back({"crack_tip_x", "m", [this] { return main_value(0); }, 6});
    cols.push_back({"crack_tip_y", "m", [this] { return main_value(1); }, 6});
    cols.push_back({"crack_length", "m", [this] { return main_value(2); }, 6});
    cols.push_back({"crack_speed", "m/s", [this] { return main_value(3); }, 6});
    for (size_t c = 0; c < tracks_.size(); ++c) {
      cols.push_back({fmt::format("crack{}_length", c), "m", [this, c] { return std::optional<double>(tracks_[c].length()); }, 6});
      for (size_t k = 0; k < tracks_[c].tips.size(); ++k) {
        const std::string p = fmt::format("crack{}_tip{}_", c, k);
        cols.push_back({p + "x", "m", [this, c, k] { return std::optional<double>(tracks_[c].tips[k].position[0]); }, 6});
        cols.push_back({p + "y", "m", [this, c, k] { return std::optional<double>(tracks_[c].tips[k].position[1]); }, 6});
        cols.push_back({p + "growth", "m", [this, c, k] { return std::optional<double>(tracks_[c].tips[k].growth); }, 6});
        cols.push_back({p + "speed", "m/s", [this, c, k] { return std::optional<double>(tracks_[c].tips[k].speed); }, 6});
      }
    }
  }

  void save(nlohmann::json& m, Checkpoint&, const std::string&) const override {
    m = nlohmann::json::array();
    for (const auto& tr : tracks_) {
      nlohmann::json tips = nlohmann::json::array();
      for (const auto& t : tr.tips) {
        nlohmann::json smp = nlohmann::json::array();
        for (const auto& [ts, g] : t.samples) smp.push_back({ts, g});
        tips.push_back({{"end", point_json(t.end)}, {"dir", point_json(t.dir)},
                        {"other", t.other ? point_json(*t.other) : nlohmann::json(nullptr)}, {"front0", t.front0},
                        {"growth", t.growth}, {"position", point_json(t.position)}, {"samples", smp}, {"speed", t.speed},
                        {"max_speed", t.max_speed}, {"branch_time", json_or_null(t.branch_time)},
                        {"branch_at", point_json(t.branch_at)}});
      }
      m.push_back({{"length0", tr.length0}, {"tips", tips}});
    }
  }
  void restore(const nlohmann::json& m, const Checkpoint&, const std::string&) override {
    tracks_.clear();
    for (const auto& j : m) {
      Track tr;
      tr.length0 = j.at("length0").get<double>();
      for (const auto& q : j.at("tips")) {
        Tip t;
        t.end = point_of(q.at("end")), t.dir = point_of(q.at("dir"));
        if (!q.at("other").is_null()) t.other = point_of(q.at("other"));
        t.front0 = q.at("front0").get<double>(), t.growth = q.at("growth").get<double>();
        t.position = point_of(q.at("position"));
        for (const auto& p : q.at("samples")) t.samples.emplace_back(p[0].get<double>(), p[1].get<double>());
        t.speed = q.at("speed").get<double>(), t.max_speed = q.at("max_speed").get<double>();
        t.branch_time = opt_of(q.at("branch_time"));
        t.branch_at = point_of(q.at("branch_at"));
        tr.tips.push_back(std::move(t));
      }
      tracks_.push_back(std::move(tr));
    }
  }

  // Over MPI ranks: rank 0 tracks the cracks, on the damage field gathered there.
  void finish(RunContext& c, RunEnd&) override {
    if (tracks_.empty()) return;
    const std::vector<double> D = c.system.grid_damage();
    if (c.ranks.writer()) paths_ = crack_paths(c.sys, D, c.cfg.output.tip_damage, near(c.sys.grid()));
  }

  void summarize(const RunContext& c, nlohmann::json& s) const override {
    using nlohmann::json;
    json cj;
    cj["initiation_time"] = json_or_null(c.sys.global_initiation_time());
    const Track* main = main_track();
    const Tip* lead = main ? main->lead() : nullptr;
    cj["tip"] = lead ? point_json(lead->position) : json(nullptr);
    cj["length"] = main ? json(main->length()) : json(nullptr);
    cj["max_speed"] = main ? json(main->max_speed()) : json(nullptr);
    double growth = 0;
    json per = json::array();
    for (size_t k = 0; k < tracks_.size(); ++k) {
      const Track& tr = tracks_[k];
      json tips = json::array();
      for (const auto& t : tr.tips) {
        growth += t.growth;
        tips.push_back({{"end", point_json(t.end)}, {"position", point_json(t.position)}, {"growth", t.growth},
                        {"max_speed", t.max_speed}, {"angle", json_or_null(tip_angle(t))},
                        {"branch_time", json_or_null(t.branch_time)},
                        {"branch_point", t.branch_time ? point_json(t.branch_at) : json(nullptr)},
                        {"G0", c.sys.model().material().at(t.position[0], t.position[1]).G0}});
      }
      json path = json::array();
      if (k < paths_.size())
        for (const auto& p : paths_[k]) path.push_back(point_json(p));
      const Tip* l = tr.lead();
      per.push_back({{"from", point_json(c.cfg.cracks[k].from)}, {"to", point_json(c.cfg.cracks[k].to)},
                     {"length0", tr.length0}, {"length", tr.length()}, {"max_speed", tr.max_speed()},
                     {"tip", l ? point_json(l->position) : json(nullptr)},
                     {"angle", l ? json_or_null(tip_angle(*l)) : json(nullptr)}, {"tips", tips}, {"path", path}});
    }
    cj["cracks"] = per;
    cj["path_time"] = c.integ.time();
    // Energy dissipated (energy.cpp: work + initial energy - kinetic - strain) per unit of new
    // crack area, beside the tips' G0.
    const double area = growth * c.sys.points().thickness;
    const bool have = s.contains("energy") && s["energy"].contains("dissipated") && area > 0;
    cj["dissipated_energy_per_area"] = have ? json(s["energy"]["dissipated"].get<double>() / area) : json(nullptr);
    s["crack"] = cj;
    s["broken_bonds"] = c.sys.total_broken_directed() / 2;
  }

private:
  void measure(RunContext& c, double t, bool initial) {
    if (tracks_.empty()) return;
    const std::vector<double> D = c.system.grid_damage();  // over MPI ranks: on the writer only
    if (!c.ranks.writer()) return;
    const Points& P = c.sys.grid();
    const double level = c.cfg.output.tip_damage, window = c.cfg.output.speed_window;
    for (size_t k = 0; k < tracks_.size(); ++k) {
      if (tracks_[k].tips.empty()) continue;
      const auto& cs = c.cfg.cracks[k];
      const std::vector<uint8_t> region = crack_region(P, D, level, cs.from, cs.to, near(P));
      for (Tip& tip : tracks_[k].tips) {
        const auto f = damage_front(P, D, level, region, tip.end, tip.dir, tip.other, c.sys.horizon(), near(P));
        const double front = f ? f->distance : tip.front0;
        if (initial) tip.front0 = front;
        if (front - tip.front0 > tip.growth) tip.growth = front - tip.front0, tip.position = f->position;
        if (initial) tip.position = f ? f->position : tip.end;
        tip.samples.emplace_back(t, tip.growth);
        while (tip.samples.size() > 2 && t - tip.samples.front().first > window * (1 + 1e-9)) tip.samples.pop_front();
        tip.speed = least_squares_slope(tip.samples);
        if (t - tip.samples.front().first >= window * (1 - 1e-9)) tip.max_speed = std::max(tip.max_speed, tip.speed);
        if (!tip.branch_time && tip.growth > 0)
          if (const auto b = branch_point(P, region, tip.end, tip.dir, tip.other, c.sys.horizon(), near(P)))
            tip.branch_time = t, tip.branch_at = *b;
      }
    }
  }

  // The whole body's near points on no lattice, built at the first use (nullptr on a lattice).
  const NearPoints* near(const Points& P) {
    if (P.on_lattice) return nullptr;
    if (!near_) near_ = near_points(P);
    return &*near_;
  }

  const Track* main_track() const {
    const Track* main = nullptr;
    for (const auto& tr : tracks_)
      if (!main || tr.length() > main->length()) main = &tr;
    return main;
  }
  std::optional<double> main_value(int which) const {
    const Track* m = main_track();
    const Tip* t = m ? m->lead() : nullptr;
    if (!t) return std::nullopt;
    if (which == 2) return m->length();
    if (which == 3) {
      double sp = 0;
      for (const auto& q : m->tips) sp = std::max(sp, q.speed);
      return sp;
    }
    return t->position[static_cast<size_t>(which)];
  }

  std::vector<Track> tracks_;
  std::vector<std::vector<std::array<double, 2>>> paths_;
  std::optional<NearPoints> near_;
  const System* sys_ = nullptr;
  size_t broken_ = 0;  // directed bonds broken by fracture, all ranks, at the last sample
};

}  // namespace

void register_cracks_observer() {
  Registry<Observer>::instance().add({.name = "cracks",
                                      .summary = "crack tips, lengths, speeds, branching and paths from the damage field",
                                      .citation = "",
                                      .params = {},
                                      .make = [](const ParamValues&) { return std::make_unique<CrackObserver>(); },
                                      .check = nullptr,
                                      .in_every_run = true});
}

}  // namespace pdlab
