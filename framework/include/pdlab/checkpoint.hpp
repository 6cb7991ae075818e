// Restart files (`pdlab run --checkpoint-interval T`, `pdlab run --resume DIR`).
// A checkpoint holds everything a bit-identical continuation needs: the state [u, v], the broken
// flags, the integrator's own state (Integrator::save_state), the observers' state (work and
// energy accumulators, probe arrivals, crack tracks, history rows so far, snapshots written) as
// JSON scalars plus named binary arrays. Files: DIR/checkpoints/step_<12 digits>.ckpt, each
// written atomically (temporary file, fsync, rename, fsync of the folder), so a kill at any
// instant leaves the previous checkpoint intact; the newest two are kept. The run's resolved
// configuration is DIR/config.resolved.toml, which --resume reads.
//
// File layout (little-endian, this machine's doubles): "PDLABCK1", u64 meta length, meta JSON,
// u32 array count, then per array u32 name length, name, u64 byte count, bytes; last an u64
// FNV-1a hash of everything before it. A file whose hash does not match is refused.
#pragma once
#include <cstring>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace pdlab {

inline constexpr const char* kCheckpointDir = "checkpoints";
inline constexpr const char* kResolvedConfig = "config.resolved.toml";

struct Checkpoint {
  nlohmann::json meta = nlohmann::json::object();
  std::map<std::string, std::string> arrays;  // name -> raw bytes

  template <class T>
  void put(const std::string& name, const std::vector<T>& v) {
    arrays[name].assign(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  template <class T>
  std::vector<T> get(const std::string& name) const {
    const auto it = arrays.find(name);
    if (it == arrays.end()) throw std::runtime_error("checkpoint: array '" + name + "' missing");
    if (it->second.size() % sizeof(T)) throw std::runtime_error("checkpoint: array '" + name + "' has a partial element");
    std::vector<T> v(it->second.size() / sizeof(T));
    if (!v.empty()) std::memcpy(v.data(), it->second.data(), it->second.size());
    return v;
  }
};

// Serialise / parse (the layout above). parse throws std::runtime_error on any damage.
std::string serialize_checkpoint(const Checkpoint& c);
Checkpoint parse_checkpoint(const std::string& bytes);

// Writes DIR/checkpoints/step_<step>.ckpt atomically, then removes all but the newest `keep`.
// Returns the path. Throws std::runtime_error (naming the file and the system error).
std::string write_checkpoint(const std::string& out_dir, long step, const Checkpoint& c, int keep = 2);
Checkpoint read_checkpoint(const std::string& path);
// The newest checkpoint in DIR that reads back intact (damaged ones are skipped with a warning on
// stderr); nullopt when there is none.
std::optional<std::pair<std::string, Checkpoint>> newest_checkpoint(const std::string& out_dir);
// Removes DIR/checkpoints (a fresh run's folder must not hold an earlier run's restart files).
void remove_checkpoints(const std::string& out_dir);

}  // namespace pdlab
