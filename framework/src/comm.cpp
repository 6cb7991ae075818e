// The communication interface (comm.hpp): OpenMPI where the build has it (PDLAB_MPI) and the
// process was launched by mpirun, one rank otherwise.
#include "pdlab/comm.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#ifdef PDLAB_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only: the C++ bindings want a library pdlab does not link
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace pdlab::comm {
namespace {
bool g_started = false;
int g_rank = 0, g_size = 1;              // in the current communicator
int g_world_rank = 0, g_world_size = 1;  // in the world's

#ifdef PDLAB_MPI
MPI_Comm g_comm = MPI_COMM_WORLD;   // the current communicator (comm.hpp: Scope)
MPI_Comm g_group = MPI_COMM_NULL;   // this rank's group after split_groups
#endif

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

int group_of(int rank, int ranks, int groups) {
  const int small = ranks / groups, large_groups = ranks % groups;  // the first large_groups have small + 1
  const int in_large = large_groups * (small + 1);
  return rank < in_large ? rank / (small + 1) : large_groups + (rank - in_large) / small;
}

#ifdef PDLAB_MPI

void start(int* argc, char*** argv) {
  if (g_started || !launched_by_mpirun()) return;
  MPI_Init(argc, argv);
  g_started = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &g_world_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_world_size);
  g_rank = g_world_rank, g_size = g_world_size;
  // The cores this process may use (its binding), shared by the ranks of the node unless bound.
  if (!std::getenv("OMP_NUM_THREADS")) omp_set_num_threads(std::max(1, omp_get_num_procs() / local_ranks()));
}

const void* native() { return g_started ? &g_comm : nullptr; }

void stop() {
  if (!g_started) return;
  if (g_group != MPI_COMM_NULL) MPI_Comm_free(&g_group);
  MPI_Finalize();
  g_started = false;
}

void use(Scope scope) {
  if (!g_started) return;  // one rank in every scope
  g_comm = scope == Scope::alone ? MPI_COMM_SELF : scope == Scope::group && g_group != MPI_COMM_NULL ? g_group : MPI_COMM_WORLD;
  MPI_Comm_rank(g_comm, &g_rank);
  MPI_Comm_size(g_comm, &g_size);
}

int split_groups(int groups) {
  groups = std::clamp(groups, 1, g_world_size);
  const int g = group_of(g_world_rank, g_world_size, groups);
  if (!g_started) return g;
  if (g_group != MPI_COMM_NULL) MPI_Comm_free(&g_group);
  MPI_Comm_split(MPI_COMM_WORLD, g, g_world_rank, &g_group);
  use(Scope::group);
  return g;
}

void abort(int code) {
  if (g_started) MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

namespace {
template <class T>
T all_reduce(T v, MPI_Datatype type, MPI_Op op) {
  if (g_size > 1) MPI_Allreduce(MPI_IN_PLACE, &v, 1, type, op, g_comm);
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
  if (g_rank > 0) MPI_Recv(&acc, 1, MPI_DOUBLE, g_rank - 1, 7, g_comm, MPI_STATUS_IGNORE);
  acc = more(acc);
  if (g_rank + 1 < g_size) MPI_Send(&acc, 1, MPI_DOUBLE, g_rank + 1, 7, g_comm);
  MPI_Bcast(&acc, 1, MPI_DOUBLE, g_size - 1, g_comm);
  return acc;
}

namespace {
template <class T>
std::vector<T> gather(const std::vector<T>& mine, MPI_Datatype type, bool all) {
  if (g_size == 1) return mine;
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<size_t>(g_size)), displs(static_cast<size_t>(g_size), 0);
  if (all)
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, g_comm);
  else
    MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, g_comm);
  size_t total = 0;
  for (int r = 0; r < g_size; ++r) displs[static_cast<size_t>(r)] = static_cast<int>(total), total += static_cast<size_t>(counts[static_cast<size_t>(r)]);
  std::vector<T> out(all || g_rank == 0 ? total : 0);
  if (all)
    MPI_Allgatherv(mine.data(), n, type, out.data(), counts.data(), displs.data(), type, g_comm);
  else
    MPI_Gatherv(mine.data(), n, type, out.data(), counts.data(), displs.data(), type, 0, g_comm);
  return out;
}
}  // namespace

std::vector<double> all_gather(const std::vector<double>& mine) { return gather(mine, MPI_DOUBLE, true); }
std::vector<uint64_t> all_gather(const std::vector<uint64_t>& mine) { return gather(mine, MPI_UINT64_T, true); }
std::vector<double> gather_to_root(const std::vector<double>& mine) { return gather(mine, MPI_DOUBLE, false); }
std::vector<uint64_t> gather_to_root(const std::vector<uint64_t>& mine) { return gather(mine, MPI_UINT64_T, false); }

void broadcast(double* data, size_t count, int from) {
  if (g_size > 1) MPI_Bcast(data, static_cast<int>(count), MPI_DOUBLE, from, g_comm);
}
void broadcast(uint8_t* data, size_t count, int from) {
  if (g_size > 1) MPI_Bcast(data, static_cast<int>(count), MPI_BYTE, from, g_comm);
}
void barrier() {
  if (g_size > 1) MPI_Barrier(g_comm);
}

void idle_barrier() {
  if (g_size == 1) return;
  MPI_Request req;
  MPI_Ibarrier(g_comm, &req);
  for (int done = 0; MPI_Test(&req, &done, MPI_STATUS_IGNORE), !done;) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

// Each rank's string, in rank order on rank 0: their lengths, then their bytes end to end.
std::vector<std::string> gather_to_root(const std::string& mine) {
  if (g_size == 1) return {mine};
  const std::vector<uint64_t> lengths = gather_to_root(std::vector<uint64_t>{mine.size()});
  const std::vector<char> all = gather(std::vector<char>(mine.begin(), mine.end()), MPI_CHAR, false);
  std::vector<std::string> out;
  size_t at = 0;
  for (uint64_t len : lengths) out.emplace_back(all.data() + at, len), at += len;
  return out;
}

void exchange(const std::vector<Transfer>& sends, const std::vector<Transfer>& receives) {
  if (sends.empty() && receives.empty()) return;
  std::vector<MPI_Request> req;
  req.reserve(sends.size() + receives.size());
  for (const Transfer& t : receives) {
    req.emplace_back();
    MPI_Irecv(t.data, static_cast<int>(t.count), MPI_DOUBLE, t.peer, 3, g_comm, &req.back());
  }
  for (const Transfer& t : sends) {
    req.emplace_back();
    MPI_Isend(t.data, static_cast<int>(t.count), MPI_DOUBLE, t.peer, 3, g_comm, &req.back());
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
void idle_barrier() {}
std::vector<std::string> gather_to_root(const std::string& mine) { return {mine}; }
int split_groups(int) { return 0; }
void use(Scope) {}
void exchange(const std::vector<Transfer>&, const std::vector<Transfer>&) {}

#endif

}  // namespace pdlab::comm
