// The choices of a linear solve that a case file makes: the preconditioner and the precision of
// the stored entries (docs/method.md, Linear solves).
#pragma once

namespace granmps {

// automatic: Jacobi up to amg_threshold unknowns, BoomerAMG above (AMG's iteration count does not
// grow with the number of unknowns, Jacobi's does; the threshold is where `granmps bench` finds
// the two equally fast, docs/performance.md).
enum class Preconditioner { jacobi, ichol, amg, automatic };
inline constexpr int amg_threshold = 40000;
// How the matrices of the linear solves store their entries (linear/csr.hpp).
enum class MatrixPrecision { single, double_ };

}  // namespace granmps
