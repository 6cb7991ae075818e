// The out-of-tree plugin path end to end, as a researcher takes it (docs/plugins.md):
//   cmake --install <this build> --prefix P        (a temporary prefix)
//   cmake -S examples/out_of_tree_plugin -B B -DCMAKE_PREFIX_PATH=P && cmake --build B
//   P/bin/pdlab run examples/out_of_tree_plugin/example.toml --plugin B/libgeometric.so
// and checks the plugin's effect on the result against an analytic identity: on an exponential
// gradient E(y) = E0 exp(beta y), the geometric mean of a bond's end values is the value at its
// midpoint, sqrt(E(y_i) E(y_j)) = E((y_i + y_j)/2), so the out-of-tree "geometric" rule must give
// the same run as the built-in "midpoint" rule, while the built-in "average" rule, larger by
// cosh(beta (y_j - y_i)/2) on every bond, must give a shorter stable step, within the bound that
// factor puts on it. Both stable steps are also computed by hand from the documented formulas
// (conical micromodulus, partial volumes), with E_b = sqrt(E_A E_B) and (E_A + E_B)/2.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <doctest/doctest.h>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

#include "test_util.hpp"
using namespace pdlab::test;

namespace {

// Run a step of the recipe with its output in `log`; on failure the log is shown.
void step(const std::string& what, const std::string& cmd, const fs::path& log) {
  const int rc = shell(fmt::format("{} > {} 2>&1 < /dev/null", cmd, quote(log)));
  INFO(what << ": " << cmd << "\n" << read_text(log));
  REQUIRE(rc == 0);
}

// The Silling-Askari stable step of example.toml's plate, by hand from the documented formulas, for
// a bond rule `Eb(E_i, E_j)`: dt = min_i sqrt(2 rho / sum_j V_j c_ij / |xi_ij|) with the conical
// micromodulus c = 36 E_b / (pi h delta^3) (1 - |xi|/delta) (Ha & Bobaru 2010), V_j = dx^2 h and
// the partial-volume factor of docs/experiment-format.md; the plate (20 x 10 mm, dx = 0.5 mm,
// m = 3, rho = 2000 kg/m^3) graded exponentially along y from E0 = 5 GPa to E1 = 200 GPa, the
// values at the cell centres. h cancels.
template <class Rule>
double stable_dt_by_hand(Rule Eb) {
  const double dx = 0.5e-3, delta = 3 * dx, W = 0.010, rho = 2000.0, pi = 3.14159265358979323846;
  const int nx = 40, ny = 20, reach = 4;
  auto E = [&](int j) { return 5.0e9 * std::exp(std::log(200.0e9 / 5.0e9) * ((j + 0.5) * dx / W)); };
  double dt = 1e300;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      double sum = 0;
      for (int dj = -reach; dj <= reach; ++dj)
        for (int di = -reach; di <= reach; ++di) {
          const int I = i + di, J = j + dj;
          if ((di == 0 && dj == 0) || I < 0 || I >= nx || J < 0 || J >= ny) continue;
          const double r = dx * std::sqrt(double(di * di + dj * dj));
          const double beta = r <= delta - dx / 2 ? 1.0 : r < delta + dx / 2 ? (delta + dx / 2 - r) / dx : 0.0;
          if (beta <= 0) continue;
          const double c = 36.0 * Eb(E(j), E(J)) / (pi * delta * delta * delta) * (1.0 - std::min(r, delta) / delta);
          sum += dx * dx * c * beta / r;
        }
      dt = std::min(dt, std::sqrt(2.0 * rho / sum));
    }
  return dt;
}

}  // namespace

TEST_CASE("out-of-tree plugin: install pdlab, build the example with find_package(pdlab), run it with --plugin") {
  TempDir tmp("test_out_of_tree", "example");
  const fs::path prefix = tmp / "prefix", build = tmp / "build";
  const std::string cmake = quote(PDLAB_CMAKE);

  // 1. The package: headers, libpdlab.so, pdlabConfig.cmake with an exact-version file, bin/pdlab.
  step("install", fmt::format("{} --install {} --prefix {}", cmake, quote(PDLAB_BINARY_DIR), quote(prefix)),
       tmp / "install.log");
  fs::path libdir;
  for (const char* d : {"lib", "lib64"})
    if (fs::exists(prefix / d / "cmake" / "pdlab" / "pdlabConfig.cmake")) libdir = prefix / d;
  REQUIRE_MESSAGE(!libdir.empty(), "no lib*/cmake/pdlab/pdlabConfig.cmake under " << prefix);
  CHECK(fs::exists(libdir / "cmake" / "pdlab" / "pdlabConfigVersion.cmake"));
  CHECK(fs::exists(libdir / "libpdlab.so"));
  CHECK(fs::exists(prefix / "include" / "pdlab" / "plugin_api.hpp"));
  const fs::path pdlab = prefix / "bin" / "pdlab";
  REQUIRE(fs::exists(pdlab));
  // The installed binary runs from the prefix, finding the installed libpdlab.so.
  step("installed pdlab --version", fmt::format("{} --version", quote(pdlab)), tmp / "version.log");
  CHECK(read_text(tmp / "version.log").find(PDLAB_VERSION) != std::string::npos);

  // 2. The example project, configured against the prefix only, with the compiler of this build.
  const fs::path example = fs::path(PDLAB_SOURCE_DIR) / "examples" / "out_of_tree_plugin";
  step("configure the example",
       fmt::format("{} -S {} -B {} -DCMAKE_PREFIX_PATH={} -DCMAKE_CXX_COMPILER={}", cmake, quote(example), quote(build),
                   quote(prefix), quote(PDLAB_CXX_COMPILER)),
       tmp / "configure.log");
  step("build the example", fmt::format("{} --build {}", cmake, quote(build)), tmp / "build.log");
  const fs::path lib = build / "libgeometric.so";
  REQUIRE(fs::exists(lib));

  // 3. Runs of the example file. The plate is graded exponentially (E from 5 to 200 GPa over
  // W = 10 mm), bonds use the double-precision reference loops, one thread.
  const fs::path toml = example / "example.toml";
  auto run = [&](const std::string& name, const std::string& args) {
    const fs::path out = tmp / name;
    step("run " + name,
         fmt::format("OMP_WAIT_POLICY=PASSIVE {} run {} -o {} -q -t 1 --set material.gradient=exponential "
                     "--set model.bond_based.precision=double {}",
                     quote(pdlab), quote(toml), quote(out), args),
         tmp / (name + ".log"));
    const auto s = nlohmann::json::parse(read_text(out / "summary.json"));
    REQUIRE(s.at("status") == "completed");
    return s;
  };
  // The installed pdlab without the plugin refuses the file at the key that names it.
  CHECK(shell(fmt::format("{} check {} > /dev/null 2>&1", quote(pdlab), quote(toml))) == 2);

  const auto geo = run("geometric", "--plugin " + quote(lib));
  const auto mid = run("midpoint", "--set model.bond=midpoint");
  const auto avg = run("average", "--set model.bond=average");
  const double Wg = geo.at("energy").at("strain"), Wm = mid.at("energy").at("strain"), Wa = avg.at("energy").at("strain");
  const double dtg = geo.at("stable_dt"), dtm = mid.at("stable_dt"), dta = avg.at("stable_dt");
  MESSAGE(fmt::format("strain energy at the end: geometric {:.6e} J, midpoint {:.6e} J, average {:.6e} J", Wg, Wm, Wa));
  MESSAGE(fmt::format("stable dt: geometric {:.6e} s, midpoint {:.6e} s, average {:.6e} s", dtg, dtm, dta));
  REQUIRE(Wg > 0);

  // geometric == midpoint: the same bond constants up to round-off (sqrt of a product against
  // exp of a mean), in a linear elastic run (fracture = false) that does not amplify it.
  CHECK(dtg == doctest::Approx(dtm).epsilon(1e-12));
  CHECK(Wg == doctest::Approx(Wm).epsilon(1e-9));
  CHECK(double(geo.at("energy").at("external_work")) == doctest::Approx(double(mid.at("energy").at("external_work"))).epsilon(1e-9));

  // The plugin's E_b = sqrt(E_A E_B) is what the bonds get: the stable step by hand with that
  // rule, and with the arithmetic mean for "average".
  const double dtg_hand = stable_dt_by_hand([](double a, double b) { return std::sqrt(a * b); });
  const double dta_hand = stable_dt_by_hand([](double a, double b) { return 0.5 * (a + b); });
  MESSAGE(fmt::format("stable dt by hand: geometric {:.6e} s, average {:.6e} s", dtg_hand, dta_hand));
  CHECK(dtg == doctest::Approx(dtg_hand).epsilon(1e-10));
  CHECK(dta == doctest::Approx(dta_hand).epsilon(1e-10));

  // average / geometric = cosh(beta dy / 2) per bond, between 1 (bonds along x) and cosh(beta D / 2),
  // D = horizon + dx/2 the longest bond (partial volumes reach that far), beta = ln(E1/E0) / W.
  const double beta = std::log(200.0e9 / 5.0e9) / 0.010, D = 3 * 0.5e-3 + 0.25e-3;
  const double cmax = std::cosh(0.5 * beta * D);
  // Silling-Askari step sqrt(2 rho_i / sum_j c_ij V_j / |xi|): every sum grows by a factor in
  // [1, cmax], so dt_geometric / dt_average lies in [1, sqrt(cmax)] (exactly, a set-up quantity).
  CHECK(dtg > dta);
  CHECK(dtg / dta <= std::sqrt(cmax));
  // The end energies show the rule: the average run differs from the geometric one by far more
  // than the round-off the identity above allows (observed 8e-4 relative). Its sign is not
  // asserted: the ramp is close to static but not static (kinetic energy of the order of the
  // difference), so F^2 / 2k does not bound it.
  CHECK(std::abs(Wg - Wa) > 1e-4 * Wa);
  MESSAGE(fmt::format("dt_geometric / dt_average = {:.5f} (bound [1, {:.5f}]); W_geometric / W_average = {:.5f}",
                      dtg / dta, std::sqrt(cmax), Wg / Wa));
}

TEST_CASE("installed pdlab stands on its own: its files under share/pdlab, run from an unrelated folder") {
  TempDir tmp("test_out_of_tree", "standalone");
  const fs::path prefix = tmp / "prefix", share = prefix / "share" / "pdlab", pdlab = prefix / "bin" / "pdlab";
  step("install", fmt::format("{} --install {} --prefix {}", quote(PDLAB_CMAKE), quote(PDLAB_BINARY_DIR), quote(prefix)),
       tmp / "install.log");
  for (const char* f : {"tools/plot_fields.py", "tools/plot_study.py", "tools/validate.py", "tools/reproduce.py",
                        "tools/study_stability.py", "tools/study_work_precision.py", "experiments/rousseau_single.toml",
                        "experiments/rousseau_single_variants.toml", "validation/reference.toml"}) {
    CAPTURE(f);
    CHECK(fs::exists(share / f));
  }
  const fs::path real_share = fs::canonical(share);  // as the binary finds it, from its resolved path
  // A folder that is neither the source tree nor the prefix; no PDLAB_SOURCE_DIR to point back.
  const fs::path here = tmp / "elsewhere";
  fs::create_directories(here);
  auto pdlab_here = [&](const std::string& args, const std::string& log) {
    return shell(fmt::format("cd {} && env -u PDLAB_SOURCE_DIR OMP_WAIT_POLICY=PASSIVE {} {} > {} 2> {} < /dev/null",
                             quote(here), quote(pdlab), args, quote(tmp / (log + ".out")), quote(tmp / (log + ".err"))));
  };

  // list: the installed experiments, saying so; then ./experiments where the folder has one.
  REQUIRE(pdlab_here("list", "list") == 0);
  std::string out = read_text(tmp / "list.out");
  CAPTURE(out);
  CHECK(contains(out, "experiments (installed: " + (real_share / "experiments").string() + "):"));
  CHECK(contains(out, "rousseau_single.toml"));
  CHECK_FALSE(contains(out, PDLAB_SOURCE_DIR));
  fs::create_directories(here / "experiments");
  fs::copy_file(fs::path(PDLAB_TEST_DATA) / "small_plate.toml", here / "experiments" / "mine.toml");
  REQUIRE(pdlab_here("list", "list_here") == 0);
  out = read_text(tmp / "list_here.out");
  CAPTURE(out);
  CHECK(contains(out, "experiments (./experiments: " + fs::canonical(here / "experiments").string() + "):"));
  CHECK(contains(out, "mine.toml"));
  CHECK_FALSE(contains(out, "rousseau_single.toml"));

  // run: the pictures of a small run, drawn by the installed plot_fields.py.
  const std::string small = quote(here / "experiments" / "mine.toml");
  REQUIRE(pdlab_here(fmt::format("run {} -t 1 -o run --set output.plots=true", small), "run") == 0);
  size_t pictures = 0;
  for (const auto& e : fs::directory_iterator(here / "run"))
    pictures += e.path().extension() == ".png" && e.path().filename().string().rfind("damage_t", 0) == 0;
  CHECK(pictures == 2);  // the two snapshots of small_plate.toml
  CHECK(contains(read_text(tmp / "run.out"), "pdlab: wrote "));

  // reproduce writes its runs and report under the current folder, not into share/.
  REQUIRE(pdlab_here("reproduce --quick --only none_such", "reproduce") == 0);
  CHECK(fs::exists(here / "report_quick" / "index.md"));
  CHECK(fs::is_directory(here / "out" / "reproduce_quick"));

  // Without its plotting script the run still completes, says which file is missing, keeps the
  // data files and exits 1.
  fs::remove(share / "tools" / "plot_fields.py");
  CHECK(pdlab_here(fmt::format("run {} -t 1 -o run2 --set output.plots=true", small), "run2") == 1);
  const std::string err = read_text(tmp / "run2.err");
  CAPTURE(err);
  CHECK(contains(err, "pdlab: error: " + (real_share / "tools" / "plot_fields.py").string() + " not found"));
  CHECK(contains(err, "the data files in run2 are intact"));
  CHECK(nlohmann::json::parse(read_text(here / "run2" / "summary.json")).at("status") == "completed");
  CHECK(fs::exists(here / "run2" / "fields.h5"));
}
