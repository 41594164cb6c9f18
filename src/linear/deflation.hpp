// The life cycle of a deflated solve (Saad, Yeung, Erhel & Guyomarc'h 2000, SIAM J. Sci. Comput.
// 21; docs/method.md, Linear solves). The CG of our own (Jacobi or IC) keeps its search
// directions A-orthogonal to a coarse space of piecewise-constant vectors, one per group of rows
// (the cells of a grid, at least as wide as the coupling radius), and solves the coarse system
// Z^T A Z exactly each iteration: the smooth error modes, which a local preconditioner removes
// slowest, are then removed at once.
//
//   SpdSystem::set_coarse_groups    a CoarseRequest, for the next prepare() only
//   SpdSystem::prepare              CoarseSpace::prepare takes the request up for the matrix as
//                                   it is then: a PreparedDeflation, pending (or off: no request,
//                                   or hypre's AMG, which has coarse levels of its own)
//   each solve                      PreparedDeflation::start: pending, it checks the start's
//                                   residual and builds the coarse space if the solve must
//                                   iterate (then built, for the later solves of this matrix)
#pragma once
#include <vector>

#include "linear/cg.hpp"
#include "linear/csr.hpp"

namespace granmps {

// When the coarse space is built: after the start's residual shows that the solve must iterate
// (when_needed: a start that meets the tolerance then costs one product), or beside that check
// (beside_check: the coarse matrix assembled first, then factorised by one thread while the
// others compute the residual), for solves that seldom start converged.
enum class CoarseBuild { when_needed, beside_check };

// Groups set for the next prepare(): `groups` of them (CoarseSpace::group holds each row's), in
// a grid of `slots` = 3^D adjacent cells a group couples to at most.
struct CoarseRequest {
  int groups = 0;
  int slots = 27;
  CoarseBuild build = CoarseBuild::when_needed;
};

// The deflation of the solves of one prepared matrix.
class PreparedDeflation {
 public:
  enum class State {
    off,      // the solves are not deflated
    pending,  // deflated; the coarse space is built by the first solve that must iterate
    built,    // A Z and the factor of Z^T A Z are built for this matrix
  };
  PreparedDeflation() = default;
  PreparedDeflation(CoarseSpace& space, CoarseBuild build)
      : space_(&space), build_(build), state_(State::pending) {}
  State state() const { return state_; }

  // The start of a solve of K interleaved columns from x. Pending, it computes the residual
  // b - A x into work (r, the first K n entries: cg.hpp) and, unless every column already meets
  // the tolerance, builds the coarse space (then built). Off: no coarse space, no residual.
  template <int K, typename T>
  CgStart start(const CsrMatrix<T>& A, const double* b, const double* x, double tolerance,
                std::vector<double>& work);

 private:
  CoarseSpace* space_ = nullptr;
  CoarseBuild build_ = CoarseBuild::when_needed;
  State state_ = State::off;
};

}  // namespace granmps
