// The experiment file as typed structs: read and checked once (config.cpp), printed back by
// `pdlab check`. docs/experiment-format.md documents every key with its unit and default.
#pragma once
#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "pdlab/params.hpp"

namespace pdlab {

struct PointCloud;  // point_source.hpp

struct Box {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool contains(double x, double y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

// A shape table ([geometry], [[geometry.add]], [[geometry.subtract]], [[region]]): the shape
// plugin it names (shape = "...", shapes.hpp) and that plugin's keys, read from the same table.
struct ShapeSpec {
  std::string kind = "rectangle";
  ParamValues params;
  int line = 0;
};

// A [[region]]: a name and a shape.
struct RegionSpec {
  std::string name;
  ShapeSpec shape;
  int line = 0;
};

// A box or a named region, where a table selects points ([[no_fail]]).
struct Selector {
  Box box;
  std::string region;  // empty: the box
};

struct History {
  std::vector<std::array<double, 2>> points;  // (t, factor); empty = constant 1
  double factor(double t) const;
  double rate(double t) const;      // d factor / dt (right derivative)
  double integral(double t) const;  // int_0^t factor dt' [s]
  std::vector<double> corners() const;  // the times of its points after t = 0
};

struct PropsSpec {
  double E = 0, rho = 0;
  std::optional<double> G0, K_IC;
};

struct CrackSpec {
  std::array<double, 2> from{}, to{};
  int line = 0;
};

// A [[load]] table: its kind (a load plugin, plugins.hpp) and that plugin's parameters, the
// table's other keys.
struct LoadSpec {
  std::string kind;
  ParamValues params;
  std::string region;                  // region = "name": the points it selects instead of box or edge
  int line = 0;                        // the [[load]] table's line
  std::map<std::string, int> lines;    // the line of each key given
  int line_of(const std::string& key) const {
    const auto it = lines.find(key);
    return it == lines.end() ? line : it->second;
  }
};

// A [[probe]] table: its name, its kind (a probe plugin, observer.hpp; "arrival" when not
// given) and that kind's parameters, the table's other keys.
struct ProbeSpec {
  std::string name, kind = "arrival";
  ParamValues params;
  int line = 0;  // the [[probe]] table's line
};

// An [observer.<name>] table: an observer (observer.hpp) the run adds to those in every run, and
// its parameters (the table's keys).
struct ObserverSpec {
  std::string name;
  ParamValues params;
  int line = 0;
};

struct ExperimentConfig {
  std::string file;  // the experiment file it came from
  toml::table raw;   // the table after --set overrides (printed by `pdlab check`)

  struct {
    std::string name, title, source;
    std::vector<std::string> assumptions;
  } experiment;
  struct {
    std::string shape = "rectangle";
    // The rectangle from the origin: its length and width; any other body: its bounding box's.
    double length = 0, width = 0, thickness = 1;
    ShapeSpec body;                                 // the [geometry] shape
    std::vector<std::pair<bool, ShapeSpec>> ops;    // (add?, shape) of [[geometry.add]] / [[geometry.subtract]], in file order
    Box bounds;                                     // the body's bounding box [m] (the lattice is anchored at its corner)
    // shape = "mesh" or "points": the file (as given, relative to the experiment file) and its
    // points, read once with the experiment and renumbered along a Hilbert curve (cloud_neighbors.hpp);
    // bounds is then the box their square cells (sides sqrt(area)) span. Null for a lattice body.
    std::string file;
    std::shared_ptr<const PointCloud> cloud;
    bool from_points() const { return cloud != nullptr; }
    bool plain() const {
      const auto box = body.params.pair_lists.find("box");
      return shape == "rectangle" && ops.empty() && (box == body.params.pair_lists.end() || box->second.empty());
    }
  } geometry;
  std::vector<RegionSpec> regions;
  // Materials by region ([[material.region]]): later tables win where regions overlap, and
  // [material] holds every point no region claims.
  struct MaterialRegion {
    std::string region;
    std::string gradient, axis = "y";
    PropsSpec from, to;
    ParamValues params;
    int line = 0;
  };
  struct {
    double dx = 0;       // a point set's (shape = "mesh" or "points"): its mean spacing sqrt(area / points)
    double horizon = 0;  // resolved: m * dx or as given
    std::optional<long> m;
    bool partial_volume = true;
    bool cut_volume = false;  // boundary_volume = "cut": a boundary cell's volume is its part inside the body
  } discretization;
  struct {
    std::string gradient;
    std::string axis = "y";
    PropsSpec from, to;  // homogeneous: both equal the [material] values
    ParamValues params;
    std::vector<MaterialRegion> regions;
  } material;
  struct {
    std::string rhs = "bond_based", micromodulus = "conical", bond = "composite_weighted";
    std::string failure = "critical_stretch";
    bool fracture = true;
    ParamValues rhs_params, micromodulus_params, bond_params, failure_params;
  } model;
  std::vector<CrackSpec> cracks;
  std::vector<Selector> no_fail;
  std::vector<LoadSpec> loads;
  struct {
    std::string integrator = "velocity_verlet";
    double end = 0;
    std::optional<double> dt, safety;
    int dt_line = 0;  // line of time.dt: run_experiment's stability refusal names it
    bool allow_unstable = false;
    double energy_bound = 10;  // unstable when total energy > energy_bound * max(work, floor)
    ParamValues params;
  } time;
  struct {
    std::string dir;
    std::vector<double> snapshots;
    std::vector<std::string> fields;
    double history_interval = 0;
    double speed_window = 0;
    double tip_damage = 0.35;
    bool plots = true;
  } output;
  std::vector<ProbeSpec> probes;
  std::vector<ObserverSpec> observers;  // in the order of the file
};

// Parse `path`, apply `overrides` ("dotted.key=value", value in TOML syntax or a bare string),
// and check everything. Throws InputError.
ExperimentConfig load_experiment(const std::string& path, const std::vector<std::string>& overrides = {});
// The same from text already in memory (tests, fuzzing).
ExperimentConfig load_experiment_text(const std::string& text, const std::string& name,
                                      const std::vector<std::string>& overrides = {});
// Apply one "a.b.c=value" override to a table. Throws InputError.
void apply_override(toml::table& root, const std::string& assignment, const std::string& file);

}  // namespace pdlab
