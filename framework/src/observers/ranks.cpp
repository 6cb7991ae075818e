// The observers' collectives (observer.hpp, Ranks): the one place where what an observer does
// differs between one process and a run decomposed over MPI ranks (System::decomp).
#include <filesystem>
#include <limits>

#include <fmt/core.h>

#include "pdlab/observer.hpp"

namespace pdlab {
namespace {

// One process: fields.h5 of the whole plate (or last_good.h5).
class WholeFile final : public Ranks::FieldFile {
public:
  WholeFile(const std::string& dir, const Points& p, const std::string& stem, const FieldWriter::Reopen* ro)
      : w_(ro ? FieldWriter(dir, p, stem, *ro) : FieldWriter(dir, p, stem)) {}
  void write_snapshot(double t, const std::vector<FieldData>& f) override { w_.write_snapshot(t, f); }
  void close() override { w_.close(); }

private:
  FieldWriter w_;
};

// Over MPI ranks: the same file, each rank writing its own points in turn (collective).
class PartFile final : public Ranks::FieldFile {
public:
  PartFile(const std::string& dir, const Points& held, const Decomposition& d, const std::string& stem,
           const FieldWriter::Reopen* ro)
      : w_(ro ? PartFieldWriter(dir, held, d, stem, *ro) : PartFieldWriter(dir, held, d, stem)) {}
  void write_snapshot(double t, const std::vector<FieldData>& f) override { w_.write_snapshot(t, f); }
  void close() override { w_.close(); }

private:
  PartFieldWriter w_;
};

}  // namespace

std::optional<size_t> Ranks::owned_index(size_t grid_index) const {
  if (!sys_.decomposition()) return grid_index;
  const auto local = sys_.decomposition()->held_local(grid_index);
  if (local && !sys_.decomposition()->owns(*local)) return std::nullopt;
  return local;
}

const double* Ranks::with_ghosts(const double* field, size_t comps, std::vector<double>& buf) const {
  if (!sys_.decomposed()) return field;
  buf.assign(field, field + comps * sys_.n());
  exchange_ghosts(*sys_.decomposition(), buf.data(), comps);
  return buf.data();
}

std::optional<double> Ranks::from_owner(std::optional<double> mine) const {
  if (!sys_.decomposition()) return mine;
  const double none = -std::numeric_limits<double>::infinity();
  const double v = comm::max(mine ? *mine : none);  // the owner's value passes the maximum unchanged
  return v > none ? std::optional<double>(v) : std::nullopt;
}

int Ranks::agree(long step, const std::function<int()>& mine) const {
  if (!sys_.decomposition()) return mine();
  if (step % kRankAgreementSteps != 0) return 0;
  return comm::max(mine());
}

std::unique_ptr<Ranks::FieldFile> Ranks::open_fields(const std::string& dir, const std::string& stem,
                                                     const FieldWriter::Reopen* reopen) const {
  if (sys_.decomposition()) return std::make_unique<PartFile>(dir, sys_.points(), *sys_.decomposition(), stem, reopen);
  return std::make_unique<WholeFile>(dir, sys_.points(), stem, reopen);
}

std::optional<std::string> Ranks::write_fields_once(const std::string& dir, const std::string& stem, double t,
                                                   const std::vector<FieldData>& fields) const {
  if (sys_.decomposition()) {
    PartFieldWriter(dir, sys_.points(), *sys_.decomposition(), stem).write_snapshot(t, fields);
    return std::nullopt;
  }
  try {
    FieldWriter(dir, sys_.points(), stem).write_snapshot(t, fields);
  } catch (const std::exception& e) {
    return std::string(e.what());
  }
  return std::nullopt;
}

std::string Ranks::write_checkpoint(const std::string& out_dir, long step, const Checkpoint& ck) const {
  if (!sys_.decomposition()) return pdlab::write_checkpoint(out_dir, step, ck);
  const Decomposition& d = *sys_.decomposition();
  std::string error;
  try {
    write_checkpoint_part(out_dir, step, ck, d.rank, d.ranks);
  } catch (const std::exception& e) {
    error = e.what();
  }
  if (comm::any(!error.empty()))
    throw std::runtime_error(error.empty() ? "another rank could not write its checkpoint file" : error);
  prune_checkpoint_parts(out_dir, d.rank, d.ranks);
  return (std::filesystem::path(out_dir) / kCheckpointDir / fmt::format("step_{:012d}.rank*-of-{}.ckpt", step, d.ranks)).string();
}

void Ranks::describe_part(nlohmann::json& meta) const {
  if (sys_.decomposition()) meta["rank"] = sys_.decomposition()->rank, meta["ranks"] = sys_.decomposition()->ranks;
}

std::string Ranks::checkpoint_words(const std::string& path, const std::string& out_dir) const {
  if (!sys_.decomposition()) return fmt::format("{}, continue with: pdlab run --resume {}", path, out_dir);
  const int p = sys_.decomposition()->ranks;
  return fmt::format("{} (one file per rank, {} ranks), continue with: mpirun -np {} pdlab run --resume {}", path, p, p, out_dir);
}

}  // namespace pdlab
