#pragma once
// A nanoflann kd-tree over 3-D points held elsewhere (a container whose
// elements index as p[k], k = 0, 1, 2): the adaptor nanoflann asks for,
// written once for both solvers (PD families and field evaluation, the FE
// point locator's element centroids).
#include <nanoflann.hpp>

#include <cstddef>

namespace obm::support {

template <class Points>
struct PointsAdaptor {
  const Points& points;
  size_t kdtree_get_point_count() const { return points.size(); }
  double kdtree_get_pt(size_t i, size_t k) const { return points[i][k]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;  // nanoflann computes the bounding box itself
  }
};

template <class Points>
using PointTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor<Points>>,
                                                      PointsAdaptor<Points>, 3, size_t>;

}  // namespace obm::support
