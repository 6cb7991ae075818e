// The experiment registry: every file under experiments/ passes `pdlab check`, and a
// small sweep runs end to end through `pdlab run` (variants, index files, figures, up-to-date skip).
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "pdlab/study.hpp"
#include "test_util.hpp"

using namespace pdlab::test;

namespace {
int run(const std::string& args) { return shell(fmt::format("'{}' {} > /dev/null 2>&1", PDLAB_EXE, args)); }

bool is_png(const fs::path& p) {
  const std::string s = read_text(p);
  return s.size() > 1000 && s.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}
}  // namespace

TEST_CASE("registry: every experiment and study file under experiments/ passes pdlab check") {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(fs::path(PDLAB_SOURCE_DIR) / "experiments"))
    if (e.path().extension() == ".toml") files.push_back(e.path());
  REQUIRE(files.size() >= 10);  // the paper's studies (docs/model.md sec. 11) and the sensitivity runs
  for (const auto& f : files) {
    CAPTURE(f.string());
    CHECK(run(fmt::format("check '{}'", f.string())) == 0);
  }
}

TEST_CASE("registry: a two-variant sweep runs end to end: sub-folders, sweep.json, sweep.csv, figures, skip when up to date") {
  const fs::path out = fs::temp_directory_path() / "pdlab_test_tiny_sweep";
  fs::remove_all(out);
  const std::string study = std::string(PDLAB_TEST_DATA) + "/tiny_sweep.toml";
  REQUIRE(run(fmt::format("run '{}' --out '{}' -j 2 -q", study, out.string())) == 0);

  const auto idx = nlohmann::json::parse(read_text(out / "sweep.json"));
  REQUIRE(idx["variants"].size() == 2);
  const std::vector<std::string> names = {"one_MPa", "two_MPa"};
  for (size_t k = 0; k < 2; ++k) {
    const auto& row = idx["variants"][k];
    CHECK(row["variant"] == names[k]);
    CHECK(row["status"] == "completed");
    const auto summary = nlohmann::json::parse(read_text(out / names[k] / "summary.json"));
    CHECK(summary["status"] == "completed");
    CHECK(summary["points"] == 200);
  }
  // Linear elasticity, no fracture: twice the traction gives four times the work (force x
  // displacement), up to the bond force's geometric nonlinearity, of the order of the strain
  // sigma/E = 1 MPa / 70 GPa = 1.4e-5.
  const auto s1 = nlohmann::json::parse(read_text(out / "one_MPa" / "summary.json"));
  const auto s2 = nlohmann::json::parse(read_text(out / "two_MPa" / "summary.json"));
  const double w1 = s1["energy"]["external_work"], w2 = s2["energy"]["external_work"];
  CHECK(w2 / w1 == doctest::Approx(4.0).epsilon(1e-4));

  const std::string csv = read_text(out / "sweep.csv");
  size_t lines = 0;
  for (char c : csv) lines += c == '\n';
  CHECK(lines == 3);  // header + one row per variant
  CHECK(csv.rfind("variant,status,", 0) == 0);

  for (const char* png : {"damage_panels_t0002.5us.png", "damage_panels_t0005.0us.png", "sed_panels_t0002.5us.png",
                          "sed_panels_t0005.0us.png"}) {
    CAPTURE(png);
    CHECK(is_png(out / png));
  }

  // A second run finds both variants up to date and skips them; --force runs them again.
  REQUIRE(run(fmt::format("run '{}' --out '{}' -j 2 -q --no-plots", study, out.string())) == 0);
  const auto again = nlohmann::json::parse(read_text(out / "sweep.json"));
  for (const auto& row : again["variants"]) CHECK(row["skipped"] == true);
  // Results of other code are not up to date: a stamp naming another code fingerprint (as after
  // a rebuild) reruns that variant only.
  {
    const fs::path stamp = out / "one_MPa" / "config.resolved.toml";
    std::string text = read_text(stamp);
    const size_t at = text.find(", code ");
    REQUIRE(at != std::string::npos);
    text.replace(at + 7, 16, std::string(16, '0'));
    std::ofstream(stamp) << text;
    REQUIRE(run(fmt::format("run '{}' --out '{}' -j 2 -q --no-plots", study, out.string())) == 0);
    const auto rebuilt = nlohmann::json::parse(read_text(out / "sweep.json"));
    CHECK(rebuilt["variants"][0]["skipped"] == false);
    CHECK(rebuilt["variants"][1]["skipped"] == true);
  }
  REQUIRE(run(fmt::format("run '{}' --out '{}' -j 2 -q --no-plots --force", study, out.string())) == 0);
  const auto forced = nlohmann::json::parse(read_text(out / "sweep.json"));
  for (const auto& row : forced["variants"]) CHECK(row["skipped"] == false);
  fs::remove_all(out);
}

TEST_CASE("registry: code_fingerprint changes with any byte of the files and not otherwise") {
  const fs::path dir = fs::temp_directory_path() / "pdlab_test_fingerprint";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string bytes(200000, '\0');
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 7 % 251);
  std::ofstream(dir / "a", std::ios::binary) << bytes;
  std::ofstream(dir / "b", std::ios::binary) << "plugin";
  const std::string h = pdlab::code_fingerprint({(dir / "a").string(), (dir / "b").string()});
  CHECK(h.size() == 16);
  CHECK(pdlab::code_fingerprint({(dir / "a").string(), (dir / "b").string()}) == h);
  bytes[123456] ^= 1;  // one bit, past the first read block
  std::ofstream(dir / "a", std::ios::binary) << bytes;
  CHECK(pdlab::code_fingerprint({(dir / "a").string(), (dir / "b").string()}) != h);
  CHECK_THROWS_AS(pdlab::code_fingerprint({(dir / "missing").string()}), std::runtime_error);
  fs::remove_all(dir);
}

namespace {
// `pdlab ARGS` with stdout and stderr in one text; its exit code.
int run_capture(const std::string& args, const fs::path& log, std::string& text, const std::string& env = "") {
  const int rc = shell(fmt::format("{} '{}' {} > '{}' 2>&1 < /dev/null", env, PDLAB_EXE, args, log.string()));
  text = read_text(log);
  return rc;
}
}  // namespace

TEST_CASE("registry: validate --help and reproduce --help list their options; a typo is CLI11's error, exit 2") {
  TempDir tmp("test_registry", "help");
  std::string out;
  REQUIRE(run_capture("validate --help", tmp / "v.txt", out) == 0);
  CAPTURE(out);
  for (const char* opt : {"--quick", "-j,--jobs", "--force", "--allow-known-misses", "--out", "--report"}) {
    CAPTURE(opt);
    CHECK(contains(out, opt));
  }
  CHECK(contains(out, "out/validate_quick/"));  // where --quick writes
  CHECK_FALSE(contains(out, "--pdlab"));

  REQUIRE(run_capture("reproduce --help", tmp / "r.txt", out) == 0);
  CAPTURE(out);
  for (const char* opt : {"--quick", "-j,--jobs", "--force", "--out", "--report", "--only"}) {
    CAPTURE(opt);
    CHECK(contains(out, opt));
  }
  CHECK(contains(out, "report_quick/"));
  CHECK_FALSE(contains(out, "--allow-known-misses"));

  for (const char* cmd : {"validate --quik", "reproduce --quik", "validate -j 0"}) {
    CAPTURE(cmd);
    CHECK(run_capture(cmd, tmp / "typo.txt", out) == 2);
    CAPTURE(out);
    CHECK_FALSE(contains(out, "--pdlab"));  // never the Python driver's usage line
    CHECK_FALSE(contains(out, "usage:"));
    CHECK(contains(out, "Run with --help for more information."));
  }
  CHECK(run_capture("validate --quik", tmp / "typo.txt", out) == 2);
  CHECK(contains(out, "The following argument was not expected: --quik"));
}

TEST_CASE("registry: validate and reproduce hand their options to the Python driver; a missing driver is an error") {
  // A stand-in data folder (PDLAB_SOURCE_DIR) whose drivers write down the arguments they get.
  TempDir tmp("test_registry", "drivers");
  fs::create_directories(tmp / "data" / "tools");
  const std::string recorder = "import json, sys\nopen(sys.argv[0] + '.args', 'w').write(json.dumps(sys.argv[1:]))\n";
  write_text(tmp / "data" / "tools" / "validate.py", recorder);
  write_text(tmp / "data" / "tools" / "reproduce.py", recorder);
  const std::string env = fmt::format("PDLAB_SOURCE_DIR='{}'", (tmp / "data").string());
  std::string out;
  auto args_of = [&](const std::string& script) {
    return nlohmann::json::parse(read_text(tmp / "data" / "tools" / (script + ".py.args"))).get<std::vector<std::string>>();
  };
  // `pair` appears in `args` as consecutive arguments.
  auto has = [](const std::vector<std::string>& args, std::vector<std::string> seq) {
    return std::search(args.begin(), args.end(), seq.begin(), seq.end()) != args.end();
  };
  REQUIRE(run_capture("validate --quick -j 3 --force --allow-known-misses --out O --report R.md", tmp / "v.txt", out, env) == 0);
  auto a = args_of("validate");
  CAPTURE(nlohmann::json(a).dump());
  CHECK(has(a, {"--pdlab", fs::canonical(PDLAB_EXE).string()}));
  CHECK(has(a, {"--jobs", "3"}));
  CHECK(has(a, {"--out", "O"}));
  CHECK(has(a, {"--report", "R.md"}));
  for (const char* flag : {"--quick", "--force", "--allow-known-misses"}) CHECK(has(a, {flag}));

  REQUIRE(run_capture("reproduce --only rousseau_double --only dt_convergence --out O2", tmp / "r.txt", out, env) == 0);
  a = args_of("reproduce");
  CAPTURE(nlohmann::json(a).dump());
  CHECK(has(a, {"--only", "rousseau_double", "--only", "dt_convergence"}));
  CHECK(has(a, {"--out", "O2"}));
  CHECK(has(a, {"--jobs", "1"}));
  CHECK_FALSE(has(a, {"--quick"}));
  CHECK_FALSE(has(a, {"--force"}));

  fs::remove(tmp / "data" / "tools" / "reproduce.py");
  CHECK(run_capture("reproduce --quick", tmp / "r.txt", out, env) == 1);
  CHECK(contains(out, "pdlab: error: " + (tmp / "data" / "tools" / "reproduce.py").string() + " not found"));
}

TEST_CASE("registry: reproduce.py accepts every option pdlab hands it") {
  // The real reproduce.py, with a study filter that matches none: it parses every option pdlab
  // passes, runs nothing and writes the (empty) report where --report says.
  TempDir tmp("test_registry", "reproduce");
  std::string out;
  REQUIRE(run_capture(fmt::format("reproduce --quick -j 2 --force --only none_such --out '{}' --report '{}'",
                                  (tmp / "runs").string(), (tmp / "report").string()),
                      tmp / "r.txt", out) == 0);
  CAPTURE(out);
  CHECK(fs::exists(tmp / "report" / "index.md"));
  CHECK(contains(out, "pdlab reproduce: 0 studies"));
}
