// Points from a Gmsh geometry script or mesh through Gmsh's C++ API: the module libpdlab_gmsh.so
// (built only with Gmsh, GPL-2.0-or-later; the module falls under that licence). One point per
// 2D element at the centroid of the polygon of its corner nodes, with that polygon's area (the
// way Peridigm turns an Exodus mesh into points, one per element); physical surfaces become
// regions, physical curves the sets of points whose element shares an edge with the curve.
// Gmsh prints nothing (General.Terminal = 0) and its errors come back as one InputError line.
#include <gmsh.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <unordered_map>

#include <fmt/core.h>

#include "gmsh_mesh.hpp"
#include "pdlab/error.hpp"

namespace pdlab::detail {

namespace {

// Gmsh keeps one global model: one reader at a time.
std::mutex gmsh_mutex;

struct Session {
  Session() {
    gmsh::initialize(0, nullptr, false);  // no user configuration files
    gmsh::option::setNumber("General.Terminal", 0);
    // Errors are logged, not thrown (the API's default, 2, throws from inside Gmsh's parallel
    // mesher, which terminates the process) and never exit; guarded() reads them from the log.
    gmsh::option::setNumber("General.AbortOnError", 0);
    gmsh::logger::start();
  }
  ~Session() {
    try {
      gmsh::logger::stop();
      gmsh::finalize();
    } catch (...) {
    }
  }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

// Gmsh's first error message since the session began (one line, without "Error: ").
std::string first_error() {
  std::vector<std::string> log;
  try {
    gmsh::logger::get(log);
  } catch (...) {
  }
  for (const std::string& l : log)
    if (l.rfind("Error", 0) == 0) {
      std::string e = l.substr(l.find_first_not_of(": ", 5) == std::string::npos ? l.size() : l.find_first_not_of(": ", 5));
      return e.substr(0, e.find('\n'));
    }
  return {};
}

// Runs a Gmsh call; an exception or a logged error becomes "path: gmsh: <first error line>".
template <class F>
void guarded(const std::string& path, F&& call) {
  bool threw = false;
  try {
    call();
  } catch (...) {
    threw = true;
  }
  const std::string e = first_error();
  if (threw || !e.empty()) throw InputError(path, 0, "", "gmsh: " + (e.empty() ? std::string("failed without a message") : e));
}

struct Node {
  double x, y, z;
};

// The physical groups of dimension dim: (tag, name, entity tags), in tag order.
struct Group {
  int tag;
  std::string name;
  std::vector<int> entities;
};

std::vector<Group> physical_groups(int dim) {
  gmsh::vectorpair dt;
  gmsh::model::getPhysicalGroups(dt, dim);
  std::vector<Group> out;
  for (const auto& [d, tag] : dt) {
    Group g{tag, {}, {}};
    gmsh::model::getPhysicalName(d, tag, g.name);
    if (g.name.empty()) g.name = std::to_string(tag);
    gmsh::model::getEntitiesForPhysicalGroup(d, tag, g.entities);
    std::sort(g.entities.begin(), g.entities.end());
    out.push_back(std::move(g));
  }
  std::sort(out.begin(), out.end(), [](const Group& a, const Group& b) { return a.tag < b.tag; });
  return out;
}

std::unordered_map<size_t, Node> node_table() {
  std::vector<size_t> tags;
  std::vector<double> xyz, param;
  gmsh::model::mesh::getNodes(tags, xyz, param, -1, -1, false, false);
  std::unordered_map<size_t, Node> nodes;
  nodes.reserve(tags.size());
  for (size_t k = 0; k < tags.size(); ++k) nodes[tags[k]] = {xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]};
  return nodes;
}

uint64_t edge_key(size_t a, size_t b) {
  return (static_cast<uint64_t>(std::min(a, b)) << 32) ^ static_cast<uint64_t>(std::max(a, b));
}

// The cloud's points: one per 2D element of the surfaces taken, in surface tag order, then
// element order; corner holds each point's corner node tags (offsets in corner_at).
struct Elements {
  std::vector<size_t> corner;
  std::vector<size_t> corner_at{0};
};

// Calls f(nn, primary, v) for every element of dimension `dim` on entity `tag`: nn its nodes,
// primary its corner nodes, v its node tags.
template <class F>
void for_each_element(int dim, int tag, F&& f) {
  std::vector<int> types;
  std::vector<std::vector<size_t>> tags, conn;
  gmsh::model::mesh::getElements(types, tags, conn, dim, tag);
  for (size_t t = 0; t < types.size(); ++t) {
    std::string name;
    int edim = 0, order = 0, nn = 0, primary = 0;
    std::vector<double> local;
    gmsh::model::mesh::getElementProperties(types[t], name, edim, order, nn, local, primary);
    for (size_t e = 0; e < tags[t].size(); ++e) f(nn, primary, conn[t].data() + e * static_cast<size_t>(nn));
  }
}

// Appends the points of surface `s` (region `region`) to c, checking that it lies in one plane z.
void surface_points(const std::string& path, int s, int32_t region, const std::unordered_map<size_t, Node>& nodes,
                    PointCloud& c, Elements& el, double& z0) {
  for_each_element(2, s, [&](int nn, int primary, const size_t* v) {
    if (primary < 3 || nn <= 0) return;
    // The polygon of the corner nodes, relative to its first corner (for round-off).
    const Node& p0 = nodes.at(v[0]);
    double a2 = 0, cx = 0, cy = 0;
    for (int k = 0; k < primary; ++k) {
      const Node& p = nodes.at(v[k]);
      const Node& q = nodes.at(v[(k + 1) % primary]);
      if (std::isnan(z0)) z0 = p.z;
      if (std::abs(p.z - z0) > 1e-9 * (1 + std::abs(z0) + std::abs(p.x - p0.x) + std::abs(p.y - p0.y)))
        throw InputError(path, 0, "", fmt::format("node {} lies at z = {}, off the plane z = {} (expected a 2D mesh in one plane)", v[k], p.z, z0));
      const double px = p.x - p0.x, py = p.y - p0.y, qx = q.x - p0.x, qy = q.y - p0.y;
      const double w = px * qy - qx * py;
      a2 += w, cx += (px + qx) * w, cy += (py + qy) * w;
    }
    c.x.push_back(a2 != 0 ? p0.x + cx / (3 * a2) : p0.x);
    c.y.push_back(a2 != 0 ? p0.y + cy / (3 * a2) : p0.y);
    c.area.push_back(std::abs(a2) / 2);
    c.region.push_back(region);
    el.corner.insert(el.corner.end(), v, v + primary);
    el.corner_at.push_back(el.corner.size());
  });
}

// The points of the elements that share an edge with a line element of each physical curve.
// The curve's length is the sum of its line elements' chords.
void curve_sets(const std::vector<Group>& curves, const Elements& el, const std::unordered_map<size_t, Node>& nodes,
                PointCloud& c) {
  for (const Group& g : curves) {
    std::vector<uint64_t> edges;
    double length = 0;
    for (int curve : g.entities) {
      for_each_element(1, curve, [&](int nn, int, const size_t* v) {
        if (nn < 2) return;
        edges.push_back(edge_key(v[0], v[1]));
        const Node& a = nodes.at(v[0]);
        const Node& b = nodes.at(v[1]);
        length += std::hypot(b.x - a.x, b.y - a.y);
      });
    }
    std::sort(edges.begin(), edges.end());
    PointSet set{g.name, 1, {}, length};
    for (size_t i = 0; i + 1 < el.corner_at.size(); ++i) {
      const size_t a = el.corner_at[i], m = el.corner_at[i + 1] - a;
      for (size_t k = 0; k < m; ++k)
        if (std::binary_search(edges.begin(), edges.end(), edge_key(el.corner[a + k], el.corner[a + (k + 1) % m]))) {
          set.points.push_back(static_cast<uint32_t>(i));
          break;
        }
    }
    c.sets.push_back(std::move(set));
  }
}

// The cloud of the model Gmsh holds (opened, and meshed where it came from a .geo).
PointCloud model_points(const std::string& path) {
  PointCloud c;
  std::vector<int> types3;
  std::vector<std::vector<size_t>> tags3, conn3;
  gmsh::model::mesh::getElements(types3, tags3, conn3, 3, -1);
  for (const auto& t : tags3)
    if (!t.empty()) throw InputError(path, 0, "", "a 3D mesh (expected 2D elements in the x-y plane only)");
  const std::unordered_map<size_t, Node> nodes = node_table();
  const std::vector<Group> surfaces = physical_groups(2), curves = physical_groups(1);
  // The surfaces taken: those of the physical surfaces, else every surface (region "body").
  std::vector<int> taken;
  if (surfaces.empty()) {
    gmsh::vectorpair dt;
    gmsh::model::getEntities(dt, 2);
    for (const auto& p : dt) taken.push_back(p.second);
    c.region_names = {"body"};
  }
  for (const Group& g : surfaces) {
    taken.insert(taken.end(), g.entities.begin(), g.entities.end());
    c.region_names.push_back(g.name);
  }
  std::sort(taken.begin(), taken.end());
  taken.erase(std::unique(taken.begin(), taken.end()), taken.end());
  Elements el;
  double z0 = std::nan("");
  std::vector<size_t> first_of;  // the first point of each taken surface
  for (int s : taken) {
    // A surface's region: the first physical surface (in tag order) that holds it.
    int32_t region = 0;
    for (size_t k = 0; k < surfaces.size(); ++k)
      if (std::binary_search(surfaces[k].entities.begin(), surfaces[k].entities.end(), s)) {
        region = static_cast<int32_t>(k);
        break;
      }
    first_of.push_back(c.size());
    surface_points(path, s, region, nodes, c, el, z0);
  }
  first_of.push_back(c.size());
  if (c.size() == 0) throw InputError(path, 0, "", "the mesh has no 2D elements (expected triangles or quadrangles on a surface)");
  for (const Group& g : surfaces) {
    PointSet set{g.name, 2, {}};
    for (size_t k = 0; k < taken.size(); ++k)
      if (std::binary_search(g.entities.begin(), g.entities.end(), taken[k]))
        for (size_t i = first_of[k]; i < first_of[k + 1]; ++i) set.points.push_back(static_cast<uint32_t>(i));
    c.sets.push_back(std::move(set));
  }
  curve_sets(curves, el, nodes, c);
  for (size_t a = 0; a < c.sets.size(); ++a)
    for (size_t b = a + 1; b < c.sets.size(); ++b)
      if (c.sets[a].name == c.sets[b].name)
        throw InputError(path, 0, "", fmt::format("two physical groups are named '{}' (expected distinct names)", c.sets[a].name));
  return c;
}

}  // namespace

}  // namespace pdlab::detail

extern "C" void pdlab_gmsh_points(const std::string& path, pdlab::PointCloud& out) {
  using namespace pdlab;
  using namespace pdlab::detail;
  const std::lock_guard<std::mutex> lock(gmsh_mutex);
  const Session session;
  guarded(path, [&] { gmsh::open(path); });
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (ext == ".geo") guarded(path, [] { gmsh::model::mesh::generate(2); });
  try {
    out = model_points(path);
  } catch (const InputError&) {
    throw;
  } catch (...) {
    const std::string e = first_error();
    throw InputError(path, 0, "", "gmsh: " + (e.empty() ? std::string("failed without a message") : e));
  }
}
