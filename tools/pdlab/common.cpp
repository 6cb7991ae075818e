// Helpers shared by the pdlab commands (commands.hpp): the data folder, Python scripts, pictures.
#include <sys/wait.h>

#include <cstdlib>
#include <system_error>

#include <fmt/core.h>

#include "commands.hpp"
#include "pdlab/simulation.hpp"

namespace pdlab::cli {

std::string self_exe() {
  static const std::string exe = fs::canonical("/proc/self/exe").string();
  return exe;
}

const DataDir& data_dir() {
  static const DataDir dir = [] {
    if (const char* e = std::getenv("PDLAB_SOURCE_DIR"); e && *e) return DataDir{e, DataDir::Origin::environment};
    const fs::path bin = fs::path(self_exe()).parent_path();
    std::error_code ec;
    // PDLAB_BUILD_DIR, PDLAB_BIN_TO_DATA: compile definitions of the pdlab target (CMakeLists.txt).
    if (fs::equivalent(bin, PDLAB_BUILD_DIR, ec)) return DataDir{PDLAB_SOURCE_DIR, DataDir::Origin::source_tree};
    return DataDir{(bin / PDLAB_BIN_TO_DATA).lexically_normal(), DataDir::Origin::installed};
  }();
  return dir;
}

std::string python() { return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3"; }

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::vector<std::string> driver_argv(const DriverArgs& a) {
  std::vector<std::string> v = {"--pdlab", self_exe(), "--jobs", std::to_string(a.jobs)};
  if (a.quick) v.push_back("--quick");
  if (a.force) v.push_back("--force");
  if (!a.out.empty()) v.insert(v.end(), {"--out", a.out});
  if (!a.report.empty()) v.insert(v.end(), {"--report", a.report});
  return v;
}

// DATA/tools/<script>, or an error naming it.
static bool find_script(const std::string& script, fs::path& path, const char* consequence) {
  path = data_dir().path / "tools" / script;
  if (fs::exists(path)) return true;
  fmt::print(stderr, "pdlab: error: {} not found{}{}\n", path.string(),
             data_dir().origin == DataDir::Origin::installed ? " (an incomplete installation?)" : "", consequence);
  return false;
}

int run_script(const std::string& script, const std::vector<std::string>& args) {
  fs::path path;
  if (!find_script(script, path, "")) return kExitFailure;
  std::string cmd = shell_quote(python()) + " " + shell_quote(path.string());
  for (const auto& a : args) cmd += " " + shell_quote(a);
  std::fflush(stdout);
  const int rc = std::system(cmd.c_str());
  return rc != -1 && WIFEXITED(rc) ? WEXITSTATUS(rc) : kExitFailure;
}

int draw_pictures(const std::string& script, const std::string& out_dir, bool quiet, const std::string& log) {
  fs::path path;
  if (!find_script(script, path, fmt::format("; no pictures drawn, the data files in {} are intact", out_dir).c_str()))
    return kExitFailure;
  std::string cmd = shell_quote(python()) + " " + shell_quote(path.string()) + " " + shell_quote(out_dir);
  if (quiet) cmd += " --quiet";
  if (!log.empty()) cmd += " >> " + shell_quote(log) + " 2>&1";
  std::fflush(stdout);
  if (std::system(cmd.c_str()) != 0)
    fmt::print(stderr, "pdlab: warning: plotting failed ({}); the data files are intact\n", cmd);
  return kExitOk;
}

}  // namespace pdlab::cli
