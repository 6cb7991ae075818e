// HDF5 (C API, 1.10) + XDMF field output and atomic file writes (output.hpp).
#include "pdlab/output.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <fmt/core.h>
#include <hdf5.h>

namespace pdlab {

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw std::runtime_error(fmt::format("cannot write {}: {}", tmp, std::strerror(errno)));
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    if (w < 0) {
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::runtime_error(fmt::format("cannot write {}: {}", tmp, std::strerror(e)));
    }
    done += static_cast<size_t>(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot write {}: {}", tmp, std::strerror(errno)));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error(fmt::format("cannot rename {} to {}: {}", tmp, path, std::strerror(errno)));
}

static void check(herr_t s, const char* what) {
  if (s < 0) throw std::runtime_error(fmt::format("HDF5 error: {}", what));
}

static void write_dataset(hid_t loc, const std::string& name, const double* data, size_t n, int comps) {
  hsize_t dims[2] = {n, static_cast<hsize_t>(comps)};
  hid_t space = H5Screate_simple(comps == 1 ? 1 : 2, dims, nullptr);
  hid_t ds = H5Dcreate2(loc, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) {
    H5Sclose(space);
    throw std::runtime_error(fmt::format("HDF5 error: cannot create dataset {}", name));
  }
  const herr_t s = H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(ds);
  H5Sclose(space);
  check(s, "write dataset");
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

FieldWriter::FieldWriter(const std::string& dir, const Points& P, const std::string& stem)
    : dir_(dir), stem_(stem), n_(P.n) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, once
  const std::string path = dir + "/" + stem + ".h5";
  hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error(fmt::format("cannot create {}", path));
  file_ = f;
  std::vector<double> xy(2 * P.n);
  for (size_t i = 0; i < P.n; ++i) xy[2 * i] = P.x[i], xy[2 * i + 1] = P.y[i];
  write_dataset(f, "coordinates", xy.data(), P.n, 2);
  write_attr(f, "nx", H5T_NATIVE_INT, P.nx);
  write_attr(f, "ny", H5T_NATIVE_INT, P.ny);
  write_attr(f, "dx", H5T_NATIVE_DOUBLE, P.dx);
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
  const hid_t f = static_cast<hid_t>(file_);
  Snap s{t, fmt::format("snapshot_{:03d}", snaps_.size()), {}};
  hid_t g = H5Gcreate2(f, s.group.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) throw std::runtime_error("HDF5 error: cannot create snapshot group");
  write_attr(g, "time", H5T_NATIVE_DOUBLE, t);
  for (const auto& fd : fields) {
    write_dataset(g, fd.name, fd.data, n_, fd.components);
    s.fields.push_back({fd.name, fd.components});
  }
  H5Gclose(g);
  check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flush");
  snaps_.push_back(std::move(s));
  write_xdmf();
}

void FieldWriter::write_xdmf() const {
  std::string x;
  x += "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  x += "<Xdmf Version=\"3.0\">\n <Domain>\n";
  x += "  <Grid Name=\"TimeSeries\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& s : snaps_) {
    x += fmt::format("   <Grid Name=\"{}\" GridType=\"Uniform\">\n", s.group);
    x += fmt::format("    <Time Value=\"{:.9e}\"/>\n", s.t);
    x += fmt::format("    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" NodesPerElement=\"1\"/>\n", n_);
    x += "    <Geometry GeometryType=\"XY\">\n";
    x += fmt::format("     <DataItem Dimensions=\"{} 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{}.h5:/coordinates</DataItem>\n", n_, stem_);
    x += "    </Geometry>\n";
    for (const auto& [name, comps] : s.fields) {
      x += fmt::format("    <Attribute Name=\"{}\" AttributeType=\"{}\" Center=\"Node\">\n", name,
                       comps == 1 ? "Scalar" : "Matrix");
      // 2-component data is declared a Matrix: XDMF Vectors are 3-component.
      x += fmt::format("     <DataItem Dimensions=\"{}{}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{}.h5:/{}/{}</DataItem>\n",
                       n_, comps == 1 ? "" : fmt::format(" {}", comps), stem_, s.group, name);
      x += "    </Attribute>\n";
    }
    x += "   </Grid>\n";
  }
  x += "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_file_atomic(dir_ + "/" + stem_ + ".xmf", x);
}

}  // namespace pdlab
