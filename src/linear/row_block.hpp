// Which rows of a distributed linear system a process holds (issue #26): the block that hypre's
// IJ interface takes (linear/amg.hpp) and SpdSystem::set_row_block passes on.
#pragma once
#include <mpi.h>

namespace granmps {

// The rows of a distributed system that this process holds: rows [first, first + A.rows()) of
// the global numbering, in which A's column indices are given; comm spans every process that
// holds a block (each calls setup and solve, a block may be empty). One process: the whole
// system, on MPI_COMM_SELF.
struct RowBlock {
  MPI_Comm comm = MPI_COMM_SELF;
  int first = 0;
};

}  // namespace granmps
