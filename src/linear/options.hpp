// The choices of a linear solve that a case file makes: the preconditioner and the precision of
// the stored entries (docs/method.md, Linear solves).
#pragma once
#include <array>
#include <utility>

namespace granmps {

// automatic: Jacobi up to amg_threshold unknowns, BoomerAMG above (AMG's iteration count does not
// grow with the number of unknowns, Jacobi's does; the threshold is where `granmps bench` finds
// the two equally fast, docs/performance.md).
enum class Preconditioner { jacobi, ichol, amg, automatic };
inline constexpr int amg_threshold = 40000;
// The preconditioners by the names a case file gives them: the one registry that the
// numerics.preconditioner keys offer. A new preconditioner adds its enumerator above, its
// line here, and its code in linear/ (reached from SpdSystem::prepare).
inline constexpr std::array<std::pair<const char*, Preconditioner>, 4> preconditioner_names{{
    {"auto", Preconditioner::automatic},
    {"jacobi", Preconditioner::jacobi},
    {"ichol", Preconditioner::ichol},
    {"amg", Preconditioner::amg},
}};
// How the matrices of the linear solves store their entries (linear/csr.hpp).
enum class MatrixPrecision { single, double_ };

}  // namespace granmps
