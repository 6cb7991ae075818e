// Point clouds from files: the CSV and HDF5 point readers, the checks every cloud passes, its
// spacing summary, and read_mesh's front (the Gmsh part is the module libpdlab_gmsh.so, built from
// gmsh_mesh.cpp with Gmsh only, loaded on the first mesh read).
#include "pdlab/point_source.hpp"

#include <dlfcn.h>
#include <hdf5.h>
#include <omp.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <stdexcept>

#include <fmt/core.h>

#include "pdlab/bucket_grid.hpp"
#include "gmsh_mesh.hpp"
#include "pdlab/error.hpp"

namespace pdlab {

namespace fs = std::filesystem;

const PointSet* PointCloud::set(const std::string& name) const {
  for (const PointSet& s : sets)
    if (s.name == name) return &s;
  return nullptr;
}

bool mesh_reader_available() {
#ifdef PDLAB_HAVE_GMSH
  return true;
#else
  return false;
#endif
}

static std::string extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return e;
}

static void require_file(const std::string& path, const char* what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, 0, "", fmt::format("no such file (expected {})", what));
}

#ifdef PDLAB_HAVE_GMSH
// The Gmsh module beside this library (the build tree, or PREFIX/lib when installed), loaded
// once and never closed.
static PdlabGmshPoints gmsh_module() {
  static const PdlabGmshPoints f = [] {
    Dl_info info{};
    if (!dladdr(reinterpret_cast<void*>(&read_mesh), &info) || !info.dli_fname)
      throw std::runtime_error("cannot locate libpdlab to find the Gmsh module beside it");
    const std::string module = (fs::path(info.dli_fname).parent_path() / kPdlabGmshModule).string();
    void* h = dlopen(module.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* e = dlerror();
      throw std::runtime_error(fmt::format("cannot load the Gmsh module {}: {}", module, e ? e : "unknown dlopen error"));
    }
    auto* entry = reinterpret_cast<PdlabGmshPoints>(dlsym(h, "pdlab_gmsh_points"));
    if (!entry) throw std::runtime_error(fmt::format("{} has no entry point pdlab_gmsh_points", module));
    return entry;
  }();
  return f;
}
#endif

PointCloud read_mesh(const std::string& path) {
  const std::string ext = extension(path);
  if (ext != ".geo" && ext != ".msh")
    throw InputError(path, 0, "", fmt::format("expected a Gmsh file, .geo or .msh, got '{}'", ext));
  require_file(path, "a Gmsh .geo or .msh file");
#ifdef PDLAB_HAVE_GMSH
  PointCloud c;
  // Gmsh sets OpenMP's thread count to its own General.NumThreads (1) as it starts: the run's
  // count is put back, whether the read succeeds or throws.
  struct KeepThreads {
    int n = omp_get_max_threads();
    ~KeepThreads() { omp_set_num_threads(n); }
  } keep;
  gmsh_module()(path, c);
  validate_cloud(c, path);
  return c;
#else
  throw InputError(path, 0, "", "this pdlab was built without Gmsh (install libgmsh-dev and reconfigure to read meshes)");
#endif
}

// ---- checks ----

// `line` maps a point to its line in the file (empty where the file has no lines): an error
// about one point carries its line in the prefix, one about two points names both lines.
static std::string where(size_t i, const std::vector<int>& line) {
  return line.empty() ? fmt::format("point {}", i) : fmt::format("point {} (line {})", i, line[i]);
}

static void validate_cloud(const PointCloud& c, const std::string& file, const std::vector<int>& line) {
  const size_t n = c.size();
  if (n == 0) throw InputError(file, 0, "", "no points (expected at least one)");
  if (c.y.size() != n || c.area.size() != n || (!c.region.empty() && c.region.size() != n))
    throw InputError(file, 0, "", "x, y, area and region differ in length (expected one value per point each)");
  const auto at = [&](size_t i) { return line.empty() ? 0 : line[i]; };
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(c.x[i]) || !std::isfinite(c.y[i]))
      throw InputError(file, at(i), "", fmt::format("point {}: expected finite coordinates, got ({}, {})", i, c.x[i], c.y[i]));
    if (!(c.area[i] > 0) || !std::isfinite(c.area[i]))
      throw InputError(file, at(i), "", fmt::format("point {}: expected a positive finite area [m^2], got {}", i, c.area[i]));
    if (!c.region.empty() && (c.region[i] < 0 || static_cast<size_t>(c.region[i]) >= c.region_names.size()))
      throw InputError(file, at(i), "", fmt::format("point {}: region {} is not a region of the file", i, c.region[i]));
  }
  const std::pair<const char*, const std::vector<double>*> props[] = {{"E", &c.E}, {"rho", &c.rho}, {"G0", &c.G0}};
  for (const auto& [name, v] : props) {
    if (v->empty()) continue;
    if (v->size() != n) throw InputError(file, 0, "", fmt::format("{} has {} values for {} points (expected one per point)", name, v->size(), n));
    for (size_t i = 0; i < n; ++i)
      if (!((*v)[i] > 0) || !std::isfinite((*v)[i]))
        throw InputError(file, at(i), "", fmt::format("point {}: expected a positive finite {}, got {}", i, name, (*v)[i]));
  }
  std::vector<uint32_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0u);
  std::sort(idx.begin(), idx.end(), [&](uint32_t a, uint32_t b) { return c.x[a] != c.x[b] ? c.x[a] < c.x[b] : (c.y[a] != c.y[b] ? c.y[a] < c.y[b] : a < b); });
  for (size_t k = 1; k < n; ++k) {
    const uint32_t a = idx[k - 1], b = idx[k];
    if (c.x[a] == c.x[b] && c.y[a] == c.y[b])
      throw InputError(file, at(b), "", fmt::format("{} and {} are both at ({}, {}) m (expected distinct points)", where(a, line),
                                                    where(b, line), c.x[a], c.y[a]));
  }
}

void validate_cloud(const PointCloud& c, const std::string& file) { validate_cloud(c, file, {}); }

// ---- spacing ----

SpacingSummary summarize(const PointCloud& c) {
  SpacingSummary s;
  const size_t n = c.size();
  s.points = n;
  if (n == 0) return s;
  s.min_size = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    s.area += c.area[i];
    const double h = std::sqrt(c.area[i]);
    s.min_size = std::min(s.min_size, h), s.max_size = std::max(s.max_size, h);
  }
  s.mean_size = std::sqrt(s.area / static_cast<double>(n));
  if (n < 2) return s;
  // Nearest neighbours: search rings of cells outward until no closer point can be left.
  const detail::BucketGrid g(c.x, c.y, s.mean_size);
  s.min_nearest = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    double best2 = 0;
    g.nearest(c.x, c.y, c.x[i], c.y[i], i, best2);
    const double best = std::sqrt(best2);
    s.min_nearest = std::min(s.min_nearest, best), s.max_nearest = std::max(s.max_nearest, best);
  }
  return s;
}

// ---- CSV ----

static std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

static std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  size_t p = 0;
  for (;;) {
    const size_t q = line.find(',', p);
    out.push_back(trim(line.substr(p, q == std::string::npos ? std::string::npos : q - p)));
    if (q == std::string::npos) return out;
    p = q + 1;
  }
}

static double number(const std::string& text, const std::string& file, int line, const std::string& column) {
  errno = 0;
  char* end = nullptr;
  const double v = text.empty() ? 0 : std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE)
    throw InputError(file, line, "", fmt::format("column '{}': expected a number, got '{}'", column, text));
  return v;
}

static const std::vector<std::string> kColumns = {"x", "y", "area", "region", "E", "rho", "G0"};

// The header's columns: the position of each known name (-1 when absent).
static std::vector<int> csv_header(const std::string& header, const std::string& file, int line) {
  std::vector<int> pos(kColumns.size(), -1);
  const std::vector<std::string> names = split(header);
  for (size_t k = 0; k < names.size(); ++k) {
    const auto it = std::find(kColumns.begin(), kColumns.end(), names[k]);
    if (it == kColumns.end()) {
      const std::string near = suggest(names[k], kColumns);
      throw InputError(file, line, "", fmt::format("unknown column '{}' (expected x, y, area, region, E, rho, G0){}", names[k],
                                                   near.empty() ? "" : fmt::format("; did you mean '{}'?", near)));
    }
    const size_t c = static_cast<size_t>(it - kColumns.begin());
    if (pos[c] >= 0) throw InputError(file, line, "", fmt::format("column '{}' named twice", names[k]));
    pos[c] = static_cast<int>(k);
  }
  for (const char* need : {"x", "y", "area"})
    if (pos[static_cast<size_t>(std::find(kColumns.begin(), kColumns.end(), need) - kColumns.begin())] < 0)
      throw InputError(file, line, "", fmt::format("the header names no '{}' column (expected at least x, y, area)", need));
  return pos;
}

// Region labels: all non-negative integers give those ids (names their decimal text); otherwise
// each distinct name an id in order of first appearance.
static void set_regions(PointCloud& c, const std::vector<std::string>& labels, const std::string& file, const std::vector<int>& line) {
  bool integers = true;
  std::vector<long> ids(labels.size());
  for (size_t i = 0; i < labels.size() && integers; ++i) {
    const std::string& t = labels[i];
    integers = !t.empty() && t.size() < 10 && std::all_of(t.begin(), t.end(), [](unsigned char ch) { return std::isdigit(ch); });
    if (integers) ids[i] = std::stol(t);
  }
  c.region.resize(labels.size());
  if (integers) {
    const long top = *std::max_element(ids.begin(), ids.end());
    if (top > 1000000) throw InputError(file, 0, "", fmt::format("region {}: expected region ids up to 1000000", top));
    for (long k = 0; k <= top; ++k) c.region_names.push_back(std::to_string(k));
    for (size_t i = 0; i < labels.size(); ++i) c.region[i] = static_cast<int32_t>(ids[i]);
    return;
  }
  std::map<std::string, int32_t> seen;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i].empty()) throw InputError(file, line[i], "", "column 'region': expected an integer or a name, got nothing");
    auto [it, fresh] = seen.emplace(labels[i], static_cast<int32_t>(c.region_names.size()));
    if (fresh) c.region_names.push_back(labels[i]);
    c.region[i] = it->second;
  }
}

static PointCloud read_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the file (expected a readable point file)");
  PointCloud c;
  std::vector<int> pos, line;
  std::vector<std::string> labels;
  std::vector<double>* dest[] = {&c.x, &c.y, &c.area, nullptr, &c.E, &c.rho, &c.G0};
  int no = 0;
  for (std::string text; std::getline(in, text);) {
    ++no;
    const std::string t = trim(text);
    if (t.empty() || t[0] == '#') continue;
    if (pos.empty()) {
      pos = csv_header(t, path, no);
      continue;
    }
    const std::vector<std::string> f = split(t);
    const auto want = static_cast<size_t>(std::count_if(pos.begin(), pos.end(), [](int p) { return p >= 0; }));
    if (f.size() != want)
      throw InputError(path, no, "", fmt::format("expected {} comma-separated values, as the header names, got {}", want, f.size()));
    for (size_t k = 0; k < kColumns.size(); ++k) {
      if (pos[k] < 0) continue;
      const std::string& v = f[static_cast<size_t>(pos[k])];
      if (dest[k]) dest[k]->push_back(number(v, path, no, kColumns[k]));
      else labels.push_back(v);
    }
    line.push_back(no);
  }
  if (pos.empty()) throw InputError(path, 0, "", "no header line (expected one naming at least x, y, area)");
  if (!labels.empty()) set_regions(c, labels, path, line);
  validate_cloud(c, path, line);
  return c;
}

// ---- HDF5 ----

namespace {
struct H5Handle {
  hid_t id = -1;
  herr_t (*close)(hid_t) = nullptr;
  ~H5Handle() {
    if (id >= 0 && close) close(id);
  }
};
}  // namespace

// The 1-D dataset `name` as doubles (or, with `as_int`, integers), or nothing when it is absent.
template <class T>
static std::optional<std::vector<T>> h5_column(hid_t f, const char* name, const std::string& path) {
  if (H5Lexists(f, name, H5P_DEFAULT) <= 0) return std::nullopt;
  H5Handle d{H5Dopen2(f, name, H5P_DEFAULT), H5Dclose};
  if (d.id < 0) throw InputError(path, 0, "", fmt::format("cannot open dataset '{}' (expected a 1-D dataset)", name));
  H5Handle space{H5Dget_space(d.id), H5Sclose};
  H5Handle type{H5Dget_type(d.id), H5Tclose};
  const H5T_class_t cls = H5Tget_class(type.id);
  const bool want_int = std::is_integral_v<T>;
  if (space.id < 0 || H5Sget_simple_extent_ndims(space.id) != 1 || (want_int ? cls != H5T_INTEGER : (cls != H5T_FLOAT && cls != H5T_INTEGER)))
    throw InputError(path, 0, "", fmt::format("dataset '{}': expected a 1-D dataset of {}", name, want_int ? "integers" : "numbers"));
  hsize_t dims[1] = {0};
  H5Sget_simple_extent_dims(space.id, dims, nullptr);
  std::vector<T> v(static_cast<size_t>(dims[0]));
  if (!v.empty() && H5Dread(d.id, want_int ? H5T_NATIVE_INT32 : H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw InputError(path, 0, "", fmt::format("dataset '{}': cannot be read as {}", name, want_int ? "32-bit integers" : "doubles"));
  return v;
}

static PointCloud read_hdf5(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, once
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(path, 0, "", "not an HDF5 file (expected datasets x, y, area)");
  H5Handle f{H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
  if (f.id < 0) throw InputError(path, 0, "", "cannot open the HDF5 file");
  PointCloud c;
  for (const char* need : {"x", "y", "area"}) {
    auto v = h5_column<double>(f.id, need, path);
    if (!v) throw InputError(path, 0, "", fmt::format("no dataset '{}' (expected at least x, y, area)", need));
    (need[0] == 'x' ? c.x : need[0] == 'y' ? c.y : c.area) = std::move(*v);
  }
  for (const char* opt : {"E", "rho", "G0"})
    if (auto v = h5_column<double>(f.id, opt, path)) (opt[0] == 'E' ? c.E : opt[0] == 'r' ? c.rho : c.G0) = std::move(*v);
  if (auto r = h5_column<int32_t>(f.id, "region", path)) {
    c.region = std::move(*r);
    const int32_t top = c.region.empty() ? -1 : *std::max_element(c.region.begin(), c.region.end());
    if (top > 1000000) throw InputError(path, 0, "", fmt::format("region {}: expected region ids up to 1000000", top));
    for (int32_t k = 0; k <= top; ++k) c.region_names.push_back(std::to_string(k));
  }
  validate_cloud(c, path);
  return c;
}

PointCloud read_points(const std::string& path) {
  const std::string ext = extension(path);
  if (ext != ".csv" && ext != ".h5" && ext != ".hdf5")
    throw InputError(path, 0, "", fmt::format("expected a point file, .csv, .h5 or .hdf5, got '{}'", ext));
  require_file(path, "a point file, .csv, .h5 or .hdf5");
  PointCloud c = ext == ".csv" ? read_csv(path) : read_hdf5(path);
  if (c.region.empty()) {
    c.region.assign(c.size(), 0);
    c.region_names = {"body"};
  }
  return c;
}

}  // namespace pdlab
