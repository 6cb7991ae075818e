// Robustness: interrupted runs, output integrity, fuzz regressions.
//   1. checkpoint / resume: a velocity-Verlet run of a cracking plate killed with SIGKILL at a
//      random instant and resumed with `pdlab run --resume` ends with fields.h5 datasets, history.csv
//      and summary numbers bitwise equal to an uninterrupted run; likewise after SIGTERM (which
//      writes the final checkpoint itself) and after the newest checkpoint is damaged (the older
//      one is used); ARKODE runs, fixed and adaptive step, stopped and resumed likewise. Refusals: a
//      folder without checkpoints, a completed run.
//   2. output integrity: write_file_atomic and write_checkpoint on a full device (/dev/full) and
//      in a folder that cannot exist; `pdlab run -o` below a regular file; a run whose files may
//      not grow past 256 KiB (RLIMIT_FSIZE, as a full disk): one line, status "failed", the
//      snapshots before the failure intact; an HDF5 write failing inside a snapshot leaves
//      fields.h5.incomplete and no index.
//   3. every input in tests/fuzz/regressions/ (inputs that once crashed the loader under the
//      fuzzer) loads or gives an InputError.
// The kill instant is random (seeded from the clock, printed); PDLAB_KILL_SEED=N repeats one.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/core.h>
#include <hdf5.h>
#include <nlohmann/json.hpp>

#include "pdlab/checkpoint.hpp"
#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/output.hpp"
#include "pdlab/registry.hpp"
#include "pdlab/simulation.hpp"

namespace fs = std::filesystem;
using namespace pdlab;
using Clock = std::chrono::steady_clock;

#include "test_util.hpp"
using namespace pdlab::test;

namespace {

const std::string kCase = std::string(PDLAB_TEST_DATA) + "/ckpt_crack.toml";

// pdlab with `args`, stdout and stderr to files, one OpenMP thread; fsize_limit > 0 caps the size
// of every file it writes (RLIMIT_FSIZE; SIGXFSZ ignored, so writes fail with EFBIG instead).
pid_t spawn(const std::vector<std::string>& args, const fs::path& out, const fs::path& err, rlim_t fsize_limit = 0) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(o, 1), dup2(e, 2);
    setenv("OMP_NUM_THREADS", "1", 1);
    setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
    if (fsize_limit) {
      signal(SIGXFSZ, SIG_IGN);
      rlimit rl{fsize_limit, fsize_limit};
      setrlimit(RLIMIT_FSIZE, &rl);
    }
    std::vector<char*> argv;
    std::string exe = PDLAB_EXE;
    argv.push_back(exe.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid, int* signal_out = nullptr) {
  int st = 0;
  waitpid(pid, &st, 0);
  if (signal_out) *signal_out = WIFSIGNALED(st) ? WTERMSIG(st) : 0;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

int run_pdlab(const std::vector<std::string>& args, const fs::path& dir, rlim_t fsize_limit = 0) {
  return wait_exit(spawn(args, dir / "stdout.txt", dir / "stderr.txt", fsize_limit));
}

// Every dataset of an HDF5 file, by path, as raw doubles.
std::map<std::string, std::vector<double>> h5_datasets(const fs::path& file) {
  std::map<std::string, std::vector<double>> out;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE_MESSAGE(f >= 0, "cannot open ", file.string());
  std::vector<std::string> names;
  H5Lvisit(
      f, H5_INDEX_NAME, H5_ITER_INC,
      [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
        static_cast<std::vector<std::string>*>(data)->push_back(name);
        return 0;
      },
      &names);
  for (const auto& n : names) {
    const hid_t d = H5Dopen2(f, n.c_str(), H5P_DEFAULT);
    if (d < 0) continue;  // a group
    const hid_t sp = H5Dget_space(d);
    std::vector<double> v(static_cast<size_t>(H5Sget_simple_extent_npoints(sp)));
    H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(sp);
    H5Dclose(d);
    out[n] = std::move(v);
  }
  H5Fclose(f);
  return out;
}

// The run's outcome that must not depend on interruptions: every field bit, the history text,
// and the summary's counts and physics.
void require_identical_runs(const fs::path& a, const fs::path& b) {
  const auto fa = h5_datasets(a / "fields.h5"), fb = h5_datasets(b / "fields.h5");
  REQUIRE(fa.size() == fb.size());
  REQUIRE(fa.size() >= 1 + 3 * 5);  // coordinates + 3 fields x 5 snapshots
  for (const auto& [name, va] : fa) {
    CAPTURE(name);
    REQUIRE(fb.count(name) == 1);
    const auto& vb = fb.at(name);
    REQUIRE(va.size() == vb.size());
    CHECK(std::memcmp(va.data(), vb.data(), va.size() * sizeof(double)) == 0);
  }
  CHECK(read_text(a / "history.csv") == read_text(b / "history.csv"));
  CHECK(read_text(a / "fields.xmf") == read_text(b / "fields.xmf"));
  const auto sa = nlohmann::json::parse(read_text(a / "summary.json"));
  const auto sb = nlohmann::json::parse(read_text(b / "summary.json"));
  CHECK(sb["status"] == "completed");
  for (const char* k : {"steps", "end_time", "broken_bonds", "energy", "crack", "probes", "rhs_evaluations", "source_file"}) {
    CAPTURE(k);
    CHECK(sa[k] == sb[k]);
  }
}

// The reference: one uninterrupted run (shared by the cases below), and its wall time.
struct Reference {
  TempDir dir{"rob", "ref"};
  double wall = 0;
  Reference() {
    const auto t0 = Clock::now();
    const int rc = run_pdlab({"run", kCase, "-q", "--no-plots", "-o", (dir / "out").string()}, dir.path);
    wall = std::chrono::duration<double>(Clock::now() - t0).count();
    REQUIRE_MESSAGE(rc == 0, read_text(dir / "stderr.txt"));
    const auto s = nlohmann::json::parse(read_text(dir / "out" / "summary.json"));
    REQUIRE(s["broken_bonds"].get<long>() > 0);  // the case must exercise the broken flags
  }
};
Reference& reference() {
  static Reference r;
  return r;
}

size_t count_checkpoints(const fs::path& out) {
  size_t n = 0;
  std::error_code ec;
  if (fs::is_directory(out / kCheckpointDir, ec))
    for (const auto& e : fs::directory_iterator(out / kCheckpointDir))
      if (e.path().extension() == ".ckpt") ++n;
  return n;
}

}  // namespace

TEST_CASE("robustness: a run killed with SIGKILL at a random instant and resumed is bit-identical to an uninterrupted one") {
  Reference& ref = reference();
  TempDir tmp("rob", "kill");
  const fs::path out = tmp / "out";
  unsigned seed = static_cast<unsigned>(Clock::now().time_since_epoch().count());
  if (const char* s = std::getenv("PDLAB_KILL_SEED")) seed = static_cast<unsigned>(std::strtoul(s, nullptr, 10));
  std::mt19937 rng(seed);
  bool killed = false;
  for (int attempt = 0; attempt < 4 && !killed; ++attempt) {
    fs::remove_all(out);
    const pid_t pid = spawn({"run", kCase, "-q", "--no-plots", "-o", out.string(), "--checkpoint-interval", "0.05"},
                            tmp / "stdout.txt", tmp / "stderr.txt");
    // Wait for the first checkpoint, then a random part of the rest of the run.
    const auto t0 = Clock::now();
    while (count_checkpoints(out) == 0 && std::chrono::duration<double>(Clock::now() - t0).count() < 60) {
      int st;
      if (waitpid(pid, &st, WNOHANG) == pid) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    const double delay = std::uniform_real_distribution<double>(0.0, 0.6)(rng) * ref.wall;
    MESSAGE(fmt::format("seed {}: SIGKILL {:.3f} s after the first checkpoint (the run takes {:.2f} s)", seed, delay, ref.wall));
    std::this_thread::sleep_for(std::chrono::duration<double>(delay));
    kill(pid, SIGKILL);
    int sig = 0;
    wait_exit(pid, &sig);
    killed = sig == SIGKILL;
  }
  REQUIRE(killed);
  CHECK_FALSE(fs::exists(out / "summary.json"));
  REQUIRE(count_checkpoints(out) >= 1);
  const int rc = run_pdlab({"run", "--resume", out.string(), "-q", "--no-plots"}, tmp.path);
  REQUIRE_MESSAGE(rc == 0, read_text(tmp / "stderr.txt"));
  const auto s = nlohmann::json::parse(read_text(out / "summary.json"));
  CHECK(s.contains("resumed_from"));
  require_identical_runs(ref.dir / "out", out);
}

TEST_CASE("robustness: SIGTERM writes a final checkpoint and an 'interrupted' summary; --resume then finishes bit-identically") {
  Reference& ref = reference();
  TempDir tmp("rob", "term");
  const fs::path out = tmp / "out";
  // No --checkpoint-interval: the signal's checkpoint is the only one.
  const pid_t pid = spawn({"run", kCase, "-q", "--no-plots", "-o", out.string()}, tmp / "stdout.txt", tmp / "stderr.txt");
  const auto t0 = Clock::now();
  while (lines(read_text(out / "history.csv")).size() < 10 && std::chrono::duration<double>(Clock::now() - t0).count() < 60)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGTERM);
  const int rc = wait_exit(pid);
  REQUIRE_MESSAGE(rc == kExitInterrupted, read_text(tmp / "stderr.txt"));
  const auto err = lines(read_text(tmp / "stderr.txt"));
  REQUIRE(err.size() == 1);
  CHECK(err[0].find("final checkpoint") != std::string::npos);
  const auto s = nlohmann::json::parse(read_text(out / "summary.json"));
  CHECK(s["status"] == "interrupted");
  CHECK(count_checkpoints(out) == 1);
  CHECK(h5_datasets(out / "fields.h5").count("coordinates") == 1);  // closed, readable
  REQUIRE(run_pdlab({"run", "--resume", out.string(), "-q", "--no-plots"}, tmp.path) == 0);
  require_identical_runs(ref.dir / "out", out);
}

TEST_CASE("robustness: a damaged newest checkpoint is skipped with a warning and the older one resumes bit-identically") {
  Reference& ref = reference();
  TempDir tmp("rob", "damaged");
  const fs::path out = tmp / "out";
  const pid_t pid = spawn({"run", kCase, "-q", "--no-plots", "-o", out.string(), "--checkpoint-interval", "0"},
                          tmp / "stdout.txt", tmp / "stderr.txt");
  const auto t0 = Clock::now();
  while (count_checkpoints(out) < 2 && std::chrono::duration<double>(Clock::now() - t0).count() < 60)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  kill(pid, SIGKILL);
  wait_exit(pid);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(out / kCheckpointDir))
    if (e.path().extension() == ".ckpt") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() >= 2);  // the newest two are kept (a third while the oldest is being removed)
  {
    std::fstream f(files.back(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(files.back()) / 2));
    f.put('\x5a');  // one byte in the middle of the arrays
  }
  REQUIRE_THROWS_WITH_AS(read_checkpoint(files.back().string()), doctest::Contains("checksum"), std::runtime_error);
  REQUIRE(run_pdlab({"run", "--resume", out.string(), "-q", "--no-plots"}, tmp.path) == 0);
  CHECK(read_text(tmp / "stderr.txt").find("skipping damaged checkpoint") != std::string::npos);
  require_identical_runs(ref.dir / "out", out);
}

// ARKODE (Bogacki-Shampine) on the same cracking plate, to 20 us: stopped as SIGINT stops it after
// `stop_at` steps (the final checkpoint holds the integrator's state, its step controller
// included) and resumed, the run ends with the fields, history and summary of the uninterrupted
// one, and the same integrator statistics (steps, rejections, right-hand sides, step sizes).
void arkode_stop_and_resume(const std::vector<std::string>& sets, long stop_at) {
  register_builtin_plugins();
  TempDir tmp("rob", "arkode");
  std::vector<std::string> all = {"time.integrator=arkode", "time.end=20.0e-6",
                                  "output.snapshots=[0.0, 5.0e-6, 10.0e-6, 15.0e-6, 20.0e-6]"};
  all.insert(all.end(), sets.begin(), sets.end());
  RunOptions straight;
  straight.out_dir = (tmp / "straight").string();
  straight.quiet = true;
  const RunResult ref = run_experiment(load_experiment(kCase, all), straight);
  REQUIRE(ref.exit_code == kExitOk);
  REQUIRE(ref.summary["steps"].get<long>() > stop_at);
  MESSAGE(ref.summary["integrator_stats"].dump());
  RunOptions opt;
  opt.out_dir = (tmp / "resumed").string();
  opt.quiet = true;
  long polls = 0;
  opt.stop_requested = [&polls, stop_at] { return ++polls == stop_at; };
  const RunResult first = run_experiment(load_experiment(kCase, all), opt);
  REQUIRE(first.exit_code == kExitInterrupted);
  CHECK(first.summary["steps"] == stop_at);
  RunOptions again;
  again.out_dir = opt.out_dir;
  again.quiet = true;
  again.resume = true;
  const RunResult second = run_experiment(load_experiment((fs::path(opt.out_dir) / kResolvedConfig).string()), again);
  REQUIRE(second.exit_code == kExitOk);
  require_identical_runs(straight.out_dir, opt.out_dir);
  const auto sa = nlohmann::json::parse(read_text(fs::path(straight.out_dir) / "summary.json"));
  const auto sb = nlohmann::json::parse(read_text(fs::path(opt.out_dir) / "summary.json"));
  CHECK(sa["integrator_stats"] == sb["integrator_stats"]);
  CHECK(sb.contains("resumed_from"));
}

TEST_CASE("robustness: an ARKODE run, fixed or adaptive step, stopped and resumed from its final checkpoint is bit-identical") {
  SUBCASE("fixed step") { arkode_stop_and_resume({"time.dt=0.02e-6"}, 377); }
  SUBCASE("adaptive step") {
    arkode_stop_and_resume({"time.arkode.adaptive=true", "time.arkode.rtol=1e-6", "time.arkode.atol=1e-10"}, 40);
  }
}

TEST_CASE("robustness: --resume and --checkpoint-interval are refused where they cannot work (exit 2, one line)") {
  TempDir tmp("rob", "refuse");
  auto one_line = [&](const std::string& what) {
    const auto err = lines(read_text(tmp / "stderr.txt"));
    CAPTURE(read_text(tmp / "stderr.txt"));
    REQUIRE(err.size() == 1);
    CHECK(err[0].rfind("pdlab: error: ", 0) == 0);
    CHECK(err[0].find(what) != std::string::npos);
  };
  SUBCASE("a folder that is no run") {
    fs::create_directories(tmp / "empty");
    CHECK(run_pdlab({"run", "--resume", (tmp / "empty").string()}, tmp.path) == kExitInput);
    one_line("config.resolved.toml");
  }
  SUBCASE("a completed run") {
    const fs::path o = tmp / "done";
    REQUIRE(run_pdlab({"run", kCase, "-q", "--no-plots", "-o", o.string(), "--set", "time.end=2e-6", "--set",
                       "output.snapshots=[0.0]", "--checkpoint-interval", "0"}, tmp.path) == 0);
    CHECK(run_pdlab({"run", "--resume", o.string()}, tmp.path) == kExitInput);
    one_line("completed");
  }
  SUBCASE("a run that never checkpointed") {
    const fs::path o = tmp / "nock";
    REQUIRE(run_pdlab({"run", kCase, "-q", "--no-plots", "-o", o.string(), "--set", "time.end=2e-6", "--set",
                       "output.snapshots=[0.0]"}, tmp.path) == 0);
    fs::remove(o / "summary.json");
    CHECK(run_pdlab({"run", "--resume", o.string()}, tmp.path) == kExitInput);
    one_line("found none");
  }
  SUBCASE("both a file and --resume") {
    CHECK(run_pdlab({"run", kCase, "--resume", (tmp / "x").string()}, tmp.path) == kExitInput);
    one_line("exactly one");
  }
}

TEST_CASE("robustness: a checkpoint round-trips every byte, and any damage is detected") {
  Checkpoint c;
  c.meta = {{"t", 0.1 + 0.2}, {"n", 7}, {"s", "x"}};
  c.put("d", std::vector<double>{1.0 / 3.0, -0.0, 5e-324});
  c.put("b", std::vector<uint8_t>{0, 1, 1});
  const std::string bytes = serialize_checkpoint(c);
  const Checkpoint r = parse_checkpoint(bytes);
  CHECK(r.meta == c.meta);
  CHECK(r.meta["t"].get<double>() == 0.1 + 0.2);
  CHECK(r.arrays == c.arrays);
  for (size_t cut : {size_t{0}, size_t{7}, bytes.size() / 2, bytes.size() - 1})
    CHECK_THROWS_AS(parse_checkpoint(bytes.substr(0, cut)), std::runtime_error);
  for (size_t pos = 0; pos < bytes.size(); pos += 5) {
    std::string bad = bytes;
    bad[pos] = static_cast<char>(bad[pos] ^ 0x10);
    CHECK_THROWS_AS(parse_checkpoint(bad), std::runtime_error);
  }
}

TEST_CASE("robustness: a full device or an impossible folder gives a clear error and leaves no partial file") {
  TempDir tmp("rob", "io");
  SUBCASE("write_file_atomic onto /dev/full (ENOSPC): throws, no target, no temporary") {
    REQUIRE(fs::exists("/dev/full"));
    const fs::path target = tmp / "summary.json";
    fs::create_symlink("/dev/full", tmp / "summary.json.tmp");  // the temporary file lands on the full device
    REQUIRE_THROWS_WITH_AS(write_file_atomic(target.string(), std::string(1 << 16, 'x')),
                           doctest::Contains("No space left on device"), std::runtime_error);
    CHECK_FALSE(fs::exists(target));
    CHECK_FALSE(fs::is_symlink(tmp / "summary.json.tmp"));
  }
  SUBCASE("write_file_atomic below a regular file") {
    std::ofstream(tmp / "plain") << "x";
    CHECK_THROWS_WITH_AS(write_file_atomic((tmp / "plain" / "summary.json").string(), "{}"), doctest::Contains("Not a directory"),
                         std::runtime_error);
  }
  SUBCASE("write_checkpoint when checkpoints/ is a regular file") {
    std::ofstream(tmp / kCheckpointDir) << "x";
    Checkpoint c;
    CHECK_THROWS_AS(write_checkpoint(tmp.path.string(), 1, c), std::runtime_error);
  }
  SUBCASE("pdlab run -o below a regular file: exit 1, one line, nothing written") {
    std::ofstream(tmp / "plain") << "x";
    CHECK(run_pdlab({"run", kCase, "-q", "-o", (tmp / "plain" / "out").string()}, tmp.path) == kExitFailure);
    const auto err = lines(read_text(tmp / "stderr.txt"));
    CAPTURE(read_text(tmp / "stderr.txt"));
    REQUIRE(err.size() == 1);
    CHECK(err[0].rfind("pdlab: error: ", 0) == 0);
    CHECK(err[0].find("Not a directory") != std::string::npos);
    CHECK(read_text(tmp / "plain") == "x");
  }
  SUBCASE("an HDF5 write failing inside a snapshot: the file is renamed .incomplete, its index removed, the error says so") {
    Points P;
    P.n = 4, P.nx = 2, P.ny = 2, P.dx = 1e-3;
    P.x = {0.5e-3, 1.5e-3, 0.5e-3, 1.5e-3};
    P.y = {0.5e-3, 0.5e-3, 1.5e-3, 1.5e-3};
    const std::vector<double> D = {0.0, 0.25, 0.5, 1.0};
    FieldWriter w(tmp.path.string(), P);
    w.write_snapshot(0.0, {{"damage", 1, D.data(), "1"}});
    REQUIRE(fs::exists(tmp / "fields.h5"));
    REQUIRE(fs::exists(tmp / "fields.xmf"));
    // The second dataset of one name fails in HDF5 after the group and the first were created.
    const std::string expect = "renamed to " + (tmp / "fields.h5").string() + ".incomplete";
    CHECK_THROWS_WITH_AS(w.write_snapshot(1e-6, {{"damage", 1, D.data(), "1"}, {"damage", 1, D.data(), "1"}}),
                         doctest::Contains(expect.c_str()), std::runtime_error);
    CHECK_FALSE(fs::exists(tmp / "fields.h5"));  // nothing that passes for a result
    CHECK(fs::exists(tmp / "fields.h5.incomplete"));
    CHECK_FALSE(fs::exists(tmp / "fields.xmf"));
    CHECK_THROWS_WITH_AS(w.write_snapshot(2e-6, {{"damage", 1, D.data(), "1"}}), doctest::Contains("is closed"), std::runtime_error);
  }
  SUBCASE("a run whose files may not grow past 384 KiB (as a full disk): status failed, earlier snapshots intact") {
    // fields.h5 holds 3200 x 2 coordinates (51 KB) and 3200 x 7 doubles (179 KB: two vectors of
    // three components and the damage) per snapshot, and a snapshot asks for 64 KiB of headroom:
    // the first snapshot fits, the second does not.
    const fs::path o = tmp / "o";
    const int rc = run_pdlab({"run", kCase, "-q", "--no-plots", "-o", o.string()}, tmp.path, 384 * 1024);
    CHECK(rc == kExitFailure);
    const auto err = lines(read_text(tmp / "stderr.txt"));
    CAPTURE(read_text(tmp / "stderr.txt"));
    REQUIRE(err.size() == 1);
    CHECK(err[0].find("pdlab: failed: cannot write snapshot 1 (t = 1e-05 s): the next snapshot would take") == 0);
    CHECK(err[0].find("file size limit") != std::string::npos);
    const auto s = nlohmann::json::parse(read_text(o / "summary.json"));
    CHECK(s["status"] == "failed");
    const auto d = h5_datasets(o / "fields.h5");
    CHECK(d.count("snapshot_000/displacement") == 1);
    const auto x = read_text(o / "fields.xmf");
    CHECK(x.find("snapshot_000") != std::string::npos);
    CHECK(x.find("snapshot_001") == std::string::npos);  // the index never names the broken snapshot
  }
}

TEST_CASE("robustness: a numerical fault stops the run at once: exit 3, step, time and cause named, last_good.h5, no bad data") {
  TempDir tmp("rob", "fault");
  const fs::path o = tmp / "o";
  std::vector<std::string> args = {"run", kCase, "-q", "--no-plots", "-o", o.string(), "--set", "time.allow_unstable=true",
                                   "--set", "model.fracture=false"};
  std::string expect;
  SUBCASE("NaN/Inf: dt = 7 x the stable estimate, no history sample before the overflow") {
    for (const char* a : {"time.dt=2e-6", "time.end=1e-3", "output.history_interval=1e-3", "output.snapshots=[0.0]"})
      args.insert(args.end(), {"--set", a});
    expect = "pdlab: unstable: the state became non-finite (NaN or Inf) at step ";
  }
  SUBCASE("energy above 10 x the work of the loads: dt = 1.45 x the stable estimate") {
    args.insert(args.end(), {"--set", "time.dt=4e-7"});
    expect = "pdlab: unstable: total energy ";
  }
  CHECK(run_pdlab(args, tmp.path) == kExitUnstable);
  const auto err = lines(read_text(tmp / "stderr.txt"));
  CAPTURE(read_text(tmp / "stderr.txt"));
  REQUIRE(err.size() == 1);
  CHECK(err[0].rfind(expect, 0) == 0);
  for (const char* part : {"step ", "t = ", "likely cause: dt = ", "is above the stable step (estimate 2.75e-07 s)", "last_good.h5"})
    CHECK(err[0].find(part) != std::string::npos);
  const auto s = nlohmann::json::parse(read_text(o / "summary.json"));
  CHECK(s["status"] == "unstable");
  // Everything written holds finite numbers only: the snapshots before the fault, the history
  // rows, and the last good state.
  for (const fs::path& f : {o / "fields.h5", o / "last_good.h5"}) {
    const auto d = h5_datasets(f);
    CHECK(d.size() >= 2);
    for (const auto& [name, v] : d) {
      CAPTURE(name);
      CHECK(std::count_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }) == 0);
    }
  }
  const std::string h = read_text(o / "history.csv");
  CHECK(h.find("nan") == std::string::npos);
  CHECK(h.find("inf") == std::string::npos);
}

TEST_CASE("robustness: every fuzzer-found input in tests/fuzz/regressions loads or gives an InputError") {
  register_builtin_plugins();
  const fs::path dir = fs::path(PDLAB_FUZZ_DIR) / "regressions";
  REQUIRE(fs::is_directory(dir));
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().filename() == "README.md") continue;
    CAPTURE(e.path().string());
    ++n;
    try {
      (void)load_experiment_text(read_text(e.path()), e.path().filename().string());
    } catch (const InputError& err) {
      CHECK(std::string(err.what()).find('\n') == std::string::npos);  // still one line
    }
  }
  MESSAGE(n, " regression inputs");
  CHECK(n >= 1);
}

// ----------------------------------------------------------------------------------------------
// Regression: rousseau_single bit for bit against stored values. tests/data/rousseau_single_reference.json
// holds the summary numbers and FNV-1a 64 hashes of the fields.h5 datasets (x and y of vectors)
// of the released run driver; a change of the driver, the integrators, the observers or the
// output that moves any of them fails here. The same for a run interrupted after step 2000 (its
// crack has started) and resumed from its final checkpoint.

namespace {

std::string fnv1a_hex(const std::vector<double>& v) {
  uint64_t h = 0xcbf29ce484222325ull;
  const auto* p = reinterpret_cast<const unsigned char*>(v.data());
  for (size_t i = 0; i < v.size() * sizeof(double); ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return fmt::format("{:016x}", h);
}

// The x and y components of a vector stored with `comps` per point.
std::vector<double> xy_of(const std::vector<double>& v, size_t comps) {
  std::vector<double> out;
  for (size_t i = 0; i < v.size(); i += comps) out.insert(out.end(), v.begin() + static_cast<long>(i), v.begin() + static_cast<long>(i + 2));
  return out;
}

void check_against_reference(const fs::path& run_dir) {
  const auto ref = nlohmann::json::parse(read_text(fs::path(PDLAB_TEST_DATA) / "rousseau_single_reference.json")).at("summary");
  const auto s = nlohmann::json::parse(read_text(run_dir / "summary.json"));
  REQUIRE(s["status"] == "completed");
  for (const char* k : {"points", "directed_bonds", "bonds", "steps", "dt", "end_time", "stable_dt", "rhs_evaluations",
                        "broken_bonds", "horizon"}) {
    CAPTURE(k);
    CHECK(s[k] == ref[k]);
  }
  for (const char* k : {"kinetic", "strain", "external_work"}) CHECK_MESSAGE(s["energy"][k] == ref["energy"][k], k);
  for (const char* k : {"initiation_time", "length", "max_speed", "tip"}) CHECK_MESSAGE(s["crack"][k] == ref["crack"][k], k);
  CHECK(s["probes"]["bottom"]["arrival_time"] == ref["probes"]["bottom"]["arrival_time"]);
  CHECK(s["probes"]["bottom"]["point"] == ref["probes"]["bottom"]["point"]);
  const auto d = h5_datasets(run_dir / "fields.h5");
  CHECK(fnv1a_hex(d.at("coordinates")) == ref["coordinates"].get<std::string>());
  size_t compared = 0;
  for (const auto& [group, fields] : ref["fields"].items())
    for (const auto& [name, hash] : fields.items()) {
      if (name == "time") continue;
      CAPTURE(group);
      CAPTURE(name);
      const std::string path = group + "/" + name;
      REQUIRE(d.count(path) == 1);
      const std::vector<double>& v = d.at(path);
      const bool vector = name == "displacement" || name == "velocity";
      CHECK(fnv1a_hex(vector ? xy_of(v, 3) : v) == hash.get<std::string>());
      ++compared;
    }
  CHECK(compared == 16);  // 4 snapshots x 4 fields
}

}  // namespace

TEST_CASE("regression: rousseau_single reproduces its stored summary numbers and fields.h5 bit for bit, resumed or not") {
  register_builtin_plugins();
  TempDir tmp("rob", "reference");
  const std::string file = std::string(PDLAB_SOURCE_DIR) + "/experiments/rousseau_single.toml";
  SUBCASE("one uninterrupted run") {
    RunOptions opt;
    opt.out_dir = (tmp / "straight").string();
    opt.quiet = true;
    REQUIRE(run_experiment(load_experiment(file), opt).exit_code == kExitOk);
    check_against_reference(opt.out_dir);
  }
  SUBCASE("a run stopped after step 2000 and resumed from its final checkpoint") {
    RunOptions opt;
    opt.out_dir = (tmp / "resumed").string();
    opt.quiet = true;
    long polls = 0;
    opt.stop_requested = [&polls] { return ++polls == 2000; };
    const RunResult first = run_experiment(load_experiment(file), opt);
    REQUIRE(first.exit_code == kExitInterrupted);
    CHECK(first.summary["steps"] == 2000);
    CHECK(first.summary["broken_bonds"].get<long>() > 0);  // the crack had started (step 1702)
    RunOptions again;
    again.out_dir = opt.out_dir;
    again.quiet = true;
    again.resume = true;
    const ExperimentConfig saved = load_experiment((fs::path(opt.out_dir) / kResolvedConfig).string());
    REQUIRE(run_experiment(saved, again).exit_code == kExitOk);
    check_against_reference(opt.out_dir);
  }
}

// ----------------------------------------------------------------------------------------------
// Checkpoints hold every observer by construction: each observer of make_observers, after a run
// of ckpt_crack to t = 25 us (a crack growing, probes arrived, snapshots written, history rows),
// saves a state that restores into a fresh run of the same file and saves again to the same
// JSON and the same arrays.

TEST_CASE("checkpoints: every registered observer survives save and restore") {
  register_builtin_plugins();
  TempDir tmp("rob", "observers");
  const ExperimentConfig cfg = load_experiment(kCase);
  struct Live {
    std::unique_ptr<System> sys;
    std::unique_ptr<Integrator> integ;
    std::vector<std::unique_ptr<Observer>> observers;
    std::unique_ptr<RunContext> ctx;
  };
  RunOptions opt;
  opt.out_dir = (tmp / "run").string();
  opt.quiet = true;
  fs::create_directories(opt.out_dir);
  const auto make = [&](bool resumed) {
    Live L;
    L.sys = std::make_unique<System>(cfg);
    L.integ = Registry<Integrator>::instance().find(cfg.time.integrator)->make(cfg.time.params);
    L.observers = make_observers(cfg, opt);
    L.ctx = std::make_unique<RunContext>(cfg, opt, *L.sys, *L.integ);
    L.ctx->dt = *cfg.time.dt, L.ctx->stable_dt = L.sys->stable_dt(), L.ctx->resumed = resumed;
    for (double t = 0.5e-6; t <= 40e-6 * (1 + 1e-12); t += 0.5e-6) L.ctx->stops.push_back({t, true, false});
    for (auto& o : L.observers) L.ctx->observers.push_back(o.get());
    L.ctx->t_run0 = std::chrono::steady_clock::now();
    RunContext* c = L.ctx.get();
    L.sys->set_after_step([c](long step, double t, const double*, const double*) {
      for (Observer* o : c->observers) o->step(*c, step, t);
    });
    return L;
  };
  Live A = make(false);
  A.integ->init(*A.sys, 0.0, *cfg.time.dt);
  for (Observer* o : A.ctx->observers) o->start(*A.ctx);
  size_t snapshots = 1;  // the file asks for one at t = 0
  for (; A.ctx->stops[A.ctx->stop_index].t < 25e-6; ++A.ctx->stop_index) {
    Stop s = A.ctx->stops[A.ctx->stop_index];
    s.snapshot = A.ctx->stop_index % 10 == 9;
    snapshots += s.snapshot;
    A.integ->advance_to(s.t);
    for (Observer* o : A.ctx->observers) o->sample(*A.ctx, s);
  }
  REQUIRE(A.sys->counters().broken_directed > 0);
  const Checkpoint ck = save_checkpoint(*A.ctx);

  Live B = make(true);
  const SavedSystem kept{ck.get<double>("state"), ck.get<uint8_t>("broken"), ck.meta.at("rhs_evaluations").get<long>(),
                         ck.meta.at("broken_directed").get<size_t>(), opt_of(ck.meta.at("initiation_time"))};
  B.sys->restore(kept, [&] {
    B.integ->init(*B.sys, 0.0, *cfg.time.dt);
    B.integ->restore_state(ck.meta.at("integrator_state"), ck.get<double>("integrator"));
  });
  B.ctx->stop_index = ck.meta.at("stop_index").get<size_t>();
  restore_observers(*B.ctx, ck);
  for (Observer* o : B.ctx->observers) o->start(*B.ctx);
  const Checkpoint again = save_checkpoint(*B.ctx);

  const auto& saved = ck.meta.at("observers");
  REQUIRE(saved.size() == A.observers.size());
  for (const auto& o : A.observers) {
    CAPTURE(o->name());
    REQUIRE(saved.contains(o->name()));
    CHECK(again.meta.at("observers").at(o->name()) == saved.at(o->name()));
  }
  // The arrays (the energy guard's last good state among them), byte for byte.
  CHECK(ck.arrays == again.arrays);
  CHECK(ck.arrays.count("energy/good_state") == 1);
  // What the observers hold is not trivial at this point of the run.
  CHECK(saved.at("history").at("text").get<std::string>().size() > 1000);
  CHECK(saved.at("snapshots").at("times").size() == snapshots);
  CHECK(saved.at("energy").at("work").get<double>() > 0);
  CHECK(saved.at("cracks").at(0).at("tips").at(0).at("samples").size() > 1);
  CHECK(!saved.at("probes").at(0).is_null());
}
