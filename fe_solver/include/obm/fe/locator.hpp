#pragma once
// Point location in the FE mesh: a k-d tree (nanoflann) on element centroids
// gives candidate elements within the largest element radius; the candidate
// test is the inverse map (barycentric for P1, Newton for Q1).
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Sparse>

#include "obm/fe/mesh.hpp"

namespace obm::fe {

class PointLocator {
 public:
  explicit PointLocator(const Mesh& mesh);
  ~PointLocator();
  // S with S(i, a) = φ_a(x_i) (paper §4, (S_l)_ij = φ_j(x_i)); `coordinates` are
  // interleaved xyz. Points farther outside every element than `tolerance`
  // (in reference coordinates) are a ConfigError listing how many and where.
  // With `keep`, the rows of points whose element e fails keep(e) stay empty:
  // every rank of a distributed run evaluates the points of its own elements,
  // each point in exactly one element, the same one as in a serial run.
  Eigen::SparseMatrix<double> evaluationOperator(const std::vector<double>& coordinates, double tolerance,
                                                 const std::function<bool(size_t)>& keep = {}) const;

 private:
  struct Index;
  const Mesh& mesh_;
  std::unique_ptr<Index> index_;
  double search_radius_ = 0;
};

}  // namespace obm::fe
