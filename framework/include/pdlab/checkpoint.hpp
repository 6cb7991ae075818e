// Restart files (`pdlab run --checkpoint-interval T`, `pdlab run --resume DIR`).
// A checkpoint holds everything a bit-identical continuation needs: the state [u, v], the broken
// flags, the integrator's own state (Integrator::save_state), the observers' state (work and
// energy accumulators, probe arrivals, crack tracks, history rows so far, snapshots written) as
// JSON scalars plus named binary arrays. Files: DIR/checkpoints/step_<12 digits>.ckpt, each
// written atomically (temporary file, fsync, rename, fsync of the folder), so a kill at any
// instant leaves the previous checkpoint intact; the newest two are kept. The run's resolved
// configuration is DIR/config.resolved.toml, which --resume reads.
//
// A run over P >= 2 MPI ranks (decomposition.hpp): one checkpoint is the set of P files of one
// step, DIR/checkpoints/step_<12 digits>.rank<r>-of-<P>.ckpt, each written by its rank with its
// own part (its held points' state, its bonds' broken flags, its integrator state, its observers'
// state), atomically as above. A step counts only where every rank's file of it reads back intact;
// the newest such step is resumed, on P ranks only (each file holds one rank's strip).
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
// --- a run over P >= 2 MPI ranks ---
// The file name of rank `rank`'s part of the checkpoint of `step` (ranks = 1: step_<step>.ckpt).
std::string checkpoint_file_name(long step, int rank, int ranks);
// Writes this rank's file of `step` atomically; not collective. Returns the path. Throws
// std::runtime_error (naming the file and the system error).
std::string write_checkpoint_part(const std::string& out_dir, long step, const Checkpoint& c, int rank, int ranks);
// Removes this rank's files of all but its newest `keep` steps; not collective (call it once
// every rank has written its file of the newest step).
void prune_checkpoint_parts(const std::string& out_dir, int rank, int ranks, int keep = 2);
// The rank counts the checkpoints in DIR were written on (1: a one-process run), ascending.
std::vector<int> checkpoint_rank_counts(const std::string& out_dir);
// Collective over the `ranks` ranks of this run: the newest step whose `ranks` files all read back
// intact (each rank reads its own; a damaged or missing file is skipped with a warning on stderr
// by the rank that found it, and the step by all); this rank's path and checkpoint of that step,
// nullopt on every rank when there is none.
std::optional<std::pair<std::string, Checkpoint>> newest_checkpoint_part(const std::string& out_dir, int rank, int ranks);

// Removes DIR/checkpoints (a fresh run's folder must not hold an earlier run's restart files).
void remove_checkpoints(const std::string& out_dir);

}  // namespace pdlab
