#include "obm/fe/locator.hpp"

#include <sstream>

#include "obm/errors.hpp"
#include "obm/fe/element.hpp"
#include "obm/support/point_tree.hpp"

namespace obm::fe {

// The elements' centroids in a kd-tree (obm/support/point_tree.hpp).
struct PointLocator::Index {
  using Centroids = std::vector<std::array<double, 3>>;
  Centroids centroids;
  support::PointsAdaptor<Centroids> adaptor{centroids};
  std::unique_ptr<support::PointTree<Centroids>> tree;
};

PointLocator::PointLocator(const Mesh& mesh) : mesh_(mesh), index_(std::make_unique<Index>()) {
  index_->centroids.resize(mesh.elementCount());
  withElement(mesh.type, [&](auto element) {
    using E = decltype(element);
    for (size_t e = 0; e < mesh.elementCount(); ++e) {
      const Coordinates<E> X = mesh.coordinates<E>(e);
      const Eigen::Vector3d c = X.rowwise().sum() / E::kNodes;
      const double radius = (X.colwise() - c).colwise().norm().maxCoeff();
      search_radius_ = std::max(search_radius_, radius);
      index_->centroids[e] = {c(0), c(1), c(2)};
    }
  });
  // Any element that contains a point has its centroid within its own
  // radius of it, hence within the largest radius (plus a margin for tolerance).
  search_radius_ *= 1.01;
  index_->tree = std::make_unique<support::PointTree<Index::Centroids>>(3, index_->adaptor,
                                                                        nanoflann::KDTreeSingleIndexAdaptorParams(10));
  index_->tree->buildIndex();
}

PointLocator::~PointLocator() = default;

Eigen::SparseMatrix<double> PointLocator::evaluationOperator(const std::vector<double>& coordinates,
                                                             double tolerance,
                                                             const std::function<bool(size_t)>& keep) const {
  const size_t count = coordinates.size() / 3;
  std::vector<Eigen::Triplet<double>> triplets;
  std::vector<size_t> outside;
  std::vector<size_t> nearest;
  std::vector<double> nearest_d2;
  const size_t elements = mesh_.elementCount();
  withElement(mesh_.type, [&](auto element) {
    using E = decltype(element);
    for (size_t i = 0; i < count; ++i) {
      Eigen::Vector3d x(coordinates[3 * i], coordinates[3 * i + 1], coordinates[3 * i + 2]);
      // Nearest centroids first: the element holding the point is almost
      // always among the first few, so few inverse maps (Newton on the
      // quadratic and Q1 maps) are made before the loop stops. The candidates
      // grow fourfold until one holds the point or they reach the largest
      // element's radius: a radius search of that size would gather
      // thousands of small elements of a graded mesh for every point.
      size_t best = SIZE_MAX;
      LocalPoint best_point;
      best_point.outside = 1e300;
      size_t tested = 0;
      for (size_t k = std::min<size_t>(8, elements);; k = std::min(4 * k, elements)) {
        nearest.resize(k);
        nearest_d2.resize(k);
        k = index_->tree->knnSearch(x.data(), k, nearest.data(), nearest_d2.data());
        bool beyond_reach = false;
        for (size_t q = tested; q < k && best_point.outside > 0; ++q) {
          if (nearest_d2[q] > search_radius_ * search_radius_) {
            beyond_reach = true;
            break;
          }
          LocalPoint p = inverseMap<E>(mesh_.coordinates<E>(nearest[q]), x);
          if (p.outside < best_point.outside) {
            best_point = p;
            best = nearest[q];
          }
        }
        tested = k;
        if (best_point.outside <= 0 || beyond_reach || k == elements) break;
      }
      if (best == SIZE_MAX || best_point.outside > tolerance) {
        outside.push_back(i);
        continue;
      }
      if (keep && !keep(best)) continue;
      const typename E::Values N = E::shapeValues(best_point.xi);
      for (int a = 0; a < E::kNodes; ++a)
        if (N(a) != 0.0) triplets.emplace_back(static_cast<int>(i), mesh_.element(best)[a], N(a));
    }
  });
  if (!outside.empty()) {
    std::ostringstream out;
    out << outside.size() << " of " << count
        << " overlap points lie outside the FE mesh (tolerance " << tolerance
        << " in reference coordinates); first:";
    for (size_t j = 0; j < std::min<size_t>(outside.size(), 5); ++j) {
      size_t i = outside[j];
      out << " #" << i << " (" << coordinates[3 * i] << ", " << coordinates[3 * i + 1] << ", "
          << coordinates[3 * i + 2] << ")";
    }
    throw ConfigError(out.str());
  }
  Eigen::SparseMatrix<double> S(static_cast<int>(count), static_cast<int>(mesh_.nodeCount()));
  S.setFromTriplets(triplets.begin(), triplets.end());
  return S;
}

}  // namespace obm::fe
