// SpdSystem: CSR assembly through set_row_sizes / columns / values and preconditioned CG, on a
// Laplacian-like SPD matrix built from a particle lattice (diag = sum w + alpha, off-diag -w).
#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "core/particles.hpp"
#include "core/vec.hpp"
#include "linear/coarse_space.hpp"
#include "linear/deflation.hpp"
#include "linear/linear_system.hpp"
#include "mps/kernel.hpp"
#include "neighbors/neighbor_list.hpp"
#include "solver/settings.hpp"

namespace granmps {
namespace tests {
namespace {

constexpr double kL0 = 0.01;  // m

// Eigen's CG stops on its recursively updated residual, which drifts from the true b - A x by
// O(eps * cond(A) * iterations) relative to |b|; with cond(A) <~ 2/alpha_rel = 2e3 here and a few
// hundred iterations that is ~1e-10, so a factor 10 over tolerance 1e-8 bounds the true residual
// with a clear margin, while a solver that stopped early or ignored the tolerance would miss it by
// orders of magnitude.
constexpr double kResidualFactor = 10.0;

struct Assembled {
  SpdSystem system;
  Eigen::SparseMatrix<double> reference;  // same matrix from triplets, column major
  std::vector<Vec<2>> position;           // of each row's particle (sorted by the neighbour list)
};

// n x n lattice (optionally jittered), kernel weights at re = 3.1 l0, scaled like the PPE's
// 2d/(lambda n0) factor; alpha = alpha_rel * (lattice diagonal) keeps the Neumann-like matrix
// strictly positive definite (the constant vector has eigenvalue alpha, the largest is about
// twice the diagonal, so cond(A) is about 2 / alpha_rel).
void assemble(Assembled& out, int n, double jitter, double alpha_rel, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  ParticleSet<2> ps;
  for (int ix = 0; ix < n; ++ix)
    for (int iy = 0; iy < n; ++iy)
      ps.add(Vec<2>{{(ix + jitter * unit(rng)) * kL0, (iy + jitter * unit(rng)) * kL0}},
             Kind::fluid);
  const KernelRadius kr = lattice_reference(2, 3.1, kL0);
  Box<2> box;
  box.lo = Vec<2>{{-kL0, -kL0}};
  box.hi = Vec<2>{{(n + 1) * kL0, (n + 1) * kL0}};
  NeighborList<2> list;
  list.build(ps, box, kr.re);
  const double scale = 2.0 * 2 / (kr.lambda * kr.n0);  // 1/m^2, as in <lap p>
  const double alpha = alpha_rel * scale * kr.n0;
  const auto& x = ps.position();
  const int rows = static_cast<int>(ps.size());
  out.position.assign(x.begin(), x.end());

  std::vector<int> sizes(static_cast<std::size_t>(rows));
  for (int i = 0; i < rows; ++i)
    sizes[static_cast<std::size_t>(i)] =
        1 + static_cast<int>(list.count(static_cast<std::size_t>(i)));
  out.system.set_row_sizes(sizes);
  ASSERT_EQ(out.system.rows(), rows);

  std::vector<Eigen::Triplet<double>> triplets;
  for (int i = 0; i < rows; ++i) {
    const auto si = static_cast<std::size_t>(i);
    int* cols = out.system.columns(i);
    const RowValues vals = out.system.values(i);
    // Neighbours are ascending (NeighborList guarantees it); the diagonal goes in its place.
    std::vector<std::pair<int, double>> entries;
    double diag = alpha;
    for (const std::int32_t* it = list.begin(si); it != list.end(si); ++it) {
      const double w = kernel_weight(norm(x[static_cast<std::size_t>(*it)] - x[si]), kr.re) * scale;
      entries.emplace_back(*it, -w);
      diag += w;
    }
    entries.emplace_back(i, diag);
    std::sort(entries.begin(), entries.end());
    for (std::size_t k = 0; k < entries.size(); ++k) {
      cols[k] = entries[k].first;
      vals.set(k, entries[k].second);
      // the reference holds the stored (single-precision) values: the system that is solved
      triplets.emplace_back(i, entries[k].first,
                            static_cast<double>(static_cast<float>(entries[k].second)));
    }
  }
  out.reference.resize(rows, rows);
  out.reference.setFromTriplets(triplets.begin(), triplets.end());
}

double true_residual(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& b,
                     const Eigen::VectorXd& x) {
  return (b - A * x).norm() / b.norm();
}

Eigen::VectorXd random_rhs(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) b[i] = g(rng);
  return b;
}

class Ppe : public ::testing::TestWithParam<double> {};  // parameter: jitter in l0

TEST_P(Ppe, AssemblyMatchesTripletsAndIsSymmetric) {
  Assembled a;
  assemble(a, 40, GetParam(), 1e-3, 11u);
  const Eigen::SparseMatrix<double> A = a.system.matrix_in_double();  // column-major copy
  EXPECT_EQ(A.nonZeros(), a.reference.nonZeros());
  // Same doubles stored through two paths: exactly equal.
  EXPECT_EQ((A - a.reference).norm(), 0.0);
  // The pair weight w(|x_j - x_i|) is symmetric bit for bit (|a - b| == |b - a| in IEEE).
  EXPECT_EQ((A - Eigen::SparseMatrix<double>(A.transpose())).norm(), 0.0);
}

const char* name_of(Preconditioner pc) {
  return pc == Preconditioner::jacobi ? "jacobi" : pc == Preconditioner::ichol ? "ichol" : "amg";
}

constexpr Preconditioner kAllPreconditioners[] = {Preconditioner::jacobi, Preconditioner::ichol,
                                                  Preconditioner::amg};

TEST_P(Ppe, EveryPreconditionerReachesTheTolerance) {
  Assembled a;
  assemble(a, 40, GetParam(), 1e-3, 12u);
  const Eigen::SparseMatrix<double>& A = a.reference;
  const Eigen::VectorXd b = random_rhs(a.system.rows(), 3u);

  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  ASSERT_EQ(ldlt.info(), Eigen::Success);
  const Eigen::VectorXd exact = ldlt.solve(b);
  // Direct solve of an SPD system: residual at round-off (eps * cond(A) ~ 1e-12).
  ASSERT_LT(true_residual(A, b, exact), 1e-10);

  int its[3] = {0, 0, 0};
  for (Preconditioner pc : kAllPreconditioners) {
    SCOPED_TRACE(name_of(pc));
    for (double tol : {1e-4, 1e-6, 1e-8, 1e-10}) {
      SCOPED_TRACE(::testing::Message() << "tolerance " << tol);
      Eigen::VectorXd x = Eigen::VectorXd::Zero(b.size());
      const SolveStats st = a.system.solve(b, x, tol, 5000, pc);
      EXPECT_TRUE(st.converged);
      EXPECT_LE(st.residual, tol);
      EXPECT_GT(st.iterations, 1);  // a cold start on this system is not trivially solved
      EXPECT_LE(true_residual(A, b, x), kResidualFactor * tol);
      if (tol == 1e-8) its[static_cast<int>(pc)] = st.iterations;
    }
  }
  // The incomplete Cholesky factor and a multigrid cycle are much better approximations of A
  // than its diagonal; if they needed as many iterations, they would not be applied (or be
  // applied wrongly).
  std::printf("  iterations to 1e-8: jacobi %d, ichol %d, amg %d\n", its[0], its[1], its[2]);
  EXPECT_LT(its[1], its[0]);
  EXPECT_LT(its[2], its[0]);
}

TEST_P(Ppe, WarmStartFromExactSolutionConvergesImmediately) {
  Assembled a;
  assemble(a, 40, GetParam(), 1e-3, 13u);
  const Eigen::VectorXd b = random_rhs(a.system.rows(), 4u);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(a.reference);
  const Eigen::VectorXd exact = ldlt.solve(b);
  for (Preconditioner pc : kAllPreconditioners) {
    SCOPED_TRACE(name_of(pc));
    Eigen::VectorXd x = exact;
    const SolveStats st = a.system.solve(b, x, 1e-8, 5000, pc);
    EXPECT_TRUE(st.converged);
    EXPECT_LE(st.iterations, 1);
    EXPECT_LE(st.residual, 1e-8);
    // The start already satisfies the tolerance, so x barely moves (round-off of the direct
    // solve, ~1e-12 relative, is all that may change).
    EXPECT_LT((x - exact).norm(), 1e-9 * exact.norm());
  }
}

TEST_P(Ppe, PreparedSolvesSeveralRightHandSides) {
  Assembled a;
  assemble(a, 30, GetParam(), 1e-3, 14u);
  for (Preconditioner pc : kAllPreconditioners) {
    SCOPED_TRACE(name_of(pc));
    a.system.prepare(pc);
    for (unsigned seed : {5u, 6u, 7u}) {
      const Eigen::VectorXd b = random_rhs(a.system.rows(), seed);
      Eigen::VectorXd x = Eigen::VectorXd::Zero(b.size());
      const SolveStats st = a.system.solve_prepared(b, x, 1e-8, 5000);
      EXPECT_TRUE(st.converged);
      EXPECT_LE(true_residual(a.reference, b, x), kResidualFactor * 1e-8);  // see kResidualFactor
    }
  }
}

// The viscous prediction solves its D velocity components in one interleaved CG. Each column
// keeps its own coefficients and sums in the same order as a solve of that column alone, so the
// answers must agree bit for bit, with each of granmps' own preconditioners (AMG takes the
// columns one at a time anyway).
TEST_P(Ppe, InterleavedSolvesEqualOneColumnAtATime) {
  Assembled a;
  assemble(a, 30, GetParam(), 1e-3, 17u);
  const auto n = static_cast<std::size_t>(a.system.rows());
  constexpr int K = 3;
  std::vector<double> b(n * K), x(n * K, 0.0);
  for (int c = 0; c < K; ++c) {
    const Eigen::VectorXd bc = random_rhs(a.system.rows(), 20u + static_cast<unsigned>(c));
    for (std::size_t i = 0; i < n; ++i) b[i * K + c] = bc[static_cast<Eigen::Index>(i)];
  }
  for (Preconditioner pc : {Preconditioner::jacobi, Preconditioner::ichol}) {
    SCOPED_TRACE(name_of(pc));
    a.system.prepare(pc);
    std::fill(x.begin(), x.end(), 0.0);
    const auto st = a.system.solve_prepared_interleaved<K>(b, x, 1e-8, 5000);
    for (int c = 0; c < K; ++c) {
      Eigen::VectorXd bc(static_cast<Eigen::Index>(n)), xc = Eigen::VectorXd::Zero(bc.size());
      for (std::size_t i = 0; i < n; ++i) bc[static_cast<Eigen::Index>(i)] = b[i * K + c];
      const SolveStats one = a.system.solve_prepared(bc, xc, 1e-8, 5000);
      EXPECT_TRUE(st[c].converged);
      EXPECT_EQ(st[c].iterations, one.iterations);
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(x[i * K + c], xc[static_cast<Eigen::Index>(i)]);
      EXPECT_LE(true_residual(a.reference, bc, xc), kResidualFactor * 1e-8);
    }
  }
}

TEST_P(Ppe, ZeroRightHandSideGivesZero) {
  Assembled a;
  assemble(a, 20, GetParam(), 1e-3, 15u);
  const Eigen::VectorXd b = Eigen::VectorXd::Zero(a.system.rows());
  Eigen::VectorXd x = Eigen::VectorXd::Constant(b.size(), 3.0);
  const SolveStats st = a.system.solve(b, x, 1e-8, 100, Preconditioner::ichol);
  EXPECT_TRUE(st.converged);
  EXPECT_EQ(st.iterations, 0);
  EXPECT_EQ(x.norm(), 0.0);
}

TEST_P(Ppe, IterationCapIsReported) {
  Assembled a;
  assemble(a, 40, GetParam(), 1e-6, 16u);  // smaller alpha: harder system
  const Eigen::VectorXd b = random_rhs(a.system.rows(), 8u);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(b.size());
  const SolveStats st = a.system.solve(b, x, 1e-12, 3, Preconditioner::jacobi);
  EXPECT_FALSE(st.converged);
  EXPECT_EQ(st.iterations, 3);
  EXPECT_GT(st.residual, 1e-12);
}

// Groups of the rows of assemble() by square cells of `cell` spacings (from half a spacing
// below the lattice, which the jitter does not cross): the coarse space of a deflated solve.
struct Groups {
  std::vector<int> of_row;
  int count = 0;
};
Groups lattice_groups(const Assembled& a, int n, int cell) {
  const int per_side = (n + cell - 1) / cell;
  Groups g;
  for (const Vec<2>& x : a.position) {
    const int cx = static_cast<int>(std::floor((x[0] / kL0 + 0.5) / cell));
    const int cy = static_cast<int>(std::floor((x[1] / kL0 + 0.5) / cell));
    g.of_row.push_back(cx * per_side + cy);
  }
  g.count = per_side * per_side;
  return g;
}

// Deflated CG (SpdSystem::set_coarse_groups) on a nearly singular Neumann-like matrix (alpha_rel
// 1e-4: cond(A) ~ 2e4), whose smooth modes are what a local preconditioner removes slowest. The
// deflated solves must meet the same tolerances on the true residual (kResidualFactor), and
// remove the smooth modes: at 6 spacings a cell, 100 groups on the 60 x 60 lattice, the
// effective condition number drops from ~(60/1)^2 to ~(6/1)^2 times a constant, so half the
// iterations is a loose bound (docs/performance.md has the counts measured). The
// coarse space applies to the next prepare() only: the solve after it is the plain one again.
TEST_P(Ppe, DeflationReachesTheToleranceInFewerIterations) {
  Assembled a;
  constexpr int n = 60;
  assemble(a, n, GetParam(), 1e-4, 18u);
  const Eigen::VectorXd b = random_rhs(a.system.rows(), 9u);
  const Groups groups = lattice_groups(a, n, 6);
  for (Preconditioner pc : {Preconditioner::jacobi, Preconditioner::ichol}) {
    SCOPED_TRACE(name_of(pc));
    for (double tol : {1e-4, 1e-6, 1e-8}) {
      SCOPED_TRACE(::testing::Message() << "tolerance " << tol);
      Eigen::VectorXd plain = Eigen::VectorXd::Zero(b.size());
      const SolveStats st_plain = a.system.solve(b, plain, tol, 20000, pc);
      a.system.coarse_group_of_row() = groups.of_row;
      a.system.set_coarse_groups(groups.count, 2);
      Eigen::VectorXd x = Eigen::VectorXd::Zero(b.size());
      const SolveStats st = a.system.solve(b, x, tol, 20000, pc);
      EXPECT_TRUE(st.converged);
      EXPECT_LE(st.residual, tol);
      EXPECT_LE(true_residual(a.reference, b, x), kResidualFactor * tol);
      EXPECT_LT(2 * st.iterations, st_plain.iterations);
      if (tol == 1e-8)
        std::printf("  iterations to 1e-8: %s %d, deflated %d\n", name_of(pc), st_plain.iterations,
                    st.iterations);
      Eigen::VectorXd again = Eigen::VectorXd::Zero(b.size());
      EXPECT_EQ(a.system.solve(b, again, tol, 20000, pc).iterations, st_plain.iterations);
    }
  }
}

// The coarse factor's ordering is kept while the coarse matrix keeps its pattern and redone when
// it changes (Deflation::build): coarse cells of 6, 10, then 6 spacings again (100, 36, 100
// groups) on one system must each meet the tolerance on the true residual, and the repeated 6
// give the first solve's iterate bit for bit (same pattern, same ordering, same factor).
TEST_P(Ppe, DeflationFollowsAChangeOfCoarseCells) {
  Assembled a;
  constexpr int n = 60;
  assemble(a, n, GetParam(), 1e-4, 18u);
  const Eigen::VectorXd b = random_rhs(a.system.rows(), 9u);
  constexpr double tol = 1e-8;
  std::vector<Eigen::VectorXd> solutions;
  for (int cell : {6, 10, 6}) {
    SCOPED_TRACE(::testing::Message() << "cells of " << cell << " spacings");
    const Groups groups = lattice_groups(a, n, cell);
    a.system.coarse_group_of_row() = groups.of_row;
    a.system.set_coarse_groups(groups.count, 2);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(b.size());
    const SolveStats st = a.system.solve(b, x, tol, 20000, Preconditioner::jacobi);
    EXPECT_TRUE(st.converged);
    EXPECT_LE(true_residual(a.reference, b, x), kResidualFactor * tol);
    solutions.push_back(x);
  }
  EXPECT_TRUE(solutions[2] == solutions[0]);
  EXPECT_FALSE(solutions[1] == solutions[0]);  // the 36 groups did change the iterates
}

// The viscous prediction's interleaved columns, deflated: each column as a deflated solve of its
// own, to the same tolerance.
TEST_P(Ppe, DeflatedInterleavedColumnsMeetTheTolerance) {
  Assembled a;
  constexpr int n = 40;
  assemble(a, n, GetParam(), 1e-4, 19u);
  const auto rows = static_cast<std::size_t>(a.system.rows());
  constexpr int K = 2;
  std::vector<double> b(rows * K), x(rows * K, 0.0);
  std::array<Eigen::VectorXd, K> bc;
  for (int c = 0; c < K; ++c) {
    bc[c] = random_rhs(a.system.rows(), 30u + static_cast<unsigned>(c));
    for (std::size_t i = 0; i < rows; ++i) b[i * K + c] = bc[c][static_cast<Eigen::Index>(i)];
  }
  const Groups groups = lattice_groups(a, n, 5);
  a.system.coarse_group_of_row() = groups.of_row;
  a.system.set_coarse_groups(groups.count, 2);
  a.system.prepare(Preconditioner::jacobi);
  const auto st = a.system.solve_prepared_interleaved<K>(b, x, 1e-8, 5000);
  for (int c = 0; c < K; ++c) {
    Eigen::VectorXd xc(static_cast<Eigen::Index>(rows));
    for (std::size_t i = 0; i < rows; ++i) xc[static_cast<Eigen::Index>(i)] = x[i * K + c];
    EXPECT_TRUE(st[c].converged);
    EXPECT_LE(true_residual(a.reference, bc[c], xc), kResidualFactor * 1e-8);
  }
}

// Cells narrower than the coupling radius would couple a row to more than the adjacent cells:
// refused with an error rather than a wrong coarse matrix (when the solve builds the coarse
// space, i.e. when its start does not already meet the tolerance).
TEST_P(Ppe, DeflationRefusesCellsNarrowerThanTheCoupling) {
  Assembled a;
  constexpr int n = 20;
  assemble(a, n, GetParam(), 1e-3, 20u);
  const Groups groups = lattice_groups(a, n, 1);
  a.system.coarse_group_of_row() = groups.of_row;
  a.system.set_coarse_groups(groups.count, 2);
  a.system.prepare(Preconditioner::jacobi);
  const Eigen::VectorXd b = random_rhs(a.system.rows(), 10u);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(b.size());
  EXPECT_THROW(a.system.solve_prepared(b, x, 1e-8, 100), std::logic_error);
}

// A start that already meets the tolerance is returned as it is, deflated or not, whenever the
// coarse space is built: no coarse correction moves it (the viscous prediction of water starts
// converged step after step).
TEST_P(Ppe, DeflatedSolveFromAConvergedStartLeavesItAlone) {
  Assembled a;
  constexpr int n = 30;
  assemble(a, n, GetParam(), 1e-3, 21u);
  const Eigen::VectorXd b = random_rhs(a.system.rows(), 11u);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(a.reference);
  const Eigen::VectorXd exact = ldlt.solve(b);
  const Groups groups = lattice_groups(a, n, 5);
  for (auto build : {SpdSystem::CoarseBuild::when_needed, SpdSystem::CoarseBuild::beside_check}) {
    a.system.coarse_group_of_row() = groups.of_row;
    a.system.set_coarse_groups(groups.count, 2, build);
    Eigen::VectorXd x = exact;
    const SolveStats st = a.system.solve(b, x, 1e-8, 100, Preconditioner::jacobi);
    EXPECT_EQ(st.iterations, 0);
    EXPECT_TRUE(st.converged);
    EXPECT_EQ((x - exact).norm(), 0.0);
  }
}

// The coarse space built beside the start's residual (CoarseBuild::beside_check: one thread
// factorises while the others compute the residual) is the same coarse space, and the residual
// the same row by row: the solve must give the iterate of the one built when needed bit for bit,
// with the same iterations, for one column and for interleaved ones, with either preconditioner.
TEST_P(Ppe, DeflationBuiltBesideTheCheckGivesTheSameIterates) {
  Assembled a;
  constexpr int n = 40;
  assemble(a, n, GetParam(), 1e-4, 22u);
  const auto rows = static_cast<std::size_t>(a.system.rows());
  const Groups groups = lattice_groups(a, n, 5);
  constexpr int K = 2;
  std::vector<double> b2(rows * K);
  for (std::size_t i = 0; i < b2.size(); ++i) b2[i] = std::sin(0.37 * static_cast<double>(i));
  const Eigen::VectorXd b = random_rhs(a.system.rows(), 12u);
  for (Preconditioner pc : {Preconditioner::jacobi, Preconditioner::ichol}) {
    SCOPED_TRACE(name_of(pc));
    std::vector<Eigen::VectorXd> x1;
    std::vector<std::vector<double>> x2;
    std::vector<int> iterations;
    for (auto build : {SpdSystem::CoarseBuild::when_needed, SpdSystem::CoarseBuild::beside_check}) {
      a.system.coarse_group_of_row() = groups.of_row;
      a.system.set_coarse_groups(groups.count, 2, build);
      x1.push_back(Eigen::VectorXd::Zero(b.size()));
      const SolveStats st = a.system.solve(b, x1.back(), 1e-8, 5000, pc);
      EXPECT_TRUE(st.converged);
      EXPECT_LE(true_residual(a.reference, b, x1.back()), kResidualFactor * 1e-8);
      a.system.coarse_group_of_row() = groups.of_row;
      a.system.set_coarse_groups(groups.count, 2, build);
      a.system.prepare(pc);
      x2.emplace_back(rows * K, 0.0);
      const auto st2 = a.system.solve_prepared_interleaved<K>(b2, x2.back(), 1e-8, 5000);
      iterations.insert(iterations.end(), {st.iterations, st2[0].iterations, st2[1].iterations});
    }
    EXPECT_TRUE(x1[1] == x1[0]);
    EXPECT_TRUE(x2[1] == x2[0]);
    EXPECT_EQ(std::vector<int>(iterations.begin() + 3, iterations.end()),
              std::vector<int>(iterations.begin(), iterations.begin() + 3));
    EXPECT_GT(iterations[0], 0);
  }
}

// The life cycle of a deflated solve (linear/deflation.hpp): off hands the CG no coarse space
// and no residual; pending computes the start's residual b - A x into the CG's r (the first
// entries of work) and builds the coarse space only where the start must iterate; built hands
// the coarse space on at once.
TEST_P(Ppe, PreparedDeflationGoesFromPendingToBuiltWhenTheSolveMustIterate) {
  Assembled a;
  constexpr int n = 20;
  assemble(a, n, GetParam(), 1e-3, 21u);
  const Groups groups = lattice_groups(a, n, 5);
  const CsrMatrix<double> A = a.system.matrix_in_double();
  const int rows = static_cast<int>(A.rows());
  std::vector<double> work;
  const Eigen::VectorXd x0 = random_rhs(rows, 13u);
  const Eigen::VectorXd b0 = A * x0;  // x0 meets any tolerance above round-off

  PreparedDeflation off;
  EXPECT_EQ(off.state(), PreparedDeflation::State::off);
  CgStart start = off.start<1>(A, b0.data(), x0.data(), 1e-8, work);
  EXPECT_EQ(start.coarse, nullptr);
  EXPECT_FALSE(start.residual_given);

  CoarseSpace space;
  space.group = groups.of_row;
  PreparedDeflation d = space.prepare(CoarseRequest{groups.count, 9, CoarseBuild::when_needed});
  EXPECT_EQ(d.state(), PreparedDeflation::State::pending);
  start = d.start<1>(A, b0.data(), x0.data(), 1e-8, work);  // converged: nothing to build
  EXPECT_EQ(start.coarse, nullptr);
  EXPECT_TRUE(start.residual_given);
  EXPECT_EQ(d.state(), PreparedDeflation::State::pending);

  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(rows);
  start = d.start<1>(A, b0.data(), zero.data(), 1e-8, work);  // must iterate: built
  EXPECT_EQ(start.coarse, &space);
  EXPECT_TRUE(start.residual_given);
  EXPECT_EQ(d.state(), PreparedDeflation::State::built);
  ASSERT_GE(work.size(), static_cast<std::size_t>(rows));
  for (int i = 0; i < rows; ++i) ASSERT_EQ(work[static_cast<std::size_t>(i)], b0[i]);  // b - A 0

  start = d.start<1>(A, b0.data(), zero.data(), 1e-8, work);
  EXPECT_EQ(start.coarse, &space);
  EXPECT_FALSE(start.residual_given);
}

INSTANTIATE_TEST_SUITE_P(LatticeAndJittered, Ppe, ::testing::Values(0.0, 0.2));

}  // namespace
}  // namespace tests
}  // namespace granmps
