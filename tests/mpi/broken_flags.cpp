// test_mpi's helper: runs an experiment as `pdlab run -q --no-plots FILE -o OUT --set KEY=VALUE...`
// does (under
// mpirun or not) and writes OUT/broken.bin, the broken flag of every directed bond of the whole
// plate in the one-process bond order. On each rank the ghosts' rows are empty, so its bonds are
// its owned rows' in that order, and the ranks' owned rows follow each other in rank order.
#include <fstream>

#include <fmt/core.h>

#include "pdlab/comm.hpp"
#include "pdlab/config.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"

int main(int argc, char** argv) {
  using namespace pdlab;
  comm::start(&argc, &argv);
  if (argc < 3) {
    fmt::print(stderr, "usage: mpi_broken_flags FILE OUT [KEY=VALUE ...]\n");
    return 2;
  }
  const ExperimentConfig cfg = load_experiment(argv[1], std::vector<std::string>(argv + 3, argv + argc));
  RunOptions opt;
  opt.out_dir = argv[2];
  opt.quiet = true;
  opt.on_finish = [&](const System& S) {
    const std::vector<double> mine(S.bonds.broken.begin(), S.bonds.broken.end());
    const std::vector<double> all = comm::gather_to_root(mine);
    if (!comm::root()) return;
    std::ofstream f(std::string(argv[2]) + "/broken.bin", std::ios::binary);
    for (double b : all) f.put(static_cast<char>(b != 0));
  };
  const int rc = run_experiment(cfg, opt).exit_code;
  comm::stop();
  return rc;
}
