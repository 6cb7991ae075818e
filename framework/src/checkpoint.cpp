// Restart files: layout and atomic writes (checkpoint.hpp).
#include "pdlab/checkpoint.hpp"
#include "pdlab/output.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/core.h>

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

std::vector<fs::path> checkpoint_files(const std::string& out_dir) {
  std::vector<fs::path> files;
  const fs::path dir = fs::path(out_dir) / kCheckpointDir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string f = e.path().filename().string();
    if (f.starts_with("step_") && e.path().extension() == ".ckpt") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());  // zero-padded step numbers: oldest first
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

std::string write_checkpoint(const std::string& out_dir, long step, const Checkpoint& c, int keep) {
  const fs::path dir = fs::path(out_dir) / kCheckpointDir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create {}: {}", dir.string(), ec.message()));
  const std::string path = (dir / fmt::format("step_{:012d}.ckpt", step)).string();
  write_file_atomic(path, serialize_checkpoint(c));  // temporary file, fsync, rename, fsync of the folder
  auto files = checkpoint_files(out_dir);
  for (size_t i = 0; i + static_cast<size_t>(std::max(keep, 1)) < files.size(); ++i) fs::remove(files[i], ec);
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

void remove_checkpoints(const std::string& out_dir) {
  std::error_code ec;
  fs::remove_all(fs::path(out_dir) / kCheckpointDir, ec);
}

}  // namespace pdlab
