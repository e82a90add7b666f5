#pragma once
// A nanoflann kd-tree over PD points, shared by the family build and the
// field evaluation. Private to pd_core: nanoflann is not part of its interface.
#include <nanoflann.hpp>

#include <vector>

#include "obm/pd/discretization.hpp"

namespace obm::pd {

struct PointsAdaptor {
  const std::vector<Vec3>& x;
  size_t kdtree_get_point_count() const { return x.size(); }
  double kdtree_get_pt(size_t i, size_t k) const { return x[i][k]; }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox&) const {
    return false;
  }
};

using PointTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor>,
                                                      PointsAdaptor, 3, size_t>;

}  // namespace obm::pd
