// Writers: HDF5 fields with an XDMF index ParaView opens directly, and atomic text files.
// fields.h5 layout (docs/output.md): /coordinates (n x 2) [m]; attributes nx, ny, dx on the root
// (a body that is not the full grid: lattice_nx, lattice_ny, x0, y0, dx); points in grid order,
// x fastest (on the full grid point i is column i % nx, row i / nx); one group
// /snapshot_NNN per snapshot with attribute time [s] and one dataset per requested field
// (fields.hpp: scalars n, vectors n x 3 with z = 0), each with a string attribute `unit`.
// A point set on no lattice (Points::on_lattice false: a mesh, a point file) has no lattice
// attribute but points_only = 1 and dx (its mean spacing), and per point /spacing [m] and
// /area [m^2], which fields.xmf adds to every snapshot as the attribute `spacing`.
// The file is flushed after every snapshot and the XDMF rewritten atomically, so both are
// valid at every instant.
#pragma once
#include <functional>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "pdlab/decomposition.hpp"
#include "pdlab/model.hpp"

namespace pdlab {

struct FieldData {
  std::string name;
  int components = 1;
  const double* data = nullptr;
  std::string unit;
};

class FieldWriter {
public:
  // Writes DIR/<stem>.h5 and DIR/<stem>.xmf.
  FieldWriter(const std::string& dir, const Points& points, const std::string& stem = "fields");
  // Resuming a run (checkpoint.hpp): reopen DIR/<stem>.h5, keep the snapshots written before
  // the checkpoint (their times and fields given here, as the checkpoint recorded them) and
  // delete any written after it. Throws std::runtime_error when the file lacks one of them.
  struct Reopen {
    std::vector<double> times;
    std::vector<std::pair<std::string, int>> fields;
  };
  FieldWriter(const std::string& dir, const Points& points, const std::string& stem, const Reopen& reopen);
  ~FieldWriter();
  FieldWriter(const FieldWriter&) = delete;
  FieldWriter& operator=(const FieldWriter&) = delete;
  void write_snapshot(double t, const std::vector<FieldData>& fields);
  void close();

private:
  void write_xdmf() const;
  std::string dir_, stem_;
  size_t n_;
  bool points_only_ = false;  // on no lattice: /spacing, /area and the index's spacing attribute
  long file_ = -1;
  struct Snap {
    double t;
    std::string group;
    std::vector<std::pair<std::string, int>> fields;
  };
  std::vector<Snap> snaps_;
};

// fields.h5 and fields.xmf of a plate decomposed over MPI ranks (decomposition.hpp), the same
// files FieldWriter writes, without gathering the points on one rank: rank 0 creates each
// dataset at the whole plate's size, then every rank in turn (rank order, the file closed in
// between: serial HDF5) writes its owned points' rows into it; rank 0 writes the XDMF index.
// Every call is collective. Field data are the held points' values (`held` points, as System
// holds them); the owned ones are written.
class PartFieldWriter {
public:
  PartFieldWriter(const std::string& dir, const Points& held, const Decomposition& d, const std::string& stem = "fields");
  // Resuming (as FieldWriter's Reopen): rank 0 reopens DIR/<stem>.h5, keeps the snapshots the
  // checkpoint had written and deletes any after them. Throws std::runtime_error on every rank
  // when the file lacks one of them.
  PartFieldWriter(const std::string& dir, const Points& held, const Decomposition& d, const std::string& stem,
                  const FieldWriter::Reopen& reopen);
  void write_snapshot(double t, const std::vector<FieldData>& fields);
  void close() {}

private:
  void in_turn(const std::function<void(long file)>& write) const;
  void cut_back(size_t keep) const;
  std::string dir_, stem_, path_;
  Decomposition d_;
  size_t n_;  // points of the whole plate
  bool points_only_ = false;
  std::vector<std::tuple<double, std::string, std::vector<std::pair<std::string, int>>>> snaps_;
};

// Write `text` (any bytes) to `path` through a temporary file, fsync, rename and fsync of the
// folder; on failure the temporary file is removed. Throws std::runtime_error naming the step.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace pdlab
