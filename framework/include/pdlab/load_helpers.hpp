// Pieces the load plugins share (models/load/*.cpp), for in-tree and out-of-tree loads alike:
// point selection by box or by edge segment, the common `history` parameter, and the checks a
// load's parameters get when the experiment file is read.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pdlab/config.hpp"
#include "pdlab/params.hpp"
#include "pdlab/plugins.hpp"

namespace pdlab {

class Section;

// The ParamSpec of the `history` key every load kind takes: [[t, factor], ...], piecewise linear,
// the factor held before the first and after the last point; absent: a constant 1.
ParamSpec history_param_spec();
// The history of a load's parameters (empty: constant 1).
History history_of(const ParamValues& p);
// Checks at file reading: the history's times (>= 0, strictly increasing).
void check_history(const ParamValues& p, Section& s);

// A box [[x0, y0], [x1, y1]] [m] from a Pairs parameter; check_box: x0 <= x1, y0 <= y1, and the
// box overlaps the plate.
Box box_of(const ParamValues& p, const std::string& name);
void check_box(const ParamValues& p, const std::string& name, const ExperimentConfig& cfg, Section& s);

class Shape;

// The points whose cell centre lies in the box; the outer layer of points of an edge
// ("top", "bottom", "left", "right": the outermost point of each lattice column or row, the
// outer row or column of a full grid; on no lattice the points within half their spacing of the
// body's outer extent across their own stretch of the edge, docs/experiment-format.md) with their
// position along it, from the body's bounding-box corner, in [a, b] [m].
std::vector<uint32_t> points_in_box(const Points& P, const Box& b);
std::vector<uint32_t> points_on_edge(const Points& P, const std::string& edge, double a, double b);
// The points whose cell centre lies in a shape; those in the load's region (ctx.spec.region).
std::vector<uint32_t> points_in(const Points& P, const Shape& region);
std::vector<uint32_t> region_points(const Load::SetupContext& ctx);
// A traction's points in its region: the body's boundary points there (a lattice neighbour in
// one of the four axis directions missing); `scale` [1/m] turns a traction [Pa] into the body
// force density that gives them together traction x (the boundary's length inside the region) x
// thickness. Throws (naming the region key) when there is no such point.
std::vector<uint32_t> region_boundary(const Load::SetupContext& ctx, double& scale);
// The length of an edge of the plate as the experiment gives it [m].
double edge_length(const ExperimentConfig& cfg, const std::string& edge);

// The ParamSpecs of a load's `box` ([[x0, y0], [x1, y1]], required) and of a required 2-vector
// parameter ([a, b] in `unit`, `doc` saying what it is at factor 1).
ParamSpec box_param_spec();
ParamSpec vector_param_spec(const std::string& name, const std::string& unit, const std::string& doc);
// Checks at file reading of a box load: its box, and its history where it takes one.
void check_box_load(const ParamValues& p, const ExperimentConfig& cfg, Section& s);
// A box load's `components` (["x"], ["y"] or both; default both, `doc` saying what it does to
// them): its ParamSpec, its check at file reading (with the box's), and its bit mask (bit c:
// component c, 0 = x, 1 = y).
ParamSpec components_param_spec(const std::string& doc);
void check_box_components(const ParamValues& p, const ExperimentConfig& cfg, Section& s);
uint8_t components_mask(const ParamValues& p);

// A load that acts on the points whose cell centre lies in its `box` parameter.
class BoxLoad : public Load {
public:
  explicit BoxLoad(const ParamValues& p);
  std::vector<uint32_t> select(const SetupContext& ctx) override;

private:
  Box box_;
};

// Throws the InputError of a load that selects no points, naming ctx.key.`key` and its line.
[[noreturn]] void no_points_selected(const Load::SetupContext& ctx, const std::string& key, const std::string& detail);

}  // namespace pdlab
