#pragma once
// The PD displacement field at arbitrary points (the FE control nodes on Γ_c,
// which lie inside the PD body or on its surface, edges and corners, while PD
// points sit at cell centres h/2 inside). PD points carry no shape functions,
// so the value at q is a moving-least-squares fit with a linear basis around q
// over the PD points near it; it reproduces affine fields exactly.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "obm/pd/discretization.hpp"

namespace obm::pd {

class FieldEvaluator {
 public:
  // Builds a kd-tree over points.x once (the positions are copied: the
  // evaluator does not depend on `points` staying alive). `spacing` is the
  // lattice spacing h (or a typical point distance for mesh points). A cloud
  // point whose segment to the query crosses one of `bond_filters` is not used,
  // so that a prenotch does not mix the two faces of the notch.
  // Throws ConfigError for an empty cloud or a spacing that is not positive.
  FieldEvaluator(const PointCloud& points, double spacing, std::vector<Rectangle> bond_filters = {});
  ~FieldEvaluator();
  FieldEvaluator(FieldEvaluator&&) noexcept;
  FieldEvaluator& operator=(FieldEvaluator&&) noexcept;

  // `u`: 3N values, interleaved x0 y0 z0 x1 ..., at points.x. `queries`: 3M
  // interleaved coordinates. Returns the 3M fitted values.
  // Throws
  //  - ProtocolError: queries.size() not a multiple of 3, or a non-finite
  //    coordinate (the query list comes from a peer), naming the point index;
  //  - ConfigError naming the index and coordinates of the first query point
  //    outside the body: no cloud point closer than reach() = 1.5·spacing, or
  //    too few usable neighbours within maxRadius() = 3·spacing for a linear fit;
  //  - NumericalError if a fitted value is not finite (a non-finite field);
  //  - Error if u.size() != 3N (a caller's bug).
  std::vector<double> evaluate(const Eigen::VectorXd& u, const std::vector<double>& queries) const;

  double reach() const;      // 1.5·spacing
  double maxRadius() const;  // 3·spacing
  size_t pointCount() const;

 private:
  struct Index;
  std::unique_ptr<Index> index_;
};

}  // namespace obm::pd
