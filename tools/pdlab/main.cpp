// pdlab: the command line. Commands, one file each (cmd_<name>.cpp, commands.hpp):
//   run        an experiment file, a study file's variants, or --resume DIR
//   check      validate a file and print what a run would do (points, bonds, stable dt, steps, cost)
//   list       the experiments of ./experiments (else the installed ones) and every plugin
//   describe   a plugin's parameter schema
//   validate   the checks against validation/reference.toml (tools/validate.py)
//   reproduce  every registered study and report/index.md (tools/reproduce.py)
//   study      stability | work-precision (tools/study_*.py)
//   bench      the Google Benchmark program of the right-hand side
// Exit codes: 0 ok, 1 I/O or internal failure, 2 bad input (file or arguments), 3 the run went
// unstable, 4 a validation check failed (validate), 130 interrupted (SIGINT/SIGTERM).
#include <unistd.h>

#include <cstdlib>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "commands.hpp"
#include "pdlab/comm.hpp"
#include "pdlab/error.hpp"
#include "pdlab/plugin_loader.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/simulation.hpp"

using namespace pdlab;

namespace {

// OpenMP threads that spin between parallel regions (libgomp's default) are descheduled when
// another job shares the cores, and a 2-thread run then takes 3-6 x as long (docs/performance.md).
// pdlab defaults to PASSIVE; OMP_WAIT_POLICY=ACTIVE in the environment keeps spinning. libgomp
// reads the variable when it loads, before main, so the default takes one re-execution.
void default_passive_wait(char** argv) {
  if (!std::getenv("OMP_WAIT_POLICY") && setenv("OMP_WAIT_POLICY", "PASSIVE", 1) == 0)
    execv("/proc/self/exe", argv);  // returns only if it failed: run on with libgomp's default
}

// Plugin libraries from outside the tree, loaded before the command runs (docs/plugins.md);
// bad input and failures become the exit codes above, with one line on stderr.
int dispatch(const cli::Command& c, const std::vector<std::string>& plugin_files) {
  try {
    load_plugins(plugin_files);
    return c.run();
  } catch (const InputError& e) {
    // Bad input is found alike on every rank of an MPI run: one line, from rank 0.
    if (comm::root()) fmt::print(stderr, "pdlab: error: {}\n", e.what());
    return kExitInput;
  } catch (const std::exception& e) {
    comm::use(comm::Scope::world);  // a study under mpirun may have left this rank in its group
    if (comm::size() == 1) {
      fmt::print(stderr, "pdlab: error: {}\n", e.what());
      return kExitFailure;
    }
    // A failure of one rank would leave the others waiting: it ends them all.
    fmt::print(stderr, "pdlab: error (rank {}): {}\n", comm::rank(), e.what());
    comm::abort(kExitFailure);
  }
}

}  // namespace

static int cli_main(int argc, char** argv) {
  register_builtin_plugins();
  CLI::App app{"pdlab: peridynamic simulation of dynamic fracture in functionally graded materials"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(PDLAB_VERSION));
  const std::vector<cli::Command> commands = {cli::add_run(app),      cli::add_check(app),     cli::add_list(app),
                                              cli::add_describe(app), cli::add_validate(app),  cli::add_reproduce(app),
                                              cli::add_study(app),    cli::add_bench(app)};
  // validate, reproduce and study load the plugins too (a bad one is refused before any run
  // starts) and hand them on to every pdlab run they start, through PDLAB_PLUGIN_PATH (load_plugins).
  std::vector<std::string> plugin_files;
  for (const auto& c : commands)
    if (c.app->get_name() != "bench")
      c.app->add_option("--plugin", plugin_files, "load a plugin library (.so, or a folder of them) first; repeatable; "
                                                  "also PDLAB_PLUGIN_PATH (':'-separated)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitInput;
  }
  for (const auto& c : commands)
    if (c.app->parsed()) return dispatch(c, plugin_files);
  return kExitOk;
}

// Under mpirun (and only there) MPI starts before the command line is read (comm.hpp).
int main(int argc, char** argv) {
  default_passive_wait(argv);
  comm::start(&argc, &argv);
  const int rc = cli_main(argc, argv);
  comm::stop();
  return rc;
}
