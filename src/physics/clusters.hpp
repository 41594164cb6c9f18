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

}  // namespace granmps
