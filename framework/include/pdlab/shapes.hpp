// Shapes on the lattice: the Shape plugin family (models/shape/*.cpp: rectangle, polygon, circle,
// ellipse, annulus), a body built from the [geometry] shape and its [[geometry.add]] and
// [[geometry.subtract]] tables in file order, and named [[region]]s. The lattice of spacing dx is
// anchored at the body's bounding-box corner; its points are the cell centres inside the body
// (with boundary_volume = "cut": every cell that overlaps the body, with the fraction inside as
// its volume), numbered row by row (docs/model.md, "Shapes").
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "pdlab/config.hpp"
#include "pdlab/model.hpp"
#include "pdlab/registry.hpp"

namespace pdlab {

struct Segment {
  double ax = 0, ay = 0, bx = 0, by = 0;
};

// A closed region of the plane. Called at set-up only (lattice, regions, boundary lengths).
class Shape {
public:
  virtual ~Shape() = default;
  virtual bool contains(double x, double y) const = 0;
  virtual Box bounds() const = 0;
  virtual double area() const = 0;  // exact [m^2]
  // The boundary as segments no longer than h [m] (appended to out).
  virtual void boundary(double h, std::vector<Segment>& out) const = 0;
};

// The most vertices a polygon may have (the loader checks them pairwise for self-intersection).
inline constexpr size_t kMaxPolygonVertices = 2000;

// A shape plugin built from a ShapeSpec; a plugin's refusal names `file`.
std::unique_ptr<Shape> make_shape(const ShapeSpec& spec, const std::string& file);

// The body: the [geometry] shape, then each add (union) and subtract (difference) in file order.
class Body {
public:
  explicit Body(const ExperimentConfig& cfg);
  bool contains(double x, double y) const;
  Box bounds() const { return bounds_; }
  // Whether the body is the [geometry] rectangle from the origin alone (the full grid).
  bool plain_rectangle() const { return plain_; }
  // The pieces of the shapes' boundaries that bound the body, as segments no longer than h.
  std::vector<Segment> boundary(double h) const;

private:
  struct Op {
    std::unique_ptr<Shape> shape;
    bool add = true;
  };
  std::vector<Op> ops_;
  Box bounds_;
  bool plain_ = false;
};

// The lattice points of the body: coordinates, volumes (full cells, or the fraction of a cell
// inside with boundary_volume = "cut") and the lattice map (model.hpp). Throws InputError when
// no point is left.
void build_lattice(const ExperimentConfig& cfg, Points& P);

// The points' pieces: groups connected through the lattice's 8-neighbourhood.
size_t count_pieces(const Points& P);
// The area the points cover: their volumes over the thickness [m^2].
double body_area(const Points& P);

struct PointSet;
struct PointCloud;

// The named regions of the experiment ([[region]]), by name, and the named sets of the body's
// mesh or point file (a Gmsh physical group, a point file's region): as a region, a set is the
// part of the plane nearer to one of its points than to any other point of the body, so it holds
// exactly its own points.
class Regions {
public:
  explicit Regions(const ExperimentConfig& cfg);
  const Shape& get(const std::string& name) const;  // std::out_of_range when unknown
  // The mesh's or point file's set of that name; nullptr for a [[region]] or an unknown name.
  const PointSet* set(const std::string& name) const;

private:
  std::vector<std::pair<std::string, std::unique_ptr<Shape>>> shapes_;
  std::shared_ptr<const PointCloud> cloud_;
  std::vector<std::pair<std::string, const PointSet*>> sets_;
};

// The shape of the region `name` (a [[region]], or a set as Regions describes); std::out_of_range when unknown.
std::unique_ptr<Shape> region_shape(const ExperimentConfig& cfg, const std::string& name);

// Points on the body's boundary (a lattice neighbour in one of the four axis directions is not a
// point) that lie in `region`, and the length of the body's boundary inside the region [m].
std::vector<uint32_t> boundary_points_in(const Points& P, const Shape& region);
double boundary_length_in(const ExperimentConfig& cfg, const Shape& region, double dx);

}  // namespace pdlab
