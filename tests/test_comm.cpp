// The communication interface without mpirun (comm.hpp): the rule that forms a study's groups
// of ranks (docs/scaling.md, "Studies across ranks"), and the calls of a plain process, which
// see one rank in every scope. tests/mpi/study.py runs the groups under mpirun.
#include <doctest/doctest.h>

#include <string>
#include <vector>

#include "pdlab/comm.hpp"

namespace comm = pdlab::comm;

TEST_CASE("comm: group_of forms consecutive groups whose sizes differ by at most one, the first N mod G larger") {
  for (int ranks = 1; ranks <= 40; ++ranks)
    for (int groups = 1; groups <= ranks; ++groups) {
      CAPTURE(ranks);
      CAPTURE(groups);
      std::vector<int> size(static_cast<size_t>(groups), 0);
      int last = 0;
      for (int r = 0; r < ranks; ++r) {
        const int g = comm::group_of(r, ranks, groups);
        REQUIRE(g >= 0);
        REQUIRE(g < groups);
        REQUIRE((g == last || g == last + 1));  // consecutive ranks, groups in order, none empty
        last = g;
        ++size[static_cast<size_t>(g)];
      }
      CHECK(last == groups - 1);
      for (int g = 0; g < groups; ++g) CHECK(size[static_cast<size_t>(g)] == ranks / groups + (g < ranks % groups ? 1 : 0));
    }
}

TEST_CASE("comm: a plain process is one rank in every scope, and the collectives return their arguments") {
  REQUIRE(!comm::launched());
  CHECK(comm::split_groups(3) == 0);
  for (comm::Scope s : {comm::Scope::group, comm::Scope::alone, comm::Scope::world}) {
    comm::use(s);
    CHECK(comm::size() == 1);
    CHECK(comm::rank() == 0);
    comm::idle_barrier();
    CHECK(comm::gather_to_root(std::string("abc")) == std::vector<std::string>{"abc"});
    CHECK(comm::sum(2.5) == 2.5);
  }
}
