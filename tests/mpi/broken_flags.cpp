// test_mpi's helper: runs an experiment as `pdlab run -q --no-plots FILE -o OUT --set KEY=VALUE...`
// does (under mpirun or not) and writes OUT/broken.bin, the broken flag of every directed bond of the whole
// plate in the one-process bond order. On each rank the ghosts' rows are empty, so its bonds are
// its owned rows' in that order, and the ranks' owned rows follow each other in rank order.
//
//   mpi_broken_flags FILE OUT [KEY=VALUE ...] [--checkpoint-interval T] [--stop-at-poll K]
//   mpi_broken_flags --resume OUT
// --checkpoint-interval as pdlab run's; --stop-at-poll K stops the run as SIGINT would at the K-th
// call of RunOptions::stop_requested (every step on one process, every 64th step over MPI ranks),
// which writes the final checkpoint; --resume continues OUT from its newest checkpoint, as
// `pdlab run --resume OUT` does. broken.bin is written at the end of every run.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/checkpoint.hpp"
#include "pdlab/comm.hpp"
#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"

namespace {

int usage() {
  fmt::print(stderr, "usage: mpi_broken_flags FILE OUT [KEY=VALUE ...] [--checkpoint-interval T] [--stop-at-poll K] | --resume OUT\n");
  return 2;
}

int run(int argc, char** argv) {
  using namespace pdlab;
  if (argc < 3) return usage();
  const bool resume = std::string(argv[1]) == "--resume";
  const std::string out = argv[2];
  RunOptions opt;
  opt.out_dir = out;
  opt.quiet = true;
  opt.resume = resume;
  long stop_at = 0, polls = 0;
  std::vector<std::string> sets;  // KEY=VALUE, as pdlab run --set takes them
  for (int k = 3; k < argc; ++k) {
    const std::string o = argv[k];
    if (!o.starts_with("--")) sets.push_back(o);
    else if (k + 1 == argc) return usage();
    else if (o == "--checkpoint-interval") opt.checkpoint_interval = std::atof(argv[++k]);
    else if (o == "--stop-at-poll") stop_at = std::atol(argv[++k]);
    else return usage();
  }
  if (resume && !sets.empty()) return usage();  // a resume reads its saved configuration
  if (stop_at > 0) opt.stop_requested = [&] { return ++polls == stop_at; };
  const ExperimentConfig cfg = load_experiment(resume ? (std::filesystem::path(out) / kResolvedConfig).string() : argv[1], sets);
  opt.on_finish = [&](const System& S) {
    const std::vector<double> mine(S.bonds().broken.begin(), S.bonds().broken.end());
    const std::vector<double> all = comm::gather_to_root(mine);
    if (!comm::root()) return;
    std::ofstream f(out + "/broken.bin", std::ios::binary);
    for (double b : all) f.put(static_cast<char>(b != 0));
  };
  const RunResult r = run_experiment(cfg, opt);
  if (r.exit_code != kExitOk && comm::root())
    fmt::print(stderr, "mpi_broken_flags: {}: {}\n", r.summary.value("status", ""), r.summary.value("message", ""));
  return r.exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  pdlab::comm::start(&argc, &argv);
  int rc = 1;
  try {
    rc = run(argc, argv);
  } catch (const pdlab::InputError& e) {
    if (pdlab::comm::root()) fmt::print(stderr, "mpi_broken_flags: error: {}\n", e.what());
    rc = 2;
  }
  pdlab::comm::stop();
  return rc;
}
