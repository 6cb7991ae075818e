// Studies and sweeps (study.hpp): each variant runs as its own `pdlab run` process, so a crash
// or an unstable variant cannot take the others down, and -j N runs N at once. Under mpirun the
// world's ranks form groups, and each group runs its variants in process, decomposed over its
// ranks (docs/scaling.md, "Studies across ranks").
#include "pdlab/study.hpp"

#include <dlfcn.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <thread>

#include <fmt/core.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "pdlab/comm.hpp"
#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/output.hpp"
#include "pdlab/plugin_loader.hpp"
#include "pdlab/simulation.hpp"
#include "pdlab/system.hpp"
#include "pdlab/toml_reader.hpp"

namespace fs = std::filesystem;

namespace pdlab {

bool is_study_file(const std::string& path) {
  try {
    const toml::table t = toml::parse_file(path);
    return t.contains("study");
  } catch (const toml::parse_error&) {
    return false;
  }
}

static std::string toml_literal(const toml::node& n) {
  std::ostringstream os;
  if (const auto* a = n.as_array()) os << *a;
  else if (n.is_string()) os << '"' << *n.value<std::string>() << '"';
  else if (n.is_integer()) os << *n.value<int64_t>();
  else if (n.is_floating_point()) os << fmt::format("{:.17g}", *n.value<double>());
  else if (n.is_boolean()) os << (*n.value<bool>() ? "true" : "false");
  return os.str();
}

static std::string short_value(const toml::node& n) {
  std::string s = toml_literal(n);
  std::string out;
  for (char c : s)
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_') out += c;
    else if (!out.empty() && out.back() != '_') out += '_';
  while (!out.empty() && out.back() == '_') out.pop_back();
  return out.empty() ? "value" : out;
}

StudySpec load_study(const std::string& path, const std::vector<std::string>& extra) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw InputError(path, static_cast<int>(e.source().begin.line), "", fmt::format("TOML syntax error: {}", e.description()));
  }
  StudySpec s;
  s.file = path;
  Section top(&root, "", path, 1);
  Section st = top.sub("study", true);
  s.name = st.string("name");
  s.title = st.string("title", "");
  s.source = st.string("source", "");
  s.assumptions = st.strings("assumptions", std::vector<std::string>{});
  const std::string base = st.string("base");
  s.base = (fs::path(path).parent_path() / base).string();
  if (!fs::exists(s.base)) st.fail("base", fmt::format("expected an experiment file, but {} does not exist", s.base));
  st.finish();
  for (auto& v : top.array_of_tables("variant")) {
    VariantSpec vs;
    vs.name = v.string("name");
    if (vs.name.empty() || vs.name.find_first_of("/\\ \t") != std::string::npos)
      v.fail("name", "expected a non-empty name without spaces or slashes (it names the variant's folder)");
    vs.overrides = v.strings("set", std::vector<std::string>{});
    v.finish();
    s.variants.push_back(vs);
  }
  Section sw = top.sub("sweep");
  if (sw.present()) {
    const std::string key = sw.string("key");
    const toml::array* values = root["sweep"]["values"].as_array();
    sw.allow("values");
    if (!values || values->empty()) sw.fail("values", "expected a non-empty array of values for the swept key");
    auto names = sw.strings("names", std::vector<std::string>{});
    if (!names.empty() && names.size() != values->size())
      sw.fail("names", fmt::format("expected {} names, one per value, got {}", values->size(), names.size()));
    auto common = sw.strings("set", std::vector<std::string>{});
    size_t i = 0;
    for (const auto& val : *values) {
      VariantSpec vs;
      vs.name = names.empty() ? fmt::format("{}_{}", key.substr(key.rfind('.') + 1), short_value(val)) : names[i];
      vs.overrides = common;
      vs.overrides.push_back(key + "=" + toml_literal(val));
      s.variants.push_back(vs);
      ++i;
    }
    sw.finish();
  }
  top.finish();
  if (s.variants.empty()) throw InputError(path, 0, "variant", "a study needs at least one [[variant]] or a [sweep]");
  for (size_t a = 0; a < s.variants.size(); ++a)
    for (size_t b = a + 1; b < s.variants.size(); ++b)
      if (s.variants[a].name == s.variants[b].name)
        throw InputError(path, 0, "variant", fmt::format("duplicate variant name \"{}\"", s.variants[a].name));
  // Every variant must be a valid experiment before anything runs.
  for (auto& v : s.variants) {
    v.overrides.insert(v.overrides.end(), extra.begin(), extra.end());
    try {
      load_experiment(s.base, v.overrides);
    } catch (const InputError& e) {
      throw InputError(path, 0, "variant " + v.name, e.what());
    }
  }
  return s;
}

static std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

static void fnv1a(uint64_t& h, const char* data, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;  // FNV-1a 64 prime
  }
}

std::string code_fingerprint(const std::vector<std::string>& files) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a 64 offset basis (Fowler, Noll, Vo)
  std::vector<char> buf(1 << 16);
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    if (!in) throw std::runtime_error(fmt::format("cannot read {} (for the study's code fingerprint)", f));
    while (in) {
      in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
      fnv1a(h, buf.data(), static_cast<size_t>(in.gcount()));
    }
  }
  return fmt::format("{:016x}", h);
}

// The code a variant's results come from: the pdlab binary that runs it, this library and the
// plugins loaded here (which the runs get through PDLAB_PLUGIN_PATH), and opt.code_extra.
static std::string study_code(const StudyRunOptions& opt) {
  std::vector<std::string> files = {opt.exe};
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&code_fingerprint), &info) && info.dli_fname) files.push_back(info.dli_fname);
  for (const auto& p : loaded_plugins()) files.push_back(p.path);
  const std::string code = code_fingerprint(files);
  if (opt.code_extra.empty()) return code;
  uint64_t h = 1469598103934665603ull;  // FNV-1a 64 offset basis
  fnv1a(h, opt.code_extra.data(), opt.code_extra.size());
  return fmt::format("{}+{:016x}", code, h);
}

namespace {

struct VariantResult {
  std::string status = "pending";
  int code = 0;
  bool skipped = false;
  double wall = 0;
  nlohmann::json summary;
};

// What makes a variant's results up to date: the resolved configuration, and the code that ran it.
std::string variant_key(const StudySpec& s, const VariantSpec& v, const std::string& code) {
  std::ostringstream resolved;
  resolved << load_experiment(s.base, v.overrides).raw;
  return fmt::format("# pdlab {}, code {}\n", PDLAB_VERSION, code) + resolved.str();
}

// Up to date = the same resolved configuration completed before, by the same code; then
// `summary` is that run's summary.json.
bool up_to_date(const fs::path& dir, const std::string& key, nlohmann::json& summary) {
  const fs::path stamp = dir / "config.resolved.toml";
  if (!fs::exists(stamp) || !fs::exists(dir / "summary.json")) return false;
  std::ifstream in(stamp);
  std::stringstream old;
  old << in.rdbuf();
  try {
    std::ifstream js(dir / "summary.json");
    const auto j = nlohmann::json::parse(js);
    const bool fresh = old.str() == key && j.value("status", "") == "completed";
    if (fresh) summary = j;
    return fresh;
  } catch (...) {
    return false;
  }
}

// One `pdlab run` of variant k in its own process (or opt.in_process), its output in
// OUT/<variant>.log. Under mpirun, the ranks of the current communicator (comm.hpp) run it in
// opt.in_process together, `where` says which they are, and their rank 0 keeps the record.
void run_variant(const StudySpec& s, const StudyRunOptions& opt, size_t k, const std::string& key, int threads,
                 VariantResult& row, std::mutex& print_mutex, const std::string& where = "") {
  const auto& v = s.variants[k];
  const fs::path dir = fs::path(opt.out_dir) / v.name;
  const std::string log = (fs::path(opt.out_dir) / (v.name + ".log")).string();
  std::string cmd = shell_quote(opt.exe) + " run " + shell_quote(s.base) + " -q -o " + shell_quote(dir.string()) +
                    fmt::format(" -t {}", threads) + (opt.plots ? "" : " --no-plots");
  for (const auto& o : v.overrides) cmd += " --set " + shell_quote(o);
  cmd += " > " + shell_quote(log) + " 2>&1";
  if (!opt.quiet && comm::root()) {
    std::lock_guard<std::mutex> g(print_mutex);
    fmt::print("pdlab study {}: running {} ({}/{}){}\n", s.name, v.name, k + 1, s.variants.size(), where);
    std::fflush(stdout);
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (opt.in_process) {
    row.code = opt.in_process(s.base, v.overrides, dir.string(), log, threads);
  } else {
    const int rc = std::system(cmd.c_str());
    row.code = WIFEXITED(rc) ? WEXITSTATUS(rc) : 1;
  }
  row.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!comm::root()) return;
  try {
    std::ifstream js(dir / "summary.json");
    row.summary = nlohmann::json::parse(js);
    row.status = row.summary.value("status", "failed");
  } catch (...) {
    row.status = "failed";
  }
  if (row.code != 0 && row.status == "completed") row.status = "failed";  // an earlier run's summary.json
  if (row.code == 0 && row.status == "completed") write_file_atomic((dir / "config.resolved.toml").string(), key);
  std::lock_guard<std::mutex> g(print_mutex);
  if (!opt.quiet)
    fmt::print("pdlab study {}: {} {} in {:.1f} s{}\n", s.name, v.name, row.status, row.wall,
               row.code ? fmt::format(" (exit {}; see {}.log)", row.code, v.name) : "");
  std::fflush(stdout);
}

// Every variant, opt.jobs at a time, each with its share of the cores; up-to-date ones skipped.
std::vector<VariantResult> run_variants(const StudySpec& s, const StudyRunOptions& opt, const std::string& code) {
  std::vector<VariantResult> rows(s.variants.size());
  const int threads_per_job = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / std::max(1, opt.jobs));
  std::atomic<size_t> next{0};
  std::mutex print_mutex;
  auto worker = [&] {
    for (size_t k; (k = next++) < s.variants.size();) {
      const auto& v = s.variants[k];
      const std::string key = variant_key(s, v, code);
      if (!opt.force && up_to_date(fs::path(opt.out_dir) / v.name, key, rows[k].summary)) {
        rows[k].status = "completed";
        rows[k].skipped = true;
        std::lock_guard<std::mutex> g(print_mutex);
        if (!opt.quiet) fmt::print("pdlab study {}: {} is up to date (--force reruns it)\n", s.name, v.name);
        continue;
      }
      run_variant(s, opt, k, key, threads_per_job, rows[k], print_mutex);
    }
  };
  std::vector<std::thread> pool;
  for (int j = 0; j < std::max(1, opt.jobs); ++j) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  return rows;
}

// j at `path`, or null where a key is missing.
nlohmann::json at_path(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* p = &j;
  for (const char* k : path) {
    if (!p->is_object() || !p->contains(k)) return nullptr;
    p = &(*p)[k];
  }
  return *p;
}

nlohmann::json index_row(const VariantSpec& v, const VariantResult& r) {
  using nlohmann::json;
  json arrival = nullptr;
  if (r.summary.contains("probes") && r.summary["probes"].is_object() && !r.summary["probes"].empty())
    arrival = r.summary["probes"].begin().value().value("arrival_time", json(nullptr));
  return {{"variant", v.name},
          {"status", r.status},
          {"skipped", r.skipped},
          {"overrides", v.overrides},
          {"dir", v.name},
          {"points", at_path(r.summary, {"points"})},
          {"steps", at_path(r.summary, {"steps"})},
          {"wall_time_s", r.skipped ? at_path(r.summary, {"wall_time_s"}) : json(r.wall)},
          {"arrival_time", arrival},
          {"initiation_time", at_path(r.summary, {"crack", "initiation_time"})},
          {"crack_length", at_path(r.summary, {"crack", "length"})},
          {"crack_max_speed", at_path(r.summary, {"crack", "max_speed"})},
          {"broken_bonds", at_path(r.summary, {"broken_bonds"})}};
}

std::string csv_row(const VariantSpec& v, const VariantResult& r, const nlohmann::json& row) {
  auto cell = [](const nlohmann::json& x) { return x.is_null() ? std::string() : x.dump(); };
  std::string ov;
  for (const auto& o : v.overrides) ov += (ov.empty() ? "" : "; ") + o;
  std::string ovq = "\"";
  for (char c : ov) ovq += c == '"' ? std::string("\"\"") : std::string(1, c);
  ovq += "\"";
  return fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", v.name, r.status, r.skipped ? 1 : 0, ovq, cell(row["points"]),
                     cell(row["steps"]), cell(row["wall_time_s"]), cell(row["arrival_time"]), cell(row["initiation_time"]),
                     cell(row["crack_length"]), cell(row["crack_max_speed"]), cell(row["broken_bonds"]));
}

// OUT/sweep.json and OUT/sweep.csv; the worst exit code of the variants.
int write_index(const StudySpec& s, const StudyRunOptions& opt, const std::vector<VariantResult>& rows) {
  using nlohmann::json;
  json idx;
  idx["study"] = s.name;
  idx["title"] = s.title;
  idx["source"] = s.source;
  idx["base"] = s.base;
  idx["assumptions"] = s.assumptions;
  json arr = json::array();
  std::string csv = "variant,status,skipped,overrides,points,steps,wall_time_s,arrival_time,initiation_time,crack_length,crack_max_speed,broken_bonds\n";
  int worst = 0;
  for (size_t k = 0; k < rows.size(); ++k) {
    const json row = index_row(s.variants[k], rows[k]);
    arr.push_back(row);
    csv += csv_row(s.variants[k], rows[k], row);
    if (rows[k].status != "completed") worst = std::max(worst, rows[k].code ? rows[k].code : 1);
  }
  idx["variants"] = arr;
  write_file_atomic((fs::path(opt.out_dir) / "sweep.json").string(), idx.dump(2) + "\n");
  write_file_atomic((fs::path(opt.out_dir) / "sweep.csv").string(), csv);
  return worst;
}

// --- Under mpirun (docs/scaling.md, "Studies across ranks") ---

// " on ranks a-b", " on rank a": the world ranks of the current group, whose first is `first`.
std::string ranks_text(int first, int count) {
  return count == 1 ? fmt::format(" on rank {}", first) : fmt::format(" on ranks {}-{}", first, first + count - 1);
}

// Variant k on the current group: skipped where up to date (its rank 0 decides, for all), on
// every rank of the group where it can be decomposed over them, else on the group's first
// rank alone while the others wait.
void run_in_group(const StudySpec& s, const StudyRunOptions& opt, size_t k, const std::string& code, int first,
                  VariantResult& row) {
  const auto& v = s.variants[k];
  const std::string key = variant_key(s, v, code);
  uint8_t skip = comm::root() && !opt.force && up_to_date(fs::path(opt.out_dir) / v.name, key, row.summary);
  comm::broadcast(&skip, 1, 0);
  std::mutex print_mutex;
  if (skip) {
    row.status = "completed", row.skipped = true;
    if (!opt.quiet && comm::root()) fmt::print("pdlab study {}: {} is up to date (--force reruns it)\n", s.name, v.name);
    return;
  }
  const int ranks = comm::size();
  std::optional<InputError> refused;
  try {
    if (ranks > 1) refused = decomposition_refusal(load_experiment(s.base, v.overrides), ranks);
  } catch (const InputError&) {
    // A plugin's refusal of its parameters: the run meets it too, and records the variant failed.
  }
  if (!refused) return run_variant(s, opt, k, key, 0, row, print_mutex, ranks_text(first, ranks));
  if (comm::root()) {
    comm::use(comm::Scope::alone);
    run_variant(s, opt, k, key, 0, row, print_mutex,
                fmt::format("{} alone of its group of {} ({}: {})", ranks_text(first, 1), ranks, refused->key(), refused->message()));
    comm::use(comm::Scope::group);
  }
  comm::idle_barrier();
  row.code = comm::max(comm::root() ? row.code : 0);  // exit codes are not negative
}

// A group rank 0's records of its variants, as text for world rank 0.
std::string rows_text(const std::vector<VariantResult>& rows, const std::vector<size_t>& mine) {
  nlohmann::json j = nlohmann::json::array();
  for (size_t k : mine) {
    const VariantResult& r = rows[k];
    j.push_back({{"k", k}, {"status", r.status}, {"code", r.code}, {"skipped", r.skipped}, {"wall", r.wall}, {"summary", r.summary}});
  }
  return j.dump();
}

// Every group's records on world rank 0 (the others' stay as they are).
void gather_rows(std::vector<VariantResult>& rows, const std::string& mine) {
  for (const std::string& text : comm::gather_to_root(mine)) {
    if (text.empty()) continue;
    for (const auto& r : nlohmann::json::parse(text)) {
      VariantResult& row = rows.at(r.at("k").get<size_t>());
      row.status = r.at("status").get<std::string>(), row.code = r.at("code").get<int>();
      row.skipped = r.at("skipped").get<bool>(), row.wall = r.at("wall").get<double>(), row.summary = r.at("summary");
    }
  }
}

// The study on the world's ranks in groups: group g of G runs variants g, g + G, ... in order
// (a group stops starting variants once one was interrupted); then world rank 0 writes the
// index. Every rank returns the worst exit code.
int run_in_groups(const StudySpec& s, const StudyRunOptions& opt, const std::string& code) {
  if (!opt.in_process) throw std::logic_error("a study under mpirun runs its variants in process (StudyRunOptions::in_process)");
  const size_t n = s.variants.size();
  const int world_rank = comm::rank(), groups = static_cast<int>(std::min<size_t>(static_cast<size_t>(comm::size()), n));
  if (comm::root()) fs::create_directories(opt.out_dir);
  comm::barrier();
  const int g = comm::split_groups(groups);
  const int first = world_rank - comm::rank();  // the group's ranks are consecutive
  std::vector<VariantResult> rows(n);
  std::vector<size_t> mine;
  for (size_t k = static_cast<size_t>(g); k < n; k += static_cast<size_t>(groups)) {
    if (!mine.empty() && rows[mine.back()].code == kExitInterrupted) {
      rows[k].status = "interrupted", rows[k].code = kExitInterrupted;  // not started
    } else {
      run_in_group(s, opt, k, code, first, rows[k]);
    }
    mine.push_back(k);
  }
  const bool keeper = comm::root();
  comm::use(comm::Scope::world);
  comm::idle_barrier();
  gather_rows(rows, keeper ? rows_text(rows, mine) : std::string());
  const int worst = comm::root() ? write_index(s, opt, rows) : 0;
  return comm::max(worst);
}

}  // namespace

int run_study(const StudySpec& s, const StudyRunOptions& opt) {
  const std::string code = study_code(opt);
  if (comm::size() > 1) return run_in_groups(s, opt, code);
  fs::create_directories(opt.out_dir);
  return write_index(s, opt, run_variants(s, opt, code));
}

}  // namespace pdlab
