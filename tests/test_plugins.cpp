// Plugins (docs/plugins.md): the power_law gradient added by following the doc, and the
// loader of plugin libraries from outside the tree (plugin_loader.hpp): what it accepts, where
// the loaded names show (pdlab list, describe, a run), and every refusal: a missing file, a file
// that is not a shared library, a shared library without pdlab's entry points, a plugin built
// against another pdlab version or plugin interface, and a name that is already taken. Refusals are input errors: exit 2 and
// one line naming the file.
#include <dlfcn.h>
#include <link.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <doctest/doctest.h>
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/material.hpp"
#include "pdlab/plugin_loader.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/system.hpp"

namespace fs = std::filesystem;
using namespace pdlab;

#include "test_util.hpp"
using namespace pdlab::test;

namespace {

// A real shared library of the system that is not a pdlab plugin: libm, as the dynamic linker
// resolves it (its full path from the link map, so the test does not guess a distribution's layout).
std::string system_library() {
  void* h = dlopen("libm.so.6", RTLD_NOW | RTLD_NOLOAD);
  if (!h) h = dlopen("libm.so.6", RTLD_NOW);
  REQUIRE_MESSAGE(h != nullptr, "libm.so.6 not found");
  link_map* lm = nullptr;
  REQUIRE(dlinfo(h, RTLD_DI_LINKMAP, &lm) == 0);
  const std::string path = lm->l_name;
  REQUIRE(fs::path(path).is_absolute());
  return path;
}

// 1-based line of the first occurrence of `needle` in `text`.
int line_of(const std::string& text, const std::string& needle) {
  const auto p = text.find(needle);
  REQUIRE(p != std::string::npos);
  int line = 1;
  for (size_t k = 0; k < p; ++k) line += text[k] == '\n';
  return line;
}

std::unique_ptr<GradientLaw> make_gradient(const std::string& name, std::optional<double> exponent = std::nullopt) {
  register_builtin_plugins();
  const auto* info = Registry<GradientLaw>::instance().find(name);
  REQUIRE_MESSAGE(info != nullptr, "no gradient plugin " << name);
  ParamValues p = default_params(info->params);
  if (exponent) p.numbers["exponent"] = *exponent;
  return info->make(p);
}

// A 10 x 4 mm plate graded along y with the power law; the material lines are what matter.
std::string power_law_plate(const std::string& power_law_table) {
  return R"([experiment]
name = "power_law_plate"
[geometry]
length = 0.010
width = 0.004
thickness = 0.001
[discretization]
dx = 1.0e-3
m = 3
[material]
gradient = "power_law"
axis = "y"
[material.from]
E = 3.811e9
rho = 948.0
K_IC = 2.1e6
[material.to]
E = 11.13e9
rho = 1812.0
K_IC = 3.6e6
)" + power_law_table + R"(
[model]
fracture = false
[[load]]
kind = "traction"
edge = "top"
traction = [0.0, -1.0e6]
[time]
end = 1.0e-6
dt = 0.01e-6
)";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The power_law gradient, P(t) = P0 + (P1 - P0) t^n (Rousseau & Tippur 2001; models/gradient/power_law.cpp).

TEST_CASE("plugins: power_law hits both end values, for every exponent") {
  // Table 1 of the paper (E at the two edges) and two other pairs, rising and falling.
  const std::vector<std::pair<double, double>> ends = {{3.811e9, 11.13e9}, {1812.0, 948.0}, {2.1e6, 3.6e6}};
  for (double n : {0.25, 0.5, 1.0, 2.0, 3.7}) {
    const auto law = make_gradient("power_law", n);
    for (const auto& e : ends) {
      const double p0 = e.first, p1 = e.second;
      CAPTURE(n);
      CAPTURE(p0);
      CAPTURE(p1);
      CHECK(law->value(p0, p1, 0.0) == p0);  // 0^n = 0 exactly for n > 0
      // t = 1: p0 + (p1 - p0) * 1, two roundings, so within 2 ulp of p1.
      CHECK(std::abs(law->value(p0, p1, 1.0) - p1) <= 2 * std::numeric_limits<double>::epsilon() * std::abs(p1));
    }
  }
  // One interior value by hand: n = 2 at t = 1/2 is a quarter of the way.
  CHECK(make_gradient("power_law", 2.0)->value(1.0, 5.0, 0.5) == doctest::Approx(2.0).epsilon(1e-15));
  // n = 1/2 at t = 1/4: half of the way.
  CHECK(make_gradient("power_law", 0.5)->value(0.0, 8.0, 0.25) == doctest::Approx(4.0).epsilon(1e-15));
}

TEST_CASE("plugins: power_law is monotone between the end values") {
  for (double n : {0.3, 1.0, 2.5}) {
    const auto law = make_gradient("power_law", n);
    for (const auto& e : std::vector<std::pair<double, double>>{{3.811e9, 11.13e9}, {1812.0, 948.0}}) {
      const double p0 = e.first, p1 = e.second;
      CAPTURE(n);
      CAPTURE(p0);
      CAPTURE(p1);
      const double sign = p1 > p0 ? 1.0 : -1.0;
      double prev = law->value(p0, p1, 0.0);
      bool monotone = true, inside = true;
      for (int k = 1; k <= 1000; ++k) {
        const double v = law->value(p0, p1, k / 1000.0);
        monotone = monotone && sign * (v - prev) > 0;  // strictly
        inside = inside && std::min(p0, p1) <= v && v <= std::max(p0, p1) * (1 + 1e-15);
        prev = v;
      }
      CHECK(monotone);
      CHECK(inside);
    }
  }
}

TEST_CASE("plugins: power_law with n = 1 is the linear law") {
  const auto power = make_gradient("power_law", 1.0);
  const auto linear = make_gradient("linear");
  for (int k = 0; k <= 100; ++k) {
    const double t = k / 100.0;
    CAPTURE(t);
    CHECK(power->value(3.811e9, 11.13e9, t) == linear->value(3.811e9, 11.13e9, t));  // pow(t, 1) = t exactly
    CHECK(power->value(1812.0, 948.0, t) == linear->value(1812.0, 948.0, t));
  }
  // ...and the default exponent is 1: [material.power_law] may be left out.
  const auto dflt = make_gradient("power_law");
  CHECK(dflt->value(3.811e9, 11.13e9, 0.3) == linear->value(3.811e9, 11.13e9, 0.3));
}

TEST_CASE("plugins: power_law through an experiment file: the schema checks the exponent, the plate gets P(y)") {
  SUBCASE("exponent 2 gives E(y) = E0 + (E1 - E0) (y/W)^2 at every point") {
    const ExperimentConfig cfg = load_experiment_text(power_law_plate("[material.power_law]\nexponent = 2.0\n"), "t.toml");
    System S(cfg);
    REQUIRE(S.n() == 40);
    for (size_t i = 0; i < S.n(); ++i) {
      const double t = S.points().y[i] / 0.004;
      CHECK(S.points().E[i] == doctest::Approx(3.811e9 + (11.13e9 - 3.811e9) * t * t).epsilon(1e-14));
      CHECK(S.points().rho[i] == doctest::Approx(948.0 + (1812.0 - 948.0) * t * t).epsilon(1e-14));
    }
  }
  SUBCASE("exponent 0 is refused by the declared exclusive minimum, naming line and key") {
    const std::string text = power_law_plate("[material.power_law]\nexponent = 0.0\n");
    try {
      System S(load_experiment_text(text, "t.toml"));
      FAIL("exponent = 0 accepted");
    } catch (const InputError& e) {
      const std::string w = e.what();
      CAPTURE(w);
      CHECK(e.file() == "t.toml");
      CHECK(e.key() == "material.power_law.exponent");
      CHECK(e.line() == line_of(text, "exponent = 0.0"));
      CHECK(w.find('\n') == std::string::npos);
    }
  }
  SUBCASE("a misspelt parameter is an unknown key with a suggestion") {
    const std::string text = power_law_plate("[material.power_law]\nexponnent = 2.0\n");
    try {
      System S(load_experiment_text(text, "t.toml"));
      FAIL("a misspelt key accepted");
    } catch (const InputError& e) {
      const std::string w = e.what();
      CAPTURE(w);
      CHECK(e.key() == "material.power_law.exponnent");
      CHECK(contains(w, "exponent"));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The loader, in this process: a good plugin (the out-of-tree example, built in this tree as a
// module) and every kind of refusal, each an InputError whose file is the one given.

TEST_CASE("plugins: load_plugin registers the geometric rule; loading the same file again is a no-op") {
  register_builtin_plugins();
  load_plugin(PDLAB_GEOMETRIC_PLUGIN);
  load_plugin(PDLAB_GEOMETRIC_PLUGIN);
  const auto& all = loaded_plugins();
  REQUIRE(all.size() == 1);
  CHECK(all[0].path == fs::canonical(PDLAB_GEOMETRIC_PLUGIN).string());
  CHECK(all[0].abi == plugin_abi());
  CHECK(all[0].names == std::vector<std::string>{"bond/geometric"});
  const auto* info = Registry<BondRule>::instance().find("geometric");
  REQUIRE(info != nullptr);
  const auto rule = info->make(default_params(info->params));
  const BondProps bp = rule->combine({4.0e9, 1000, 100.0}, {9.0e9, 1000, 400.0}, {});
  CHECK(bp.E == doctest::Approx(6.0e9).epsilon(1e-15));  // sqrt(4 * 9) = 6
  CHECK(bp.G0 == doctest::Approx(200.0).epsilon(1e-15));
  CHECK(std::string(plugin_abi()) == "pdlab " PDLAB_VERSION " plugin-abi 4");
}

TEST_CASE("plugins: load_plugin refuses what is not a pdlab plugin of this version, naming the file") {
  register_builtin_plugins();
  TempDir tmp("test_plugins", "inproc");
  write_text(tmp / "notes.so", "these are notes, not a library\n");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {(tmp / "missing.so").string(), "plugin file not found"},
      {(tmp / "notes.so").string(), "not a shared library"},
      {system_library(), "not a pdlab plugin: it does not export pdlab_plugin_abi()"},
      {PDLAB_OTHER_VERSION_PLUGIN, "built against \"pdlab 0.0.0-other plugin-abi 4\""},
      {PDLAB_OTHER_ABI_PLUGIN, fmt::format("built against \"pdlab {} plugin-abi 0\"", PDLAB_VERSION)},
      {PDLAB_DUPLICATE_PLUGIN, "a bond plugin named \"average\" is already registered"},
      {tmp.path.string(), "is a folder, not a plugin file"},
  };
  for (const auto& [file, why] : cases) {
    CAPTURE(file);
    try {
      load_plugin(file);
      FAIL("accepted");
    } catch (const InputError& e) {
      const std::string w = e.what();
      CAPTURE(w);
      CHECK(e.file() == file);
      CHECK(w.rfind(file + ": ", 0) == 0);
      CHECK(contains(w, why));
      CHECK(w.find('\n') == std::string::npos);
    }
  }
  // The built-in "average" is still the built-in one.
  const auto* avg = Registry<BondRule>::instance().find("average");
  REQUIRE(avg != nullptr);
  CHECK(avg->citation == "Cheng et al. 2015; paper eq. 11");
}

TEST_CASE("plugins: PDLAB_PLUGIN_PATH entries: files and folders of *.so, empty entries skipped") {
  TempDir tmp("test_plugins", "path");
  fs::create_directories(tmp / "dir");
  write_text(tmp / "dir" / "b.so", "");
  write_text(tmp / "dir" / "a.so", "");
  write_text(tmp / "dir" / "readme.txt", "");
  const auto files = plugin_path_files(fmt::format("{}::{}", (tmp / "dir").string(), (tmp / "x.so").string()), "test");
  CHECK(files == std::vector<std::string>{(tmp / "dir" / "a.so").string(), (tmp / "dir" / "b.so").string(),
                                          (tmp / "x.so").string()});
}

// ---------------------------------------------------------------------------------------------
// The command line: refusals exit 2 with one line, loaded names show in list and describe.

namespace {
struct Cli {
  TempDir tmp{"test_plugins", "cli"};
  fs::path so = tmp / "stdout.txt", se = tmp / "stderr.txt";
  // env: assignments put before the command, e.g. "PDLAB_PLUGIN_PATH=x".
  int run(const std::string& args, const std::string& env = "") const {
    return shell(fmt::format("env -u PDLAB_PLUGIN_PATH {} {} {} > {} 2> {} < /dev/null", env, quote(PDLAB_EXE), args,
                             quote(so), quote(se)));
  }
  std::string out() const { return read_text(so); }
  std::string err() const { return read_text(se); }
  // The one stderr line of a refusal: "pdlab: error: FILE: ...why...".
  void refused(const std::string& args, const std::string& file, const std::string& why, const std::string& env = "") const {
    CAPTURE(args);
    CAPTURE(env);
    CHECK(run(args, env) == 2);
    const auto e = lines(err());
    CAPTURE(err());
    REQUIRE(e.size() == 1);
    CHECK(e[0].rfind(fmt::format("pdlab: error: {}: ", file), 0) == 0);
    CHECK(contains(e[0], why));
  }
};
}  // namespace

TEST_CASE("plugins: pdlab refuses bad plugin files with exit 2 and one line naming the file") {
  Cli c;
  write_text(c.tmp / "notes.txt", "not a plugin\n");
  const std::string experiment = std::string(PDLAB_SOURCE_DIR) + "/examples/out_of_tree_plugin/example.toml";
  const fs::path out = c.tmp / "out";
  const std::string missing = (c.tmp / "libnothere.so").string();
  const std::string notes = (c.tmp / "notes.txt").string();
  const std::string syslib = system_library();
  const std::vector<std::string> subs = {"list", "describe geometric", fmt::format("check {}", quote(experiment)),
                                         fmt::format("run {} -o {} -q -t 1", quote(experiment), quote(out)),
                                         "validate --quick", "reproduce --quick", "study stability --quick"};
  for (const auto& sub : subs) {
    CAPTURE(sub);
    c.refused(fmt::format("{} --plugin {}", sub, quote(missing)), missing, "plugin file not found (--plugin)");
    c.refused(fmt::format("{} --plugin {}", sub, quote(notes)), notes, "not a shared library, so not a pdlab plugin");
    c.refused(fmt::format("{} --plugin {}", sub, quote(syslib)), syslib, "does not export pdlab_plugin_abi()");
    c.refused(fmt::format("{} --plugin {}", sub, quote(PDLAB_OTHER_VERSION_PLUGIN)), PDLAB_OTHER_VERSION_PLUGIN,
              fmt::format("built against \"pdlab 0.0.0-other plugin-abi 4\", but this is \"pdlab {} plugin-abi 4\"",
                          PDLAB_VERSION));
    c.refused(fmt::format("{} --plugin {}", sub, quote(PDLAB_OTHER_ABI_PLUGIN)), PDLAB_OTHER_ABI_PLUGIN,
              fmt::format("built against \"pdlab {0} plugin-abi 0\", but this is \"pdlab {0} plugin-abi 4\"", PDLAB_VERSION));
    c.refused(fmt::format("{} --plugin {}", sub, quote(PDLAB_DUPLICATE_PLUGIN)), PDLAB_DUPLICATE_PLUGIN,
              "a bond plugin named \"average\" is already registered");
    // The same through the environment variable, which the message names as the origin.
    c.refused(sub, missing, "plugin file not found (PDLAB_PLUGIN_PATH)", "PDLAB_PLUGIN_PATH=" + quote(missing));
    CHECK_FALSE(fs::exists(out));
  }
  // Without the plugin, an experiment that names it is refused at its key, like any unknown name.
  CHECK(c.run(fmt::format("check {}", quote(experiment))) == 2);
  CAPTURE(c.err());
  CHECK(lines(c.err()).size() == 1);
  CHECK(contains(c.err(), "example.toml:"));
  CHECK(contains(c.err(), "model.bond"));
  CHECK(contains(c.err(), "geometric"));
}

TEST_CASE("plugins: a loaded plugin shows in pdlab list and describe, and runs; by --plugin or PDLAB_PLUGIN_PATH") {
  Cli c;
  const std::string lib = fs::canonical(PDLAB_GEOMETRIC_PLUGIN).string();
  const std::string dir = fs::path(lib).parent_path().string();
  SUBCASE("list") {
    REQUIRE(c.run(fmt::format("list --plugin {}", quote(lib))) == 0);
    const std::string o = c.out();
    CAPTURE(o);
    // Under the bond family, with its summary, like the built-in rules...
    const auto bond = o.find("  bond:\n"), rhs = o.find("  rhs:\n"), geo = o.find("    geometric ");
    REQUIRE(bond != std::string::npos);
    REQUIRE(geo != std::string::npos);
    CHECK((bond < geo && geo < rhs));
    CHECK(contains(o, "geometric mean of E and G0 of the two ends"));
    // ...and the library it came from.
    CHECK(contains(o, fmt::format("plugin libraries:\n  {}: bond/geometric", lib)));
    // Without it: no geometric rule, no library section.
    REQUIRE(c.run("list") == 0);
    CHECK_FALSE(contains(c.out(), "    geometric "));
    CHECK_FALSE(contains(c.out(), "plugin libraries:"));
  }
  SUBCASE("describe") {
    REQUIRE(c.run(fmt::format("describe geometric --plugin {}", quote(lib))) == 0);
    CAPTURE(c.out());
    CHECK(c.out().rfind("geometric (bond plugin)\n", 0) == 0);
    CHECK(contains(c.out(), fmt::format("  from: {}\n", lib)));
    CHECK(contains(c.out(), "parameters: none"));
    CHECK(c.run("describe geometric") == 2);
    CHECK(contains(c.err(), "no plugin named \"geometric\""));
    // A built-in plugin says where it comes from too.
    REQUIRE(c.run("describe power_law") == 0);
    CHECK(contains(c.out(), "  from: built in\n"));
  }
  SUBCASE("PDLAB_PLUGIN_PATH: a file, a folder; the same file twice loads once") {
    CHECK(c.run("describe geometric", "PDLAB_PLUGIN_PATH=" + quote(lib)) == 0);
    CHECK(c.run("describe geometric", "PDLAB_PLUGIN_PATH=" + quote(dir)) == 0);
    CHECK(c.run(fmt::format("describe geometric --plugin {} --plugin {}", quote(lib), quote(lib)),
                "PDLAB_PLUGIN_PATH=" + quote(lib)) == 0);
    CAPTURE(c.err());
    CHECK(c.err().empty());
  }
  SUBCASE("check: the experiment that names the plugin is accepted") {
    const std::string experiment = std::string(PDLAB_SOURCE_DIR) + "/examples/out_of_tree_plugin/example.toml";
    CHECK(c.run(fmt::format("check {} --plugin {}", quote(experiment), quote(lib))) == 0);
    CAPTURE(c.err());
    CHECK(contains(c.out(), "geometric"));
  }
}

// ---------------------------------------------------------------------------------------------
// docs/plugins.md's in-tree walkthrough plugins (tests/plugins/walkthrough/), loaded as one library:
// the doc's code builds against the current headers, registers, and does what the doc says.

namespace {
// 20 x 10 mm, 200 points, graded 1:4 along y, a constant traction on the top edge.
const std::string kWalkPlate = R"([experiment]
name = "walkthrough_plate"
[geometry]
length = 0.020
width = 0.010
thickness = 0.001
[discretization]
dx = 1.0e-3
m = 3
[material]
gradient = "linear"
[material.from]
E = 20.0e9
rho = 2000.0
G0 = 100.0
[material.to]
E = 80.0e9
rho = 2000.0
G0 = 400.0
[model]
fracture = false
[[load]]
kind = "traction"
edge = "top"
traction = [0.0, 5.0e6]
[time]
end = 4.0e-6
dt = 0.04e-6
[output]
history_interval = 0.4e-6
plots = false
)";

struct WalkRuns {
  Cli c;
  fs::path plate = c.tmp / "plate.toml";
  int n = 0;
  WalkRuns() { write_text(plate, kWalkPlate); }
  // A run of the plate with --set overrides; its summary.json.
  nlohmann::json run(const std::string& sets) {
    const fs::path out = c.tmp / fmt::format("run{}", n++);
    const std::string args = fmt::format("run {} -o {} -q -t 1 --plugin {} {}", quote(plate), quote(out),
                                         quote(PDLAB_WALKTHROUGH_PLUGIN), sets);
    CAPTURE(args);
    const int rc = c.run(args);
    CAPTURE(c.err());
    REQUIRE(rc == 0);
    return nlohmann::json::parse(read_text(out / "summary.json"));
  }
};
}  // namespace

TEST_CASE("plugins: walkthrough micromodulus power_cone: p = 1 is the conical kernel, p = 0 the constant one") {
  WalkRuns w;
  REQUIRE(w.c.run(fmt::format("describe power_cone --plugin {}", quote(PDLAB_WALKTHROUGH_PLUGIN))) == 0);
  CHECK(contains(w.c.out(), "power_cone (micromodulus plugin)"));
  CHECK(contains(w.c.out(), "range [0, 8]"));
  const auto cone = w.run("--set model.micromodulus=conical");
  const auto p1 = w.run("--set model.micromodulus=power_cone --set model.power_cone.exponent=1");
  const auto flat = w.run("--set model.micromodulus=constant");
  const auto p0 = w.run("--set model.micromodulus=power_cone --set model.power_cone.exponent=0");
  // (1 - q)^1 = 1 - q and (1 - q)^0 = 1 exactly, so the runs are the same bit for bit.
  CHECK(double(p1["energy"]["strain"]) == double(cone["energy"]["strain"]));
  CHECK(double(p1["stable_dt"]) == double(cone["stable_dt"]));
  CHECK(double(p0["energy"]["strain"]) == double(flat["energy"]["strain"]));
  // The declared range is enforced by the schema: exit 2, naming the key.
  CHECK(w.c.run(fmt::format("check {} --plugin {} --set model.micromodulus=power_cone --set model.power_cone.exponent=9",
                            quote(w.plate), quote(PDLAB_WALKTHROUGH_PLUGIN))) == 2);
  CHECK(contains(w.c.err(), "model.power_cone.exponent"));
}

TEST_CASE("plugins: walkthrough bond rule minimum: softer than average on a graded plate") {
  WalkRuns w;
  const auto mn = w.run("--set model.bond=minimum");
  const auto avg = w.run("--set model.bond=average");
  // min(E_A, E_B) < (E_A + E_B)/2 on every bond across the gradient: every stiffness sum of the
  // Silling-Askari estimate is smaller, so its step is longer.
  CHECK(double(mn["stable_dt"]) > double(avg["stable_dt"]));
  // On a homogeneous plate the two rules give the same bonds, so the same run.
  const std::string homog = "--set material.to.E=20.0e9 --set material.to.G0=100.0";
  const auto mn_h = w.run("--set model.bond=minimum " + homog);
  const auto avg_h = w.run("--set model.bond=average " + homog);
  CHECK(double(mn_h["energy"]["strain"]) == double(avg_h["energy"]["strain"]));
}

TEST_CASE("plugins: walkthrough integrator symplectic_euler converges at order 1") {
  WalkRuns w;
  // Reference: velocity Verlet (order 2) at a quarter of the finest step.
  const double ref = w.run("--set time.dt=0.005e-6")["energy"]["strain"];
  std::vector<double> err;
  for (const char* dt : {"0.04e-6", "0.02e-6", "0.01e-6"}) {
    const auto s = w.run(fmt::format("--set time.integrator=symplectic_euler --set time.dt={}", dt));
    CHECK(s["integrator"] == "symplectic_euler");
    err.push_back(std::abs(double(s["energy"]["strain"]) - ref));
  }
  const double rate1 = std::log2(err[0] / err[1]), rate2 = std::log2(err[1] / err[2]);
  MESSAGE(fmt::format("symplectic Euler strain-energy errors {:.3e} {:.3e} {:.3e}: rates {:.3f} {:.3f}", err[0], err[1],
                      err[2], rate1, rate2));
  // Order 1 (Hairer, Lubich & Wanner 2006): the observed rate within 0.2 of 1.
  CHECK(rate1 == doctest::Approx(1.0).epsilon(0.2));
  CHECK(rate2 == doctest::Approx(1.0).epsilon(0.2));
}

namespace {
// The last row of history.csv of run `k` of `w`, by column (header "name [unit]").
std::map<std::string, double> last_history_row(const WalkRuns& w, int k) {
  const auto rows = lines(read_text(w.c.tmp / fmt::format("run{}", k) / "history.csv"));
  std::map<std::string, double> out;
  std::vector<std::string> head, last;
  for (const auto& [text, into] : {std::pair{rows.front(), &head}, std::pair{rows.back(), &last}}) {
    size_t a = 0;
    while (a <= text.size()) {
      const size_t b = std::min(text.find(',', a), text.size());
      into->push_back(text.substr(a, b - a));
      a = b + 1;
    }
  }
  for (size_t i = 0; i < head.size() && i < last.size(); ++i) out[head[i]] = last[i].empty() ? NAN : std::stod(last[i]);
  return out;
}
}  // namespace

TEST_CASE("plugins: walkthrough observer momentum: the plate's momentum is the traction's impulse") {
  WalkRuns w;
  REQUIRE(w.c.run(fmt::format("describe momentum --plugin {}", quote(PDLAB_WALKTHROUGH_PLUGIN))) == 0);
  CHECK(contains(w.c.out(), "momentum (observer plugin)"));
  CHECK(contains(w.c.out(), "[observer.momentum]"));
  // Without its table the observer is not in the run: no column, no summary key.
  const auto without = w.run("");
  CHECK(!without.contains("momentum"));
  CHECK(last_history_row(w, 0).count("momentum_y [kg m/s]") == 0);
  write_text(w.plate, kWalkPlate + "[observer.momentum]\ncomponents = [\"x\", \"y\"]\n");
  const auto s = w.run("");
  // Newton's second law on a free plate: P(t) = F t, F = traction x edge length x thickness
  // = 5e6 Pa x 0.020 m x 0.001 m = 100 N, t = 4 us; the internal forces cancel in pairs, to
  // round-off (a relative 1e-15 measured; 1e-12 allowed).
  const double impulse = 5.0e6 * 0.020 * 0.001 * 4.0e-6;
  CHECK(double(s["momentum"]["y"]) == doctest::Approx(impulse).epsilon(1e-12));
  CHECK(std::abs(double(s["momentum"]["x"])) < 1e-12 * impulse);
  const auto row = last_history_row(w, 1);
  REQUIRE(row.count("momentum_y [kg m/s]") == 1);
  CHECK(row.at("momentum_y [kg m/s]") == doctest::Approx(impulse).epsilon(1e-9));  // 9 digits in the file
  // The framework's columns and summary are those of the run without it.
  CHECK(row.at("kinetic_energy [J]") == last_history_row(w, 0).at("kinetic_energy [J]"));
  CHECK(double(s["energy"]["strain"]) == double(without["energy"]["strain"]));
  // Its schema is checked like any plugin's: exit 2, naming the key.
  write_text(w.plate, kWalkPlate + "[observer.momentum]\ncomponents = [\"z\"]\n");
  CHECK(w.c.run(fmt::format("check {} --plugin {}", quote(w.plate), quote(PDLAB_WALKTHROUGH_PLUGIN))) == 2);
  CHECK(contains(w.c.err(), "observer.momentum.components"));
}

TEST_CASE("plugins: walkthrough probe kind displacement: a rigid translation moves the point by v0 t") {
  WalkRuns w;
  REQUIRE(w.c.run(fmt::format("describe displacement --plugin {}", quote(PDLAB_WALKTHROUGH_PLUGIN))) == 0);
  CHECK(contains(w.c.out(), "[[probe]] with kind = \"displacement\""));
  // The whole plate starts at v = (0, 1) m/s and nothing else acts: no bond stretches, so every
  // point moves rigidly, u(t) = v0 t exactly up to the round-off of the steps' sum.
  std::string plate = kWalkPlate;
  const std::string traction = "kind = \"traction\"\nedge = \"top\"\ntraction = [0.0, 5.0e6]\n";
  REQUIRE(plate.find(traction) != std::string::npos);
  plate.replace(plate.find(traction), traction.size(),
                "kind = \"initial_velocity\"\nbox = [[0.0, 0.0], [0.020, 0.010]]\nvelocity = [0.0, 1.0]\n");
  write_text(w.plate, plate + "[[probe]]\nname = \"corner\"\nkind = \"displacement\"\npoint = [0.0, 0.0]\n"
                              "[[probe]]\nname = \"mid\"\npoint = [0.010, 0.005]\nthreshold = 0.5\n");
  const auto s = w.run("");
  const double expect = 1.0 * 4.0e-6;
  CHECK(double(s["probes"]["corner"]["max_displacement"]) == doctest::Approx(expect).epsilon(1e-12));
  CHECK(s["probes"]["corner"]["point"] == nlohmann::json({0.0005, 0.0005}));
  // The default kind beside it, keys as ever: the point moves at 1 m/s > 0.5 m/s from the first step.
  CHECK(double(s["probes"]["mid"]["arrival_time"]) == doctest::Approx(0.04e-6));
  const auto row = last_history_row(w, 0);
  CHECK(row.at("probe_corner_uy [m]") == doctest::Approx(expect).epsilon(1e-9));
  CHECK(row.at("probe_corner_ux [m]") == 0.0);
  CHECK(row.count("probe_mid_speed [m/s]") == 1);
}

TEST_CASE("plugins: docs/plugins.md shows the walkthrough observer and probe kind as the suite builds them") {
  const std::string doc = read_text(fs::path(PDLAB_SOURCE_DIR) / "docs" / "plugins.md");
  for (const char* f : {"momentum.cpp", "displacement_probe.cpp"}) {
    CAPTURE(f);
    const std::string code = read_text(fs::path(PDLAB_SOURCE_DIR) / "tests" / "plugins" / "walkthrough" / f);
    CHECK(contains(doc, "```cpp\n" + code + "```\n"));
  }
}
