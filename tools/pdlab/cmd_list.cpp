// pdlab list: the experiments of ./experiments (else the installed ones), one line each with its
// paper section, variants, points and estimated cost, and every registered plugin.
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>

#include <fmt/core.h>
#include <fmt/ranges.h>
#include <omp.h>

#include "commands.hpp"
#include "pdlab/config.hpp"
#include "pdlab/point_source.hpp"
#include "pdlab/estimate.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/plugin_loader.hpp"
#include "pdlab/plugins.hpp"
#include "pdlab/shapes.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/stops.hpp"
#include "pdlab/study.hpp"

namespace pdlab::cli {
namespace {

template <class Base>
void list_family() {
  const auto& reg = Registry<Base>::instance();
  fmt::print("  {}:\n", family_name(static_cast<Base*>(nullptr)));
  for (const auto& [name, info] : reg.entries()) fmt::print("    {:<22} {}\n", name, info.summary);
}

// One line of `pdlab list` per experiment: paper section, variants, points, estimated cost (from
// the grid rule and ~pi (delta/dx)^2 bonds per point; nothing is allocated).
struct ListRow {
  std::string kind, title, source;
  size_t variants = 1;
  double points_min = 0, points_max = 0, seconds = 0;
};

void add_to_row(ListRow& row, const ExperimentConfig& c) {
  const double dx = c.discretization.dx;
  double pts = std::max(1.0, std::round(c.geometry.length / dx)) * std::max(1.0, std::round(c.geometry.width / dx));
  if (c.geometry.cloud) {  // a mesh's or point file's own points
    pts = static_cast<double>(c.geometry.cloud->size());
  } else if (!c.geometry.plain()) {  // a shaped body: its shapes' areas (an estimate where they overlap)
    double area = make_shape(c.geometry.body, c.file)->area();
    for (const auto& [add, spec] : c.geometry.ops) area += (add ? 1 : -1) * make_shape(spec, c.file)->area();
    pts = std::clamp(std::round(area / (dx * dx)), 1.0, pts);
  }
  const double r = c.discretization.horizon / dx;
  // Safety-factor runs (no dt before the grid is built): no estimate.
  const double steps = c.time.dt ? static_cast<double>(fixed_step_count(stop_times(c, *c.time.dt), *c.time.dt)) : 0;
  row.points_min = row.points_min > 0 ? std::min(row.points_min, pts) : pts;
  row.points_max = std::max(row.points_max, pts);
  row.seconds += estimated_seconds(c, steps * pts * 3.14159265358979 * r * r, omp_get_max_threads());
}

void print_row(const fs::path& f) {
  ListRow row;
  try {
    if (is_study_file(f.string())) {
      const StudySpec st = load_study(f.string());
      row.kind = "study", row.title = st.title, row.source = st.source, row.variants = st.variants.size();
      for (const auto& v : st.variants) add_to_row(row, load_experiment(st.base, v.overrides));
    } else {
      const ExperimentConfig c = load_experiment(f.string());
      row.kind = "experiment", row.title = c.experiment.title, row.source = c.experiment.source;
      add_to_row(row, c);
    }
  } catch (const InputError& e) {
    fmt::print("  {:<30} (invalid: {})\n", f.filename().string(), e.what());
    return;
  }
  const std::string pts = row.points_min == row.points_max ? fmt::format("{:.0f}", row.points_max)
                                                           : fmt::format("{:.0f}-{:.0f}", row.points_min, row.points_max);
  fmt::print("  {:<30} {:<10} {:>8} {:>15} {:>9.0f}s  {}: {}\n", f.filename().string(), row.kind, row.variants, pts,
             std::ceil(row.seconds), row.source, row.title);
}

// ./experiments of the current folder, else the installed experiments (never a source
// checkout's from elsewhere), with the words that say which.
std::optional<std::pair<fs::path, std::string>> experiments_folder() {
  if (fs::is_directory("experiments")) return std::pair{fs::absolute("experiments"), std::string("./experiments")};
  const DataDir& d = data_dir();
  if (d.origin != DataDir::Origin::source_tree && fs::is_directory(d.path / "experiments"))
    return std::pair{d.path / "experiments", std::string(d.origin == DataDir::Origin::installed ? "installed" : "PDLAB_SOURCE_DIR")};
  return std::nullopt;
}

void list_experiments() {
  const auto folder = experiments_folder();
  if (!folder) {
    fmt::print("experiments: none (no experiments/ folder in {})\n", fs::current_path().string());
    return;
  }
  fmt::print("experiments ({}: {}):\n", folder->second, folder->first.string());
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(folder->first))
    if (e.path().extension() == ".toml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  fmt::print("  {:<30} {:<10} {:>8} {:>15} {:>10}  {}\n", "file", "kind", "variants", "points", "est. cost", "source: title");
  for (const auto& f : files) print_row(f);
  fmt::print("  (est. cost: wall time of all variants on {} threads, from the grid and the measured kernel rate)\n",
             omp_get_max_threads());
}

int list_command() {
  list_experiments();
  fmt::print("plugins:\n");
  for_each_family([]<class Base>() { list_family<Base>(); });
  if (!loaded_plugins().empty()) fmt::print("plugin libraries:\n");
  for (const auto& p : loaded_plugins()) fmt::print("  {}: {}\n", p.path, fmt::join(p.names, ", "));
  return kExitOk;
}

}  // namespace

Command add_list(CLI::App& app) {
  auto* list = app.add_subcommand("list", "list the experiments under ./experiments (else the installed ones) and every "
                                          "registered plugin");
  return {list, [] { return list_command(); }};
}

}  // namespace pdlab::cli
