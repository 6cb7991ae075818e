// Studies: one file names a base experiment and its variants (each a list of overrides in the
// --set syntax), or a sweep over one key. `pdlab run` on a study runs every variant into
// OUT/<variant>/, optionally in parallel, skips variants whose results are up to date (same
// resolved configuration, same code, completed), and writes OUT/sweep.json and OUT/sweep.csv.
//
//   [study]
//   name = "single_variants"; title = "..."; base = "rousseau_single.toml" (relative to this file)
//   [[variant]]  name = "constant_average", set = ["model.micromodulus=constant", "model.bond=average"]
//   [sweep]      key = "time.dt", values = [2e-8, 4e-8], names = ["dt_0.02us", "dt_0.04us"] (optional)
//                set = ["..."] (optional, applied to every sweep point)
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace pdlab {

struct VariantSpec {
  std::string name;
  std::vector<std::string> overrides;
};

struct StudySpec {
  std::string file, name, title, source, base;  // base: resolved path
  std::vector<std::string> assumptions;
  std::vector<VariantSpec> variants;
};

// True when the TOML file has a [study] table (it cannot be run as a plain experiment).
bool is_study_file(const std::string& path);
// Read and check a study file, including every variant's resolved experiment. Throws InputError.
StudySpec load_study(const std::string& path, const std::vector<std::string>& extra_overrides = {});

struct StudyRunOptions {
  std::string out_dir, exe;  // exe: the pdlab binary that runs each variant (or the code in_process runs)
  int jobs = 1;
  bool force = false, quiet = false, plots = true;
  // When set, runs one variant in this process instead of a `pdlab run` process: the base file,
  // the variant's overrides, its folder, its log file and its threads; returns the exit code and
  // leaves the folder as `pdlab run -o DIR` would. Called from up to `jobs` threads at once.
  // Required under mpirun, where every rank of the current communicator (comm.hpp: the
  // variant's group, or its first rank alone) calls it together, with threads 0 (keep the rank's).
  std::function<int(const std::string& base, const std::vector<std::string>& overrides, const std::string& dir,
                    const std::string& log, int threads)>
      in_process;
  // More code the results depend on, beyond exe, libpdlab and the loaded plugins (the source of
  // plugins that are not files): part of every variant's up-to-date key.
  std::string code_extra;
};
// Returns the worst exit code of the variants (0 when all completed). Under mpirun (comm::size()
// > 1): collective over the world; the variants go to groups of ranks (docs/scaling.md,
// "Studies across ranks"), world rank 0 writes the index, and every rank returns the worst code.
int run_study(const StudySpec& s, const StudyRunOptions& opt);
// A fingerprint of the files' bytes (FNV-1a, 64 bit, as 16 hex digits), in order. A study's
// "up to date" takes that of the pdlab binary, libpdlab and the loaded plugins: a rebuilt code
// reruns every variant. Throws std::runtime_error when a file cannot be read.
std::string code_fingerprint(const std::vector<std::string>& files);

}  // namespace pdlab
