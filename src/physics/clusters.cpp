#include "physics/clusters.hpp"

#include <omp.h>

#include <algorithm>
#include <utility>

namespace granmps {

namespace {

int find_root(std::vector<int>& parent, int r) {
  while (parent[static_cast<std::size_t>(r)] != r) {  // path halving
    const int up = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(r)])];
    parent[static_cast<std::size_t>(r)] = up;
    r = up;
  }
  return r;
}

void unite(std::vector<int>& parent, int a, int b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a == b) return;
  if (a > b) std::swap(a, b);
  parent[static_cast<std::size_t>(b)] = a;  // the lower row stays the root
}

}  // namespace

void label_components(int rows, const int* outer, const int* inner, std::vector<int>& label,
                      std::vector<int>& parent) {
  const auto n = static_cast<std::size_t>(rows);
  parent.resize(n);
  label.resize(n);
  const int max_threads = omp_get_max_threads();
  // Each thread's couplings to rows beyond its block, linked after the blocks are done.
  std::vector<std::vector<std::pair<int, int>>> across(static_cast<std::size_t>(max_threads));
#pragma omp parallel
  {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
    const int lo = static_cast<int>(static_cast<long>(rows) * t / nt);
    const int hi = static_cast<int>(static_cast<long>(rows) * (t + 1) / nt);
    auto& mine = across[static_cast<std::size_t>(t)];
    for (int r = lo; r < hi; ++r) parent[static_cast<std::size_t>(r)] = r;
    // Inside the block both ends and all their roots lie in the block: no other thread writes
    // there. A coupling is seen from both of its rows; the higher one links it.
    for (int r = lo; r < hi; ++r)
      for (int k = outer[r]; k < outer[r + 1]; ++k) {
        const int c = inner[k];
        if (c >= r) continue;
        if (c >= lo)
          unite(parent, r, c);
        else
          mine.emplace_back(r, c);
      }
  }
  for (const auto& pairs : across)
    for (const auto& [r, c] : pairs) unite(parent, r, c);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < rows; ++r) {  // read only: every link is made
    int root = r;
    while (parent[static_cast<std::size_t>(root)] != root)
      root = parent[static_cast<std::size_t>(root)];
    label[static_cast<std::size_t>(r)] = root;
  }
}

bool every_tree_marked(int rows, const int* outer, const int* inner,
                       const std::vector<char>& marked, std::vector<int>& root,
                       std::vector<int>& open) {
  // root[r]: the root of r's tree for a row that links down; for a root, -1 while its tree holds
  // no marked row, -2 once it does. Rows link to lower rows, so one pass in ascending order
  // finds each row's parent settled.
  constexpr int unmarked = -1, has_mark = -2;
  root.resize(static_cast<std::size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    const int lowest = outer[r] < outer[r + 1] ? inner[outer[r]] : r;
    const bool mark = marked[static_cast<std::size_t>(r)] != 0;
    if (lowest < r) {
      const int above = root[static_cast<std::size_t>(lowest)];
      const int top = above >= 0 ? above : lowest;
      root[static_cast<std::size_t>(r)] = top;
      if (mark) root[static_cast<std::size_t>(top)] = has_mark;
    } else {
      root[static_cast<std::size_t>(r)] = mark ? has_mark : unmarked;
    }
  }
  // A root links to no lower row, but it may couple to a higher row of another tree: a tree
  // whose root couples to a row of a marked tree lies in that tree's component, so it is marked
  // too (in rounds, as a mark can pass along several such couplings).
  const auto tree_of = [&](int r) {
    const int above = root[static_cast<std::size_t>(r)];
    return above >= 0 ? above : r;
  };
  open.clear();
  for (int r = 0; r < rows; ++r)
    if (root[static_cast<std::size_t>(r)] == unmarked) open.push_back(r);
  for (bool changed = true; changed && !open.empty();) {
    changed = false;
    std::erase_if(open, [&](int r) {
      for (int k = outer[r]; k < outer[r + 1]; ++k)
        if (root[static_cast<std::size_t>(tree_of(inner[k]))] == has_mark) {
          root[static_cast<std::size_t>(r)] = has_mark;
          changed = true;
          return true;
        }
      return false;
    });
  }
  return open.empty();
}

}  // namespace granmps
