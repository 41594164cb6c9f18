// The connected components of a matrix's graph (physics/clusters.hpp), which the PPE uses to find
// clusters of unknowns that touch no surface particle, against a breadth-first search.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <queue>
#include <random>
#include <vector>

#include "physics/clusters.hpp"

namespace granmps {
namespace {

// A symmetric pattern in CSR (diagonal included) over `rows` rows: chains of random length with
// random extra couplings inside each chain, the chains' rows shuffled among the row numbers so
// that components interleave and straddle the threads' blocks.
struct Pattern {
  std::vector<int> outer, inner;
};
Pattern random_pattern(int rows, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<int> perm(static_cast<std::size_t>(rows));
  for (int r = 0; r < rows; ++r) perm[static_cast<std::size_t>(r)] = r;
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<std::vector<int>> adj(static_cast<std::size_t>(rows));
  const auto couple = [&](int a, int b) {
    adj[static_cast<std::size_t>(a)].push_back(b);
    adj[static_cast<std::size_t>(b)].push_back(a);
  };
  std::uniform_int_distribution<int> length(1, 40);
  for (int at = 0; at < rows;) {
    const int len = std::min(length(rng), rows - at);
    for (int k = 1; k < len; ++k)
      couple(perm[static_cast<std::size_t>(at + k - 1)], perm[static_cast<std::size_t>(at + k)]);
    std::uniform_int_distribution<int> pick(0, len - 1);
    for (int e = 0; e < len / 3; ++e)
      couple(perm[static_cast<std::size_t>(at + pick(rng))],
             perm[static_cast<std::size_t>(at + pick(rng))]);
    at += len;
  }
  Pattern p;
  p.outer.push_back(0);
  for (int r = 0; r < rows; ++r) {
    auto& a = adj[static_cast<std::size_t>(r)];
    a.push_back(r);
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
    p.inner.insert(p.inner.end(), a.begin(), a.end());
    p.outer.push_back(static_cast<int>(p.inner.size()));
  }
  return p;
}

// The lowest row of each row's component, by breadth-first search.
std::vector<int> bfs_labels(const Pattern& p, int rows) {
  std::vector<int> label(static_cast<std::size_t>(rows), -1);
  for (int s = 0; s < rows; ++s) {
    if (label[static_cast<std::size_t>(s)] >= 0) continue;
    std::queue<int> q;
    q.push(s);
    label[static_cast<std::size_t>(s)] = s;
    while (!q.empty()) {
      const int r = q.front();
      q.pop();
      for (int k = p.outer[static_cast<std::size_t>(r)];
           k < p.outer[static_cast<std::size_t>(r) + 1]; ++k) {
        const int c = p.inner[static_cast<std::size_t>(k)];
        if (label[static_cast<std::size_t>(c)] < 0) {
          label[static_cast<std::size_t>(c)] = s;
          q.push(c);
        }
      }
    }
  }
  return label;
}

// Exact agreement on every row, with 1, 2 and 3 threads (the blocks' seams fall in different
// places), and on a pattern with one row and one with no couplings at all.
TEST(Clusters, LabelsEqualBreadthFirstSearch) {
  for (const int rows : {1, 7, 5000}) {
    const Pattern p = random_pattern(rows, 17u + static_cast<unsigned>(rows));
    const std::vector<int> expected = bfs_labels(p, rows);
    const int threads = omp_get_max_threads();
    for (const int t : {1, 2, 3}) {
      omp_set_num_threads(t);
      std::vector<int> label, work;
      label_components(rows, p.outer.data(), p.inner.data(), label, work);
      EXPECT_EQ(label, expected) << rows << " rows, " << t << " threads";
    }
    omp_set_num_threads(threads);
  }
  Pattern diagonal;
  for (int r = 0; r <= 10; ++r) diagonal.outer.push_back(r);
  for (int r = 0; r < 10; ++r) diagonal.inner.push_back(r);
  std::vector<int> label, work;
  label_components(10, diagonal.outer.data(), diagonal.inner.data(), label, work);
  for (int r = 0; r < 10; ++r) EXPECT_EQ(label[static_cast<std::size_t>(r)], r);
}

}  // namespace
}  // namespace granmps
