// fields.h5 and fields.xmf of a point set on no lattice (a mesh, a point file: Points::on_lattice
// false), built here by hand as a jittered grid with a hole and varying areas: no lattice
// attribute, points_only = 1, dx the mean spacing, each point's /spacing and /area, the index's
// `spacing` attribute on every snapshot, and a resume that keeps them; tests/output/check_xdmf.py
// accepts the files. A lattice body's index stays the one it was, byte for byte.
#include <doctest/doctest.h>
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include <fmt/core.h>

#include "pdlab/output.hpp"
#include "pdlab/shapes.hpp"
#include "test_util.hpp"

using namespace pdlab;
using namespace pdlab::test;

namespace {

// 12 x 8 points about 1 mm apart, each moved by up to 0.2 mm, less those within 2.5 mm of
// (6, 4) mm; areas vary by +-30 % (a graded mesh), thickness 2 mm.
Points jittered_points_with_hole() {
  Points P;
  P.on_lattice = false;
  P.thickness = 2e-3;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.2e-3, 0.2e-3);
  double area = 0;
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 12; ++i) {
      const double x = (i + 0.5) * 1e-3 + jitter(rng), y = (j + 0.5) * 1e-3 + jitter(rng);
      if (std::hypot(x - 6e-3, y - 4e-3) < 2.5e-3) continue;
      const double a = 1e-6 * (1 + 0.3 * std::sin(1.7 * i + 0.9 * j));
      P.x.push_back(x), P.y.push_back(y), P.vol.push_back(a * P.thickness), P.h.push_back(std::sqrt(a));
      area += a;
    }
  P.n = P.x.size();
  P.dx = std::sqrt(area / static_cast<double>(P.n));
  P.x0 = -0.5e-3, P.y0 = -0.5e-3;  // the corner of the cells' box: not written for such a body
  return P;
}

bool has_attr(hid_t f, const char* name) { return H5Aexists(f, name) > 0; }

template <class T>
T read_attr(hid_t f, const char* name, hid_t type) {
  T v{};
  const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
  REQUIRE_MESSAGE(a >= 0, "no attribute ", name);
  H5Aread(a, type, &v);
  H5Aclose(a);
  return v;
}

// A dataset's values and its `unit`; empty where there is no such dataset.
std::pair<std::vector<double>, std::string> read_dataset(hid_t f, const char* name) {
  if (H5Lexists(f, name, H5P_DEFAULT) <= 0) return {};
  const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
  const hid_t sp = H5Dget_space(d);
  std::vector<double> v(static_cast<size_t>(H5Sget_simple_extent_npoints(sp)));
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(sp);
  const hid_t a = H5Aopen(d, "unit", H5P_DEFAULT);
  const hid_t t = H5Aget_type(a);
  std::string unit(H5Tget_size(t), '\0');
  H5Aread(a, t, unit.data());
  unit.resize(std::strlen(unit.c_str()));
  H5Tclose(t), H5Aclose(a), H5Dclose(d);
  return {v, unit};
}

size_t count(const std::string& text, const std::string& part) {
  size_t k = 0;
  for (size_t p = text.find(part); p != std::string::npos; p = text.find(part, p + 1)) ++k;
  return k;
}

int check_xdmf(const fs::path& dir) {
  return shell(fmt::format("/usr/bin/python3 {}/output/check_xdmf.py {}", PDLAB_TESTS_DIR, quote(dir)));
}

}  // namespace

TEST_CASE("output: a point set on no lattice writes its points' spacing and area and no lattice") {
  TempDir tmp("output", "points");
  const Points P = jittered_points_with_hole();
  REQUIRE(P.n > 60);
  REQUIRE(P.n < 96);  // the hole removed points
  std::vector<double> D(P.n), U(3 * P.n, 0.0);
  for (size_t i = 0; i < P.n; ++i) D[i] = P.x[i] / 12e-3, U[3 * i] = 1e-6 * P.y[i];
  {
    FieldWriter w(tmp.path.string(), P);
    w.write_snapshot(0.0, {{"damage", 1, D.data(), "1"}, {"displacement", 3, U.data(), "m"}});
    w.write_snapshot(1e-6, {{"damage", 1, D.data(), "1"}, {"displacement", 3, U.data(), "m"}});
  }
  const hid_t f = H5Fopen((tmp / "fields.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  CHECK(read_attr<int>(f, "points_only", H5T_NATIVE_INT) == 1);
  for (const char* lattice : {"nx", "ny", "lattice_nx", "lattice_ny", "x0", "y0"}) {
    CAPTURE(lattice);
    CHECK_FALSE(has_attr(f, lattice));
  }
  CHECK(read_attr<double>(f, "dx", H5T_NATIVE_DOUBLE) == P.dx);
  const auto [h, h_unit] = read_dataset(f, "spacing");
  const auto [area, area_unit] = read_dataset(f, "area");
  H5Fclose(f);
  CHECK(h_unit == "m");
  CHECK(area_unit == "m^2");
  REQUIRE(h.size() == P.n);
  REQUIRE(area.size() == P.n);
  for (size_t i = 0; i < P.n; ++i) {
    CHECK(h[i] == P.h[i]);
    CHECK(area[i] == doctest::Approx(P.h[i] * P.h[i]).epsilon(1e-14));
  }
  const std::string x = read_text(tmp / "fields.xmf");
  CHECK(count(x, "<Attribute Name=\"spacing\" AttributeType=\"Scalar\" Center=\"Node\">") == 2);
  CHECK(count(x, fmt::format("<DataItem Dimensions=\"{}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">fields.h5:/spacing</DataItem>", P.n)) == 2);
  CHECK(check_xdmf(tmp.path) == 0);

  SUBCASE("resumed after the first snapshot: the second is gone, spacing stays in file and index") {
    FieldWriter::Reopen ro{{0.0}, {{"damage", 1}, {"displacement", 3}}};
    { FieldWriter w(tmp.path.string(), P, "fields", ro); }
    const std::string y = read_text(tmp / "fields.xmf");
    CHECK(count(y, "snapshot_001") == 0);
    CHECK(count(y, "fields.h5:/spacing") == 1);
    CHECK(check_xdmf(tmp.path) == 0);
  }
  SUBCASE("the summary's spacing: mean sqrt(area / n), the smallest and largest h") {
    const PointSpacing s = point_spacing(P);
    double sum = 0;
    for (size_t i = 0; i < P.n; ++i) sum += P.vol[i] / P.thickness;
    CHECK(s.mean == doctest::Approx(std::sqrt(sum / static_cast<double>(P.n))).epsilon(1e-14));
    CHECK(s.min == *std::min_element(P.h.begin(), P.h.end()));
    CHECK(s.max == *std::max_element(P.h.begin(), P.h.end()));
    CHECK(s.min < 0.9e-3);  // the areas do vary
    CHECK(s.max > 1.1e-3);
  }
}

TEST_CASE("output: the writer of a decomposed body writes the same files for points on no lattice (one rank)") {
  TempDir tmp("output", "part");
  const Points P = jittered_points_with_hole();
  std::vector<double> D(P.n);
  for (size_t i = 0; i < P.n; ++i) D[i] = P.y[i] / 8e-3;
  Decomposition d;  // one rank holding and owning every point
  d.row_first = {0, P.n}, d.row_start = {0, 1}, d.held = P.n, d.owned_end = P.n;
  fs::create_directories(tmp / "whole");
  fs::create_directories(tmp / "part");
  FieldWriter((tmp / "whole").string(), P).write_snapshot(2e-6, {{"damage", 1, D.data(), "1"}});
  PartFieldWriter((tmp / "part").string(), P, d).write_snapshot(2e-6, {{"damage", 1, D.data(), "1"}});
  CHECK(read_text(tmp / "part" / "fields.xmf") == read_text(tmp / "whole" / "fields.xmf"));
  for (const char* name : {"coordinates", "spacing", "area", "snapshot_000/damage"}) {
    CAPTURE(name);
    const hid_t a = H5Fopen((tmp / "whole" / "fields.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t b = H5Fopen((tmp / "part" / "fields.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const auto va = read_dataset(a, name), vb = read_dataset(b, name);
    CHECK(read_attr<int>(b, "points_only", H5T_NATIVE_INT) == 1);
    CHECK_FALSE(has_attr(b, "lattice_nx"));
    H5Fclose(a), H5Fclose(b);
    CHECK(!va.first.empty());
    CHECK(va == vb);
  }
  CHECK(check_xdmf(tmp / "part") == 0);
}

TEST_CASE("output: a lattice body's fields.xmf is the one it always was, and its file has no point sizes") {
  TempDir tmp("output", "lattice");
  Points P;
  P.n = 4, P.nx = 2, P.ny = 2, P.dx = 1e-3;
  P.x = {0.5e-3, 1.5e-3, 0.5e-3, 1.5e-3};
  P.y = {0.5e-3, 0.5e-3, 1.5e-3, 1.5e-3};
  P.vol.assign(4, 1e-6);
  const std::vector<double> D = {0.0, 0.25, 0.5, 1.0}, U(12, 0.0);
  {
    FieldWriter w(tmp.path.string(), P);
    w.write_snapshot(0.0, {{"damage", 1, D.data(), "1"}, {"displacement", 3, U.data(), "m"}});
  }
  CHECK(read_text(tmp / "fields.xmf") ==
        "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
        "  <Grid Name=\"TimeSeries\" GridType=\"Collection\" CollectionType=\"Temporal\">\n"
        "   <Grid Name=\"snapshot_000\" GridType=\"Uniform\">\n"
        "    <Time Value=\"0.000000000e+00\"/>\n"
        "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"4\" NodesPerElement=\"1\"/>\n"
        "    <Geometry GeometryType=\"XY\">\n"
        "     <DataItem Dimensions=\"4 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">fields.h5:/coordinates</DataItem>\n"
        "    </Geometry>\n"
        "    <Attribute Name=\"damage\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        "     <DataItem Dimensions=\"4\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">fields.h5:/snapshot_000/damage</DataItem>\n"
        "    </Attribute>\n"
        "    <Attribute Name=\"displacement\" AttributeType=\"Vector\" Center=\"Node\">\n"
        "     <DataItem Dimensions=\"4 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">fields.h5:/snapshot_000/displacement</DataItem>\n"
        "    </Attribute>\n"
        "   </Grid>\n  </Grid>\n </Domain>\n</Xdmf>\n");
  const hid_t f = H5Fopen((tmp / "fields.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  CHECK(read_attr<int>(f, "nx", H5T_NATIVE_INT) == 2);
  CHECK(read_attr<int>(f, "ny", H5T_NATIVE_INT) == 2);
  CHECK_FALSE(has_attr(f, "points_only"));
  CHECK(H5Lexists(f, "spacing", H5P_DEFAULT) == 0);
  CHECK(H5Lexists(f, "area", H5P_DEFAULT) == 0);
  H5Fclose(f);
  CHECK(check_xdmf(tmp.path) == 0);

  SUBCASE("resuming it as a point set on no lattice is refused: the file holds no spacing") {
    Points Q = jittered_points_with_hole();
    CHECK_THROWS_WITH_AS(FieldWriter(tmp.path.string(), Q, "fields", FieldWriter::Reopen{{0.0}, {{"damage", 1}}}),
                         doctest::Contains("lacks /spacing"), std::runtime_error);
  }
}
