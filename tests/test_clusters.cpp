// The connected components of a matrix's graph (physics/clusters.hpp), which the PPE uses to find
// clusters of unknowns that touch no surface particle, against a breadth-first search; and the
// quick test that every component holds a marked row, which must never claim it wrongly.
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
// random extra couplings inside each chain (of shortest_chain to 40 rows), the chains' rows
// shuffled among the row numbers so that components interleave and straddle the threads' blocks.
struct Pattern {
  std::vector<int> outer, inner;
};
Pattern random_pattern(int rows, unsigned seed, int shortest_chain = 1) {
  std::mt19937 rng(seed);
  std::vector<int> perm(static_cast<std::size_t>(rows));
  for (int r = 0; r < rows; ++r) perm[static_cast<std::size_t>(r)] = r;
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<std::vector<int>> adj(static_cast<std::size_t>(rows));
  const auto couple = [&](int a, int b) {
    adj[static_cast<std::size_t>(a)].push_back(b);
    adj[static_cast<std::size_t>(b)].push_back(a);
  };
  std::uniform_int_distribution<int> length(shortest_chain, 40);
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

// The quick test is sufficient: whenever it says that every component holds a marked row, the
// breadth-first search agrees. Random patterns (rows shuffled, so that the forest of lowest
// couplings is fragmented; no isolated rows, which no test could mistake) with marks at random
// rows; the mark rates give instances with an
// unmarked component and instances without, and the test must settle some of the latter.
TEST(Clusters, EveryTreeMarkedNeverClaimsAnUnmarkedComponent) {
  int claimed = 0, unmarked_instances = 0;
  std::vector<int> root, open;
  for (unsigned seed = 0; seed < 60; ++seed) {
    const int rows = 3000;
    const Pattern p = random_pattern(rows, 101u + seed, 2);
    const std::vector<int> label = bfs_labels(p, rows);
    std::mt19937 rng(7u + seed);
    std::bernoulli_distribution mark_rate(seed % 3 == 0 ? 0.02 : 0.9);
    std::vector<char> marked(static_cast<std::size_t>(rows));
    std::vector<char> component_marked(static_cast<std::size_t>(rows), 0);
    for (int r = 0; r < rows; ++r) {
      marked[static_cast<std::size_t>(r)] = mark_rate(rng) ? 1 : 0;
      if (marked[static_cast<std::size_t>(r)])
        component_marked[static_cast<std::size_t>(label[static_cast<std::size_t>(r)])] = 1;
    }
    bool all_marked = true;
    for (int r = 0; r < rows; ++r)
      all_marked = all_marked &&
                   component_marked[static_cast<std::size_t>(label[static_cast<std::size_t>(r)])];
    const bool claim = every_tree_marked(rows, p.outer.data(), p.inner.data(), marked, root, open);
    if (claim) {
      EXPECT_TRUE(all_marked) << "seed " << seed;
      ++claimed;
    }
    unmarked_instances += all_marked ? 0 : 1;
  }
  EXPECT_GT(claimed, 0);
  EXPECT_GT(unmarked_instances, 0);
}

// The cases the PPE meets: a 2D grid of 40 x 30 rows numbered in row order with the 9-point
// couplings (one tree, rooted at row 0) holds one mark anywhere: settled. Row 1 coupled to row 2
// only, row 2 to rows 0 and 1: row 1 is a root of its own (no lower neighbour), which couples
// upwards into the tree of row 0: settled by a mark at row 0 alone. Without any mark, or with a
// second component of two rows and no mark, not settled.
TEST(Clusters, EveryTreeMarkedSettlesGridsAndRootsThatCoupleUpwards) {
  const auto grid = [](int nx, int ny) {
    Pattern p;
    p.outer.push_back(0);
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
            if (x + dx >= 0 && x + dx < nx && y + dy >= 0 && y + dy < ny)
              p.inner.push_back((y + dy) * nx + x + dx);
        p.outer.push_back(static_cast<int>(p.inner.size()));
      }
    return p;
  };
  std::vector<int> root, open;
  const Pattern g = grid(40, 30);
  for (const int at : {0, 611, 1199}) {
    std::vector<char> marked(1200, 0);
    marked[static_cast<std::size_t>(at)] = 1;
    EXPECT_TRUE(every_tree_marked(1200, g.outer.data(), g.inner.data(), marked, root, open)) << at;
  }
  EXPECT_FALSE(every_tree_marked(1200, g.outer.data(), g.inner.data(), std::vector<char>(1200, 0),
                                 root, open));

  Pattern upward;  // rows 0-2 as above, then rows 3-4 coupled to each other
  upward.outer = {0, 2, 4, 7, 9, 11};
  upward.inner = {0, 2, 1, 2, 0, 1, 2, 3, 4, 3, 4};
  std::vector<char> marked = {1, 0, 0, 1, 0};
  EXPECT_TRUE(every_tree_marked(5, upward.outer.data(), upward.inner.data(), marked, root, open));
  marked[3] = 0;
  EXPECT_FALSE(every_tree_marked(5, upward.outer.data(), upward.inner.data(), marked, root, open));
}

}  // namespace
}  // namespace granmps
