// HDF5 (C API, 1.10) + XDMF field output and atomic file writes (output.hpp).
#include "pdlab/output.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <sys/resource.h>
#include <sys/statvfs.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include <fmt/core.h>
#include <hdf5.h>

#include "pdlab/comm.hpp"

namespace pdlab {

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  // Every failure removes the temporary file and names the step and the file.
  const auto fail = [&](const std::string& what, int e) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot {}: {}", what, std::strerror(e)));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw std::runtime_error(fmt::format("cannot write {}: {}", tmp, std::strerror(errno)));
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      fail("write " + tmp, e);
    }
    done += static_cast<size_t>(w);
  }
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    fail("fsync " + tmp, e);
  }
  if (::close(fd) != 0) fail("close " + tmp, errno);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("rename " + tmp + " to " + path, errno);
  // The rename is durable only once the folder's entry is on disk: fsync the folder too. Some
  // file systems cannot fsync a folder (EINVAL): the rename then stands as the best they offer.
  const std::string parent = std::filesystem::path(path).parent_path().string();
  const int dfd = ::open(parent.empty() ? "." : parent.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    const int rc = ::fsync(dfd);
    const int e = errno;
    ::close(dfd);
    if (rc != 0 && e != EINVAL)
      throw std::runtime_error(fmt::format("cannot sync the folder of {}: {}", path, std::strerror(e)));
  }
}

static void check(herr_t s, const char* what) {
  if (s < 0) throw std::runtime_error(fmt::format("HDF5 error: {}", what));
}

static void write_string_attr(hid_t loc, const char* name, const std::string& value) {
  hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.empty() ? 1 : value.size());
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t s = a < 0 ? -1 : H5Awrite(a, type, value.c_str());
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
  if (s < 0) throw std::runtime_error(fmt::format("HDF5 error: cannot write attribute {}", name));
}

static void write_dataset(hid_t loc, const std::string& name, const double* data, size_t n, int comps,
                          const std::string& unit) {
  hsize_t dims[2] = {n, static_cast<hsize_t>(comps)};
  hid_t space = H5Screate_simple(comps == 1 ? 1 : 2, dims, nullptr);
  hid_t ds = H5Dcreate2(loc, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) {
    H5Sclose(space);
    throw std::runtime_error(fmt::format("HDF5 error: cannot create dataset {}", name));
  }
  herr_t s = H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  if (s >= 0) {
    try {
      write_string_attr(ds, "unit", unit);
    } catch (const std::exception&) {
      s = -1;
    }
  }
  const herr_t c = H5Dclose(ds);  // writes the dataset's data: its failure is a write failure
  H5Sclose(space);
  check(s, "write dataset");
  check(c, "write dataset (close)");
}

template <class T>
static void write_attr(hid_t loc, const char* name, hid_t type, T value) {
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t s = H5Awrite(a, type, &value);
  H5Aclose(a);
  H5Sclose(space);
  check(s, "write attribute");
}

// The lattice on the root: nx, ny where the points are the full nx x ny grid (point i at column
// i % nx, row i / nx); for any other body lattice_nx, lattice_ny and the lattice's corner x0, y0
// [m] instead (a point's cell from its coordinates). dx always.
static void write_lattice_attrs(hid_t f, const Points& P, bool full) {
  if (full) {
    write_attr(f, "nx", H5T_NATIVE_INT, P.nx);
    write_attr(f, "ny", H5T_NATIVE_INT, P.ny);
  } else {
    write_attr(f, "lattice_nx", H5T_NATIVE_INT, P.nx);
    write_attr(f, "lattice_ny", H5T_NATIVE_INT, P.ny);
    write_attr(f, "x0", H5T_NATIVE_DOUBLE, P.x0);
    write_attr(f, "y0", H5T_NATIVE_DOUBLE, P.y0);
  }
  write_attr(f, "dx", H5T_NATIVE_DOUBLE, P.dx);
}

// A point set on no lattice (a mesh, a point file): the root says so with points_only = 1 and
// carries dx, the mean spacing sqrt(area / n) (a length scale only); no lattice attribute. Each
// point's size is in the datasets /spacing (h, the side of the square of its area) [m] and
// /area [m^2] (points_size).
static void write_points_only_attrs(hid_t f, const Points& P) {
  write_attr(f, "points_only", H5T_NATIVE_INT, 1);
  write_attr(f, "dx", H5T_NATIVE_DOUBLE, P.dx);
}

// Per point [first, first + count) of P: its spacing h [m] and its area, volume / thickness [m^2].
static std::pair<std::vector<double>, std::vector<double>> points_size(const Points& P, size_t first, size_t count) {
  std::vector<double> h(count), area(count);
  for (size_t k = 0; k < count; ++k) h[k] = P.spacing(first + k), area[k] = P.vol[first + k] / P.thickness;
  return {h, area};
}

// HDF5 1.10 closes every open file at exit; one whose write failed makes that close crash. Files
// are closed explicitly here, so the exit handler is not needed (must precede any other call).
static void no_hdf5_atexit() {
  static const bool once = (H5dont_atexit(), true);
  (void)once;
}

// Refuse a snapshot that cannot fit, before touching the file: a failed HDF5 write leaves the
// file unreadable, a refused one leaves it intact. Free space of the file system and the file
// size limit (ulimit -f) are both checked, with 64 KiB for HDF5's metadata.
static void ensure_room(const std::string& path, uintmax_t bytes, size_t done) {
  const uintmax_t need = bytes + 65536;
  struct statvfs sv {};
  const std::string dir = std::filesystem::path(path).parent_path().string();
  if (::statvfs(dir.empty() ? "." : dir.c_str(), &sv) == 0) {
    const uintmax_t avail = static_cast<uintmax_t>(sv.f_bavail) * sv.f_frsize;
    if (avail < need)
      throw std::runtime_error(fmt::format("no space left for the next snapshot in {}: {} bytes needed, {} free; the file is "
                                           "intact with its {} snapshots", path, need, avail, done));
  }
  struct rlimit rl {};
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && ::getrlimit(RLIMIT_FSIZE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY && size + need > rl.rlim_cur)
    throw std::runtime_error(fmt::format("the next snapshot would take {} past the file size limit (ulimit -f, {} bytes); "
                                         "the file is intact with its {} snapshots", path, rl.rlim_cur, done));
}

FieldWriter::FieldWriter(const std::string& dir, const Points& P, const std::string& stem)
    : dir_(dir), stem_(stem), n_(P.n), points_only_(!P.on_lattice) {
  no_hdf5_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, once
  const std::string path = dir + "/" + stem + ".h5";
  hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error(fmt::format("cannot create {}", path));
  file_ = f;
  std::vector<double> xy(2 * P.n);
  for (size_t i = 0; i < P.n; ++i) xy[2 * i] = P.x[i], xy[2 * i + 1] = P.y[i];
  write_dataset(f, "coordinates", xy.data(), P.n, 2, "m");
  if (P.on_lattice) {
    write_lattice_attrs(f, P, P.full_grid());
  } else {
    write_points_only_attrs(f, P);
    const auto [h, area] = points_size(P, 0, P.n);
    write_dataset(f, "spacing", h.data(), P.n, 1, "m");
    write_dataset(f, "area", area.data(), P.n, 1, "m^2");
  }
  check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flush");
  write_xdmf();
}

FieldWriter::FieldWriter(const std::string& dir, const Points& P, const std::string& stem, const Reopen& ro)
    : dir_(dir), stem_(stem), n_(P.n), points_only_(!P.on_lattice) {
  no_hdf5_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const std::string path = dir + "/" + stem + ".h5";
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error(fmt::format("cannot reopen {} to resume (missing or damaged)", path));
  file_ = f;
  // The index names /spacing for a point set on no lattice: the file must hold it.
  if (points_only_ && H5Lexists(f, "spacing", H5P_DEFAULT) <= 0)
    throw std::runtime_error(fmt::format("cannot resume: {} lacks /spacing (it was not written for this body)", path));
  for (size_t i = 0;; ++i) {
    const std::string g = fmt::format("snapshot_{:03d}", i);
    const htri_t there = H5Lexists(f, g.c_str(), H5P_DEFAULT);
    if (i < ro.times.size()) {
      if (there <= 0) throw std::runtime_error(fmt::format("cannot resume: {} lacks /{}", path, g));
      snaps_.push_back({ro.times[i], g, ro.fields});
    } else if (there > 0) {
      check(H5Ldelete(f, g.c_str(), H5P_DEFAULT), "delete a snapshot written after the checkpoint");
    } else {
      break;
    }
  }
  check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flush");
  write_xdmf();
}

FieldWriter::~FieldWriter() {
  try {
    close();
  } catch (...) {
  }
}

void FieldWriter::close() {
  if (file_ >= 0) {
    H5Fclose(static_cast<hid_t>(file_));
    file_ = -1;
  }
}

void FieldWriter::write_snapshot(double t, const std::vector<FieldData>& fields) {
  if (file_ < 0) throw std::runtime_error(fmt::format("{}/{}.h5 is closed", dir_, stem_));
  const hid_t f = static_cast<hid_t>(file_);
  const std::string path = dir_ + "/" + stem_ + ".h5";
  uintmax_t bytes = 0;
  for (const auto& fd : fields) bytes += static_cast<uintmax_t>(n_) * fd.components * sizeof(double);
  ensure_room(path, bytes, snaps_.size());
  Snap s{t, fmt::format("snapshot_{:03d}", snaps_.size()), {}};
  try {
    hid_t g = H5Gcreate2(f, s.group.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) throw std::runtime_error("HDF5 error: cannot create snapshot group");
    try {
      write_attr(g, "time", H5T_NATIVE_DOUBLE, t);
      for (const auto& fd : fields) {
        write_dataset(g, fd.name, fd.data, n_, fd.components, fd.unit);
        s.fields.push_back({fd.name, fd.components});
      }
    } catch (...) {
      H5Gclose(g);
      throw;
    }
    check(H5Gclose(g), "close snapshot group");
    check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flush");
  } catch (const std::exception& e) {
    // A failed HDF5 write leaves the file unreadable: it must not pass for a result. Renamed,
    // with its index removed, and the error says so.
    H5Fclose(f);
    file_ = -1;
    std::error_code ec;
    std::filesystem::rename(path, path + ".incomplete", ec);
    std::filesystem::remove(dir_ + "/" + stem_ + ".xmf", ec);
    throw std::runtime_error(fmt::format("{} (the file may be unreadable; renamed to {}.incomplete)", e.what(), path));
  }
  snaps_.push_back(std::move(s));
  write_xdmf();
}

using SnapIndex = std::vector<std::tuple<double, std::string, std::vector<std::pair<std::string, int>>>>;
static void write_xdmf_index(const std::string& dir_, const std::string& stem_, size_t n_, const SnapIndex& snaps,
                             bool points_only);

void FieldWriter::write_xdmf() const {
  SnapIndex idx;
  for (const auto& s : snaps_) idx.emplace_back(s.t, s.group, s.fields);
  write_xdmf_index(dir_, stem_, n_, idx, points_only_);
}

// One Attribute of a grid: `comps` components per point (1: Scalar, 3: Vector) read from the
// dataset at `path` of the HDF5 file.
static std::string xdmf_attribute(const std::string& name, int comps, size_t n, const std::string& stem, const std::string& path) {
  std::string x = fmt::format("    <Attribute Name=\"{}\" AttributeType=\"{}\" Center=\"Node\">\n", name,
                              comps == 1 ? "Scalar" : comps == 3 ? "Vector" : "Matrix");
  x += fmt::format("     <DataItem Dimensions=\"{}{}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{}.h5:{}</DataItem>\n", n,
                   comps == 1 ? "" : fmt::format(" {}", comps), stem, path);
  return x + "    </Attribute>\n";
}

// A point set on no lattice adds each point's spacing (/spacing) to every grid, so that ParaView
// can size the points (a Glyph scaled by it).
static void write_xdmf_index(const std::string& dir_, const std::string& stem_, size_t n_, const SnapIndex& snaps_,
                             bool points_only) {
  std::string x;
  x += "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  x += "<Xdmf Version=\"3.0\">\n <Domain>\n";
  x += "  <Grid Name=\"TimeSeries\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& [t, group, fields] : snaps_) {
    x += fmt::format("   <Grid Name=\"{}\" GridType=\"Uniform\">\n", group);
    x += fmt::format("    <Time Value=\"{:.9e}\"/>\n", t);
    x += fmt::format("    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" NodesPerElement=\"1\"/>\n", n_);
    x += "    <Geometry GeometryType=\"XY\">\n";
    x += fmt::format("     <DataItem Dimensions=\"{} 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{}.h5:/coordinates</DataItem>\n", n_, stem_);
    x += "    </Geometry>\n";
    for (const auto& [name, comps] : fields) x += xdmf_attribute(name, comps, n_, stem_, "/" + group + "/" + name);
    if (points_only) x += xdmf_attribute("spacing", 1, n_, stem_, "/spacing");
    x += "   </Grid>\n";
  }
  x += "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_file_atomic(dir_ + "/" + stem_ + ".xmf", x);
}

// ---------------------------------------------------------------- a decomposed plate's fields
// A dataset of the whole plate's n points (comps 1: n; else n x comps), with its unit, no data yet.
static void create_dataset(hid_t loc, const std::string& name, size_t n, int comps, const std::string& unit) {
  hsize_t dims[2] = {n, static_cast<hsize_t>(comps)};
  hid_t space = H5Screate_simple(comps == 1 ? 1 : 2, dims, nullptr);
  hid_t ds = H5Dcreate2(loc, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Sclose(space);
  if (ds < 0) throw std::runtime_error(fmt::format("HDF5 error: cannot create dataset {}", name));
  try {
    write_string_attr(ds, "unit", unit);
  } catch (...) {
    H5Dclose(ds);
    throw;
  }
  check(H5Dclose(ds), "create dataset (close)");
}

// Rows [first, first + rows) of dataset `name` from data (rows x comps, row-major).
static void write_rows(hid_t file, const std::string& name, const double* data, size_t first, size_t rows, int comps) {
  hid_t ds = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  if (ds < 0) throw std::runtime_error(fmt::format("HDF5 error: cannot open dataset {}", name));
  const int rank = comps == 1 ? 1 : 2;
  hsize_t start[2] = {first, 0}, count[2] = {rows, static_cast<hsize_t>(comps)};
  hid_t fspace = H5Dget_space(ds);
  herr_t s = H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, nullptr, count, nullptr);
  hid_t mspace = H5Screate_simple(rank, count, nullptr);
  if (s >= 0 && rows > 0) s = H5Dwrite(ds, H5T_NATIVE_DOUBLE, mspace, fspace, H5P_DEFAULT, data);
  H5Sclose(mspace);
  H5Sclose(fspace);
  const herr_t c = H5Dclose(ds);
  check(s, "write dataset rows");
  check(c, "write dataset rows (close)");
}

PartFieldWriter::PartFieldWriter(const std::string& dir, const Points& P, const Decomposition& d, const std::string& stem)
    : dir_(dir), stem_(stem), path_(dir + "/" + stem + ".h5"), d_(d), n_(d.row_first.back()), points_only_(!P.on_lattice) {
  no_hdf5_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (comm::root()) {
    hid_t f = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (f < 0) throw std::runtime_error(fmt::format("cannot create {}", path_));
    create_dataset(f, "coordinates", n_, 2, "m");
    if (points_only_) {
      write_points_only_attrs(f, P);
      create_dataset(f, "spacing", n_, 1, "m");
      create_dataset(f, "area", n_, 1, "m^2");
    } else {
      write_lattice_attrs(f, P, n_ == static_cast<size_t>(P.nx) * static_cast<size_t>(P.ny));
    }
    check(H5Fclose(f), "close");
  }
  std::vector<double> xy(2 * d.owned());
  for (size_t i = d.owned_begin; i < d.owned_end; ++i) xy[2 * (i - d.owned_begin)] = P.x[i], xy[2 * (i - d.owned_begin) + 1] = P.y[i];
  const auto size = points_size(P, d.owned_begin, points_only_ ? d.owned() : 0);  // h, area of the owned points
  in_turn([&](long f) {
    write_rows(f, "coordinates", xy.data(), d.first + d.owned_begin, d.owned(), 2);
    if (!points_only_) return;
    write_rows(f, "spacing", size.first.data(), d.first + d.owned_begin, d.owned(), 1);
    write_rows(f, "area", size.second.data(), d.first + d.owned_begin, d.owned(), 1);
  });
  if (comm::root()) write_xdmf_index(dir_, stem_, n_, snaps_, points_only_);
}

PartFieldWriter::PartFieldWriter(const std::string& dir, const Points& P, const Decomposition& d, const std::string& stem,
                                 const FieldWriter::Reopen& ro)
    : dir_(dir), stem_(stem), path_(dir + "/" + stem + ".h5"), d_(d), n_(d.row_first.back()), points_only_(!P.on_lattice) {
  no_hdf5_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  for (size_t i = 0; i < ro.times.size(); ++i) snaps_.emplace_back(ro.times[i], fmt::format("snapshot_{:03d}", i), ro.fields);
  std::string error;
  if (comm::root()) {
    try {
      cut_back(ro.times.size());
      write_xdmf_index(dir_, stem_, n_, snaps_, points_only_);
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  if (comm::any(!error.empty())) throw std::runtime_error(comm::root() ? error : fmt::format("rank 0 could not reopen {}", path_));
}

// Rank 0, resuming: the file's first `keep` snapshots must be there; later ones are deleted.
void PartFieldWriter::cut_back(size_t keep) const {
  hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error(fmt::format("cannot reopen {} to resume (missing or damaged)", path_));
  try {
    if (points_only_ && H5Lexists(f, "spacing", H5P_DEFAULT) <= 0)
      throw std::runtime_error(fmt::format("cannot resume: {} lacks /spacing (it was not written for this body)", path_));
    for (size_t i = 0;; ++i) {
      const std::string g = fmt::format("snapshot_{:03d}", i);
      const htri_t there = H5Lexists(f, g.c_str(), H5P_DEFAULT);
      if (i < keep && there <= 0) throw std::runtime_error(fmt::format("cannot resume: {} lacks /{}", path_, g));
      if (i >= keep && there <= 0) break;
      if (i >= keep) check(H5Ldelete(f, g.c_str(), H5P_DEFAULT), "delete a snapshot written after the checkpoint");
    }
  } catch (...) {
    H5Fclose(f);
    throw;
  }
  check(H5Fclose(f), "close");
}

void PartFieldWriter::in_turn(const std::function<void(long file)>& write) const {
  comm::barrier();  // rank 0 created what the ranks write into
  for (int r = 0; r < d_.ranks; ++r) {
    if (r == d_.rank) {
      hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      if (f < 0) throw std::runtime_error(fmt::format("cannot open {} to write rank {}'s points", path_, r));
      try {
        write(f);
      } catch (...) {
        H5Fclose(f);
        throw;
      }
      check(H5Fclose(f), "close");
    }
    comm::barrier();
  }
}

void PartFieldWriter::write_snapshot(double t, const std::vector<FieldData>& fields) {
  const std::string group = fmt::format("snapshot_{:03d}", snaps_.size());
  std::vector<std::pair<std::string, int>> names;
  for (const auto& fd : fields) names.emplace_back(fd.name, fd.components);
  if (comm::root()) {
    hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    if (f < 0) throw std::runtime_error(fmt::format("cannot open {}", path_));
    hid_t g = H5Gcreate2(f, group.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) throw std::runtime_error("HDF5 error: cannot create snapshot group");
    write_attr(g, "time", H5T_NATIVE_DOUBLE, t);
    for (const auto& fd : fields) create_dataset(g, fd.name, n_, fd.components, fd.unit);
    check(H5Gclose(g), "close snapshot group");
    check(H5Fclose(f), "close");
  }
  in_turn([&](long f) {
    for (const auto& fd : fields)
      write_rows(f, group + "/" + fd.name, fd.data + d_.owned_begin * static_cast<size_t>(fd.components),
                 d_.first + d_.owned_begin, d_.owned(), fd.components);
  });
  snaps_.emplace_back(t, group, names);
  if (comm::root()) write_xdmf_index(dir_, stem_, n_, snaps_, points_only_);
}

}  // namespace pdlab
