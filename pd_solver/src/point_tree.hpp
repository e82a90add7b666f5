#pragma once
// The kd-tree over PD points (obm/support/point_tree.hpp), shared by the
// family build, the field evaluation and the η_c width. Private to pd_core:
// nanoflann is not part of its interface.
#include <vector>

#include "obm/pd/discretization.hpp"
#include "obm/support/point_tree.hpp"

namespace obm::pd {

using PointsAdaptor = support::PointsAdaptor<std::vector<Vec3>>;
using PointTree = support::PointTree<std::vector<Vec3>>;

}  // namespace obm::pd
