// The one communication interface of a run over MPI ranks (docs/scaling.md): start-up, global
// sums, minima, maxima and flags, the ordered sums that keep decomposed results bit for bit
// those of one process, gathers, and the point-to-point transfers of the halo exchange. Every
// global reduction of the framework goes through here. MPI starts only where the process was
// launched by an MPI launcher (mpirun sets OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK); a plain
// `pdlab run`, the tests and a build without MPI (PDLAB_MPI=OFF) see one rank, and every call
// below then returns its argument (or does nothing) without touching MPI.
//
// Every call here is collective (all ranks call it, in the same order) unless it says otherwise.
//
// The ranks every call below works on are those of the current communicator: the world (every
// rank mpirun started; the default), this rank's group (split_groups), or this rank alone. A
// study under mpirun runs each variant on its group's communicator (docs/scaling.md, "Studies
// across ranks"), and the System, the observers and the writers see that group as the whole run.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace pdlab::comm {

// MPI_Init where an MPI launcher started this process and the build has MPI; not collective.
// Sets the OpenMP threads per rank (cores / ranks on this node) unless OMP_NUM_THREADS is set.
void start(int* argc, char*** argv);
// MPI_Finalize if start() started MPI.
void stop();
// Ends every rank of the run with this exit code (MPI_Abort); std::exit where MPI is not started.
[[noreturn]] void abort(int code);
// Not collective: whether MPI runs, this rank, the number of ranks (of the current communicator).
bool launched();
int rank();
int size();
inline bool root() { return rank() == 0; }

// Not collective, no MPI: the group of rank `rank` when `ranks` ranks form `groups` groups of
// consecutive ranks whose sizes differ by at most one, the first ranks % groups groups one rank
// larger. 1 <= groups <= ranks.
int group_of(int rank, int ranks, int groups);
// Collective over the world: splits it into min(groups, world size) groups as group_of says,
// makes this rank's group the current communicator and returns its index.
int split_groups(int groups);
// Not collective: which communicator the calls use from now on. `group` is the world's until
// split_groups; `alone` is this rank by itself (size() 1, no MPI call is made).
enum class Scope { world, group, alone };
void use(Scope scope);

double sum(double v);
uint64_t sum(uint64_t v);
double min(double v);
double max(double v);
int max(int v);
bool any(bool v);

// A sum that continues from rank to rank in rank order: rank 0 calls more(0.0), rank r calls
// more(what rank r - 1 returned); every rank gets the last rank's result. Where the ranks hold
// consecutive parts of a sequence and more() adds its part's terms one by one, the result is bit
// for bit the sequential sum of one process. Latency: size() - 1 hops and one broadcast.
double ordered_sum(const std::function<double(double)>& more);

// Every rank's `mine`, concatenated in rank order, on every rank.
std::vector<double> all_gather(const std::vector<double>& mine);
std::vector<uint64_t> all_gather(const std::vector<uint64_t>& mine);
// Every rank's `mine`, concatenated in rank order, on rank 0 (other ranks get an empty vector).
std::vector<double> gather_to_root(const std::vector<double>& mine);
std::vector<uint64_t> gather_to_root(const std::vector<uint64_t>& mine);
// `count` doubles (or bytes) from rank `from` to every rank.
void broadcast(double* data, size_t count, int from);
void broadcast(uint8_t* data, size_t count, int from);
void barrier();
// A barrier whose waiting ranks sleep between polls (1 ms) instead of holding a core: for ranks
// that may wait long (those of a study's groups that finished first).
void idle_barrier();
// Every rank's `mine`, in rank order, on rank 0 (other ranks get an empty vector).
std::vector<std::string> gather_to_root(const std::string& mine);

// Not collective: the address of the MPI_Comm every call above runs on, for a library that takes
// one (SUNDIALS' parallel vector, models/integrator/arkode.cpp); nullptr where MPI is not started.
const void* native();

// Point-to-point transfers of one exchange (the halo): each send goes to its peer, each receive
// comes from its peer, all at once (non-blocking), and the call returns when all are done. A
// rank's sends to one peer and that peer's receives from it pair up in list order. Collective
// only among the peers named.
struct Transfer {
  int peer = 0;
  double* data = nullptr;
  size_t count = 0;  // doubles
};
void exchange(const std::vector<Transfer>& sends, const std::vector<Transfer>& receives);

}  // namespace pdlab::comm
