// Connected components of the graph of a structurally symmetric CSR matrix (rows coupled by a
// stored entry): the PPE finds its clusters of unknowns that touch no surface particle with it.
#pragma once
#include <vector>

namespace granmps {

// label[r] = the lowest row of r's component, for rows [0, rows). Union-find linking each root to
// the lower one: every thread links the couplings inside its own block of rows, then the couplings
// across blocks are linked in block order, then the labels are read in parallel. The labels are
// the same for every thread count. parent is a work array (kept between calls by the caller).
void label_components(int rows, const int* outer, const int* inner, std::vector<int>& label,
                      std::vector<int>& parent);

// Whether every component of that graph holds a row with marked[r] != 0, by a test that is
// cheap and sufficient but not necessary (false: not shown; label_components then decides). Each
// row is linked to the lowest row it couples to: a forest whose trees lie inside the components,
// found in one pass over the rows. A tree is marked if one of its rows is, or if its root (a row
// with no lower neighbour) couples to a row of a marked tree; if every tree is marked, so is
// every component. On the PPE, whose rows are numbered in cell order, nearly every row has a
// lower neighbour and the bulk is one tree: the test settles nearly every step
// (docs/performance.md). root and open are work arrays.
bool every_tree_marked(int rows, const int* outer, const int* inner,
                       const std::vector<char>& marked, std::vector<int>& root,
                       std::vector<int>& open);

}  // namespace granmps
