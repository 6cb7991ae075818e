// The pdlab commands, one file each (cmd_<name>.cpp): each adds its subcommand and options to the
// CLI11 app and returns what runs it once the command line is parsed; main.cpp only parses and
// dispatches. The helpers below are shared by several commands (common.cpp).
#pragma once
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace pdlab::cli {

namespace fs = std::filesystem;

struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;  // returns the exit code
};

Command add_run(CLI::App& app);
Command add_check(CLI::App& app);
Command add_list(CLI::App& app);
Command add_describe(CLI::App& app);
Command add_validate(CLI::App& app);
Command add_reproduce(CLI::App& app);
Command add_study(CLI::App& app);
Command add_bench(CLI::App& app);

// Where the files pdlab reads at run time live: the Python tools (tools/*.py), experiments/ and
// validation/reference.toml. The one lookup, in this order:
//   1. the environment variable PDLAB_SOURCE_DIR (a source checkout, or any folder laid out alike);
//   2. a binary in this build tree: the source tree it was built from;
//   3. otherwise the installed layout next to the binary: PREFIX/bin/pdlab -> PREFIX/share/pdlab.
struct DataDir {
  enum class Origin { environment, source_tree, installed };
  fs::path path;
  Origin origin;
};
const DataDir& data_dir();

// This executable, resolved (the Python drivers and studies run it again).
std::string self_exe();
// Debian's interpreter, which sees python3-matplotlib, -h5py and -numpy.
std::string python();
std::string shell_quote(const std::string& s);

// The options validate and reproduce share, passed on to their Python driver with the internal
// --pdlab EXE (tools/validate.py, tools/reproduce.py): --pdlab EXE [--quick] --jobs N [--force]
// [--out DIR] [--report R].
struct DriverArgs {
  bool quick = false, force = false;
  int jobs = 1;
  std::string out, report;
};
std::vector<std::string> driver_argv(const DriverArgs& a);

// Run DATA/tools/<script> under python() with `args`; its exit status. A missing script is an
// error naming the file (exit 1), not a silent success.
int run_script(const std::string& script, const std::vector<std::string>& args);
// Draw the pictures of a finished run or study with DATA/tools/<script> (plot_fields.py,
// plot_study.py). A missing script: an error naming it and exit 1 (the data files are intact);
// a script that fails: a warning, exit 0. A `log` file gets the script's output (appended).
int draw_pictures(const std::string& script, const std::string& out_dir, bool quiet, const std::string& log = "");

}  // namespace pdlab::cli
