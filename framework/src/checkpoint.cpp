// Restart files: layout and atomic writes (checkpoint.hpp).
#include "pdlab/checkpoint.hpp"
#include "pdlab/output.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <tuple>

#include <fmt/core.h>

#include "pdlab/comm.hpp"

namespace fs = std::filesystem;

namespace pdlab {
namespace {

constexpr char kMagic[8] = {'P', 'D', 'L', 'A', 'B', 'C', 'K', '1'};

uint64_t fnv1a(const char* p, size_t n) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a 64-bit offset basis and prime (Fowler, Noll, Vo)
  for (size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(p[i])) * 1099511628211ull;
  return h;
}

template <class T>
void put_raw(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof v);
}

struct Reader {
  const std::string& s;
  size_t pos = 0;
  void need(size_t n) const {
    if (n > s.size() - pos) throw std::runtime_error("checkpoint: truncated");
  }
  template <class T>
  T raw() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, s.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  std::string bytes(uint64_t n) {
    need(n);
    std::string r = s.substr(pos, n);
    pos += n;
    return r;
  }
};

// A file of DIR/checkpoints: step_<12 digits>.ckpt (one process) or
// step_<12 digits>.rank<r>-of-<P>.ckpt (rank r of P).
struct CkptFile {
  long step = 0;
  int rank = 0, ranks = 1;
  fs::path path;
};

// A run of lo to hi decimal digits of f at `at` (no more digits after them), moving past it.
std::optional<long> digits(const std::string& f, size_t& at, size_t lo, size_t hi) {
  size_t n = 0;
  while (at + n < f.size() && std::isdigit(static_cast<unsigned char>(f[at + n]))) ++n;
  if (n < lo || n > hi) return std::nullopt;
  const long v = std::stol(f.substr(at, n));
  at += n;
  return v;
}

// step_<12 digits>.ckpt, or step_<12 digits>.rank<r>-of-<P>.ckpt (r, P of at most six digits, P >= 2:
// a run on one process writes plain names).
std::optional<CkptFile> parse_name(const fs::path& p) {
  const std::string f = p.filename().string();
  size_t at = 0;
  const auto eat = [&](const std::string& lit) {
    if (f.compare(at, lit.size(), lit) != 0) return false;
    at += lit.size();
    return true;
  };
  if (!eat("step_")) return std::nullopt;
  const auto step = digits(f, at, 12, 12);
  if (!step) return std::nullopt;
  CkptFile c{*step, 0, 1, p};
  if (eat(".rank")) {
    const auto r = digits(f, at, 1, 6);
    if (!r || !eat("-of-")) return std::nullopt;
    const auto n = digits(f, at, 1, 6);
    if (!n || *n < 2) return std::nullopt;
    c.rank = static_cast<int>(*r), c.ranks = static_cast<int>(*n);
  }
  if (!eat(".ckpt") || at != f.size()) return std::nullopt;
  return c;
}

// Every checkpoint file in DIR/checkpoints, oldest step first (then by rank count and rank).
std::vector<CkptFile> all_checkpoint_files(const std::string& out_dir) {
  std::vector<CkptFile> files;
  const fs::path dir = fs::path(out_dir) / kCheckpointDir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return files;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (auto c = parse_name(e.path())) files.push_back(std::move(*c));
  std::sort(files.begin(), files.end(), [](const CkptFile& a, const CkptFile& b) {
    return std::tie(a.step, a.ranks, a.rank) < std::tie(b.step, b.ranks, b.rank);
  });
  return files;
}

// The files of rank `rank` of a run over `ranks` ranks (1: a one-process run's), oldest first.
std::vector<fs::path> checkpoint_files(const std::string& out_dir, int rank = 0, int ranks = 1) {
  std::vector<fs::path> files;
  for (const CkptFile& c : all_checkpoint_files(out_dir))
    if (c.ranks == ranks && c.rank == rank) files.push_back(c.path);
  return files;
}

}  // namespace

std::string serialize_checkpoint(const Checkpoint& c) {
  std::string s(kMagic, sizeof kMagic);
  const std::string meta = c.meta.dump();
  put_raw<uint64_t>(s, meta.size());
  s += meta;
  put_raw<uint32_t>(s, static_cast<uint32_t>(c.arrays.size()));
  for (const auto& [name, bytes] : c.arrays) {
    put_raw<uint32_t>(s, static_cast<uint32_t>(name.size()));
    s += name;
    put_raw<uint64_t>(s, bytes.size());
    s += bytes;
  }
  put_raw<uint64_t>(s, fnv1a(s.data(), s.size()));
  return s;
}

Checkpoint parse_checkpoint(const std::string& bytes) {
  if (bytes.size() < sizeof kMagic + 8 + 4 + 8 || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw std::runtime_error("checkpoint: not a pdlab checkpoint (bad magic or too short)");
  uint64_t stored;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (stored != fnv1a(bytes.data(), bytes.size() - 8)) throw std::runtime_error("checkpoint: checksum mismatch (damaged file)");
  const std::string body = bytes.substr(0, bytes.size() - 8);
  Reader r{body, sizeof kMagic};
  Checkpoint c;
  const auto mlen = r.raw<uint64_t>();
  try {
    c.meta = nlohmann::json::parse(r.bytes(mlen));
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("checkpoint: bad metadata: ") + e.what());
  }
  const auto count = r.raw<uint32_t>();
  for (uint32_t i = 0; i < count; ++i) {
    const auto nl = r.raw<uint32_t>();
    std::string name = r.bytes(nl);
    const auto bl = r.raw<uint64_t>();
    c.arrays[name] = r.bytes(bl);
  }
  if (r.pos != body.size()) throw std::runtime_error("checkpoint: trailing bytes");
  return c;
}

// One process's checkpoint: the one part of a run on one rank.
std::string write_checkpoint(const std::string& out_dir, long step, const Checkpoint& c, int keep) {
  const std::string path = write_checkpoint_part(out_dir, step, c, 0, 1);
  prune_checkpoint_parts(out_dir, 0, 1, keep);
  return path;
}

Checkpoint read_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("cannot open {}", path));
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return parse_checkpoint(ss.str());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(fmt::format("{}: {}", path, e.what()));
  }
}

std::optional<std::pair<std::string, Checkpoint>> newest_checkpoint(const std::string& out_dir) {
  auto files = checkpoint_files(out_dir);
  for (auto it = files.rbegin(); it != files.rend(); ++it) {
    try {
      return std::make_pair(it->string(), read_checkpoint(it->string()));
    } catch (const std::exception& e) {
      fmt::print(stderr, "pdlab: warning: skipping damaged checkpoint: {}\n", e.what());
    }
  }
  return std::nullopt;
}

std::string checkpoint_file_name(long step, int rank, int ranks) {
  return ranks < 2 ? fmt::format("step_{:012d}.ckpt", step) : fmt::format("step_{:012d}.rank{}-of-{}.ckpt", step, rank, ranks);
}

std::string write_checkpoint_part(const std::string& out_dir, long step, const Checkpoint& c, int rank, int ranks) {
  const fs::path dir = fs::path(out_dir) / kCheckpointDir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create {}: {}", dir.string(), ec.message()));
  const std::string path = (dir / checkpoint_file_name(step, rank, ranks)).string();
  write_file_atomic(path, serialize_checkpoint(c));  // temporary file, fsync, rename, fsync of the folder
  return path;
}

void prune_checkpoint_parts(const std::string& out_dir, int rank, int ranks, int keep) {
  const auto files = checkpoint_files(out_dir, rank, ranks);
  std::error_code ec;
  for (size_t i = 0; i + static_cast<size_t>(std::max(keep, 1)) < files.size(); ++i) fs::remove(files[i], ec);
}

std::vector<int> checkpoint_rank_counts(const std::string& out_dir) {
  std::set<int> counts;
  for (const CkptFile& c : all_checkpoint_files(out_dir)) counts.insert(c.ranks);
  return {counts.begin(), counts.end()};
}

namespace {
// The steps with at least one file of a run over `ranks` ranks, newest first, as rank 0 lists
// them (so that every rank tries the same steps in the same order).
std::vector<long> candidate_steps(const std::string& out_dir, int ranks) {
  std::vector<double> steps;
  if (comm::root())
    for (const CkptFile& c : all_checkpoint_files(out_dir))
      if (c.ranks == ranks && (steps.empty() || steps.back() != static_cast<double>(c.step)))
        steps.push_back(static_cast<double>(c.step));  // exact: steps are far below 2^53
  double count = static_cast<double>(steps.size());
  comm::broadcast(&count, 1, 0);
  steps.resize(static_cast<size_t>(count));
  comm::broadcast(steps.data(), steps.size(), 0);
  return {steps.rbegin(), steps.rend()};
}

// This rank's file of `step`, read back and checked to be its own; nullopt (with a warning) if not.
std::optional<Checkpoint> read_own_part(const std::string& path, int rank, int ranks) {
  try {
    Checkpoint c = read_checkpoint(path);
    if (c.meta.value("rank", -1) != rank || c.meta.value("ranks", 0) != ranks)
      throw std::runtime_error(fmt::format("{}: written as rank {} of {}, expected rank {} of {}", path,
                                           c.meta.value("rank", -1), c.meta.value("ranks", 0), rank, ranks));
    return c;
  } catch (const std::exception& e) {
    fmt::print(stderr, "pdlab: warning: skipping damaged checkpoint: {}\n", e.what());
    return std::nullopt;
  }
}
}  // namespace

std::optional<std::pair<std::string, Checkpoint>> newest_checkpoint_part(const std::string& out_dir, int rank, int ranks) {
  for (long step : candidate_steps(out_dir, ranks)) {
    const std::string path = (fs::path(out_dir) / kCheckpointDir / checkpoint_file_name(step, rank, ranks)).string();
    std::optional<Checkpoint> mine = read_own_part(path, rank, ranks);
    if (!comm::any(!mine)) return std::make_pair(path, std::move(*mine));  // intact on every rank
  }
  return std::nullopt;
}

void remove_checkpoints(const std::string& out_dir) {
  std::error_code ec;
  fs::remove_all(fs::path(out_dir) / kCheckpointDir, ec);
}

}  // namespace pdlab
