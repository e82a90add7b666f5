#pragma once
// The check that no free point floats (private to pd_core): each path walks
// its own families, by a visitor that the compiler can inline.
#include <sstream>
#include <vector>

#include "obm/errors.hpp"
#include "obm/pd/discretization.hpp"

namespace obm::pd {

// `for_each_neighbour(i, visit)` calls visit(j) for every bond partner j of i.
template <class ForEachNeighbour>
void checkNoFloatingPiece(const PointCloud& p, ForEachNeighbour&& for_each_neighbour) {
  // Free points not reached through bonds from any constrained point form a
  // floating piece with rigid-body modes: K_FF would be singular.
  std::vector<char> reached(p.size(), 0);
  std::vector<size_t> stack;
  for (size_t i = 0; i < p.size(); ++i)
    if (p.region[i] != Region::kFree) {
      reached[i] = 1;
      stack.push_back(i);
    }
  auto visit = [&](size_t j) {
    if (!reached[j]) {
      reached[j] = 1;
      stack.push_back(j);
    }
  };
  while (!stack.empty()) {
    const size_t i = stack.back();
    stack.pop_back();
    for_each_neighbour(i, visit);
  }
  size_t floating = 0;
  Vec3 first = Vec3::Zero();
  for (size_t i = 0; i < p.size(); ++i)
    if (!reached[i] && floating++ == 0) first = p.x[i];
  if (floating > 0) {
    std::ostringstream msg;
    msg << "K_FF would be singular: " << floating
        << " free point(s) are not connected through bonds to any dirichlet or control point "
        << "(rigid-body modes of a floating piece), first at (" << first[0] << ", " << first[1] << ", " << first[2]
        << "); constrain that piece or check pd.bond_filters and pd.holes";
    throw NumericalError(msg.str());
  }
}

}  // namespace obm::pd
