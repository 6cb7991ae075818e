// The communication interface (comm.hpp): OpenMPI where the build has it (PDLAB_MPI) and the
// process was launched by mpirun, one rank otherwise.
#include "pdlab/comm.hpp"

#include <omp.h>

#include <algorithm>
#include <cstdlib>
#include <string>

#ifdef PDLAB_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only: the C++ bindings want a library pdlab does not link
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace pdlab::comm {
namespace {
bool g_started = false;
int g_rank = 0, g_size = 1;

#ifdef PDLAB_MPI
// An MPI launcher's mark in the environment: OpenMPI's mpirun, PMI (MPICH, Slurm) or PMIx.
bool launched_by_mpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

// Ranks on this node: OpenMPI says, others are taken as one per node.
int local_ranks() {
  const char* s = std::getenv("OMPI_COMM_WORLD_LOCAL_SIZE");
  return s ? std::max(1, std::atoi(s)) : 1;
}
#endif
}  // namespace

bool launched() { return g_started; }
int rank() { return g_rank; }
int size() { return g_size; }

#ifdef PDLAB_MPI

void start(int* argc, char*** argv) {
  if (g_started || !launched_by_mpirun()) return;
  MPI_Init(argc, argv);
  g_started = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  // The cores this process may use (its binding), shared by the ranks of the node unless bound.
  if (!std::getenv("OMP_NUM_THREADS")) omp_set_num_threads(std::max(1, omp_get_num_procs() / local_ranks()));
}

const void* native() {
  static const MPI_Comm world = MPI_COMM_WORLD;
  return g_started ? &world : nullptr;
}

void stop() {
  if (g_started) MPI_Finalize();
  g_started = false;
}

void abort(int code) {
  if (g_started) MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

namespace {
template <class T>
T all_reduce(T v, MPI_Datatype type, MPI_Op op) {
  if (g_size > 1) MPI_Allreduce(MPI_IN_PLACE, &v, 1, type, op, MPI_COMM_WORLD);
  return v;
}
}  // namespace

double sum(double v) { return all_reduce(v, MPI_DOUBLE, MPI_SUM); }
uint64_t sum(uint64_t v) { return all_reduce(v, MPI_UINT64_T, MPI_SUM); }
double min(double v) { return all_reduce(v, MPI_DOUBLE, MPI_MIN); }
double max(double v) { return all_reduce(v, MPI_DOUBLE, MPI_MAX); }
int max(int v) { return all_reduce(v, MPI_INT, MPI_MAX); }
bool any(bool v) { return max(v ? 1 : 0) != 0; }

double ordered_sum(const std::function<double(double)>& more) {
  if (g_size == 1) return more(0.0);
  double acc = 0.0;
  if (g_rank > 0) MPI_Recv(&acc, 1, MPI_DOUBLE, g_rank - 1, 7, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  acc = more(acc);
  if (g_rank + 1 < g_size) MPI_Send(&acc, 1, MPI_DOUBLE, g_rank + 1, 7, MPI_COMM_WORLD);
  MPI_Bcast(&acc, 1, MPI_DOUBLE, g_size - 1, MPI_COMM_WORLD);
  return acc;
}

namespace {
template <class T>
std::vector<T> gather(const std::vector<T>& mine, MPI_Datatype type, bool all) {
  if (g_size == 1) return mine;
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<size_t>(g_size)), displs(static_cast<size_t>(g_size), 0);
  if (all)
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  else
    MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  size_t total = 0;
  for (int r = 0; r < g_size; ++r) displs[static_cast<size_t>(r)] = static_cast<int>(total), total += static_cast<size_t>(counts[static_cast<size_t>(r)]);
  std::vector<T> out(all || g_rank == 0 ? total : 0);
  if (all)
    MPI_Allgatherv(mine.data(), n, type, out.data(), counts.data(), displs.data(), type, MPI_COMM_WORLD);
  else
    MPI_Gatherv(mine.data(), n, type, out.data(), counts.data(), displs.data(), type, 0, MPI_COMM_WORLD);
  return out;
}
}  // namespace

std::vector<double> all_gather(const std::vector<double>& mine) { return gather(mine, MPI_DOUBLE, true); }
std::vector<uint64_t> all_gather(const std::vector<uint64_t>& mine) { return gather(mine, MPI_UINT64_T, true); }
std::vector<double> gather_to_root(const std::vector<double>& mine) { return gather(mine, MPI_DOUBLE, false); }
std::vector<uint64_t> gather_to_root(const std::vector<uint64_t>& mine) { return gather(mine, MPI_UINT64_T, false); }

void broadcast(double* data, size_t count, int from) {
  if (g_size > 1) MPI_Bcast(data, static_cast<int>(count), MPI_DOUBLE, from, MPI_COMM_WORLD);
}
void broadcast(uint8_t* data, size_t count, int from) {
  if (g_size > 1) MPI_Bcast(data, static_cast<int>(count), MPI_BYTE, from, MPI_COMM_WORLD);
}
void barrier() {
  if (g_size > 1) MPI_Barrier(MPI_COMM_WORLD);
}

void exchange(const std::vector<Transfer>& sends, const std::vector<Transfer>& receives) {
  if (sends.empty() && receives.empty()) return;
  std::vector<MPI_Request> req;
  req.reserve(sends.size() + receives.size());
  for (const Transfer& t : receives) {
    req.emplace_back();
    MPI_Irecv(t.data, static_cast<int>(t.count), MPI_DOUBLE, t.peer, 3, MPI_COMM_WORLD, &req.back());
  }
  for (const Transfer& t : sends) {
    req.emplace_back();
    MPI_Isend(t.data, static_cast<int>(t.count), MPI_DOUBLE, t.peer, 3, MPI_COMM_WORLD, &req.back());
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
}

#else  // one process

void start(int*, char***) {}
void stop() {}
void abort(int code) { std::exit(code); }
double sum(double v) { return v; }
uint64_t sum(uint64_t v) { return v; }
double min(double v) { return v; }
double max(double v) { return v; }
int max(int v) { return v; }
bool any(bool v) { return v; }
double ordered_sum(const std::function<double(double)>& more) { return more(0.0); }
std::vector<double> all_gather(const std::vector<double>& mine) { return mine; }
std::vector<uint64_t> all_gather(const std::vector<uint64_t>& mine) { return mine; }
std::vector<double> gather_to_root(const std::vector<double>& mine) { return mine; }
std::vector<uint64_t> gather_to_root(const std::vector<uint64_t>& mine) { return mine; }
void broadcast(double*, size_t, int) {}
void broadcast(uint8_t*, size_t, int) {}
void barrier() {}
const void* native() { return nullptr; }
void exchange(const std::vector<Transfer>&, const std::vector<Transfer>&) {}

#endif

}  // namespace pdlab::comm
