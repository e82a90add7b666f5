#include "obm/pd/position_aware.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "obm/errors.hpp"

namespace obm::pd {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// ξ·H_k ξ for the six unit strains H_k: e_x⊗e_x, e_y⊗e_y, e_z⊗e_z and the
// three symmetric shears e_a⊗e_b + e_b⊗e_a.
Vec6 strainProducts(const Vec3& xi) {
  Vec6 e;
  e << xi.x() * xi.x(), xi.y() * xi.y(), xi.z() * xi.z(), 2 * xi.x() * xi.y(), 2 * xi.x() * xi.z(),
      2 * xi.y() * xi.z();
  return e;
}

// θ and |dev H|² of the six unit strains: the local model's values.
const Vec6& unitStrainTraces() {
  static const Vec6 t = (Vec6() << 1, 1, 1, 0, 0, 0).finished();
  return t;
}
const Vec6& unitStrainDeviatorNorms() {
  static const Vec6 d = (Vec6() << 2.0 / 3, 2.0 / 3, 2.0 / 3, 2, 2, 2).finished();
  return d;
}

// Squares of the deviatoric extensions e − θ|ξ|/3 the six unit strains give
// bond ξ, with θ = tr H_k (what the corrected dilatation makes of them).
Vec6 deviatoricSquares(const Vec3& xi) {
  const double r = xi.norm();
  Vec6 q = strainProducts(xi) / r;
  q.head<3>().array() -= r / 3;
  return q.array().square();
}

// Multipliers x of Σ c_b (base + x·f_b) f_b = target: (Σ c f fᵀ) x = target − base Σ c f.
// Refused when the moment matrix is numerically singular.
Vec6 multipliers(const Mat6& moments, const Vec6& rhs, size_t point, const Vec3& at, const char* which) {
  Eigen::SelfAdjointEigenSolver<Mat6> eigen(moments);
  const Vec6 values = eigen.eigenvalues();
  if (!(values.minCoeff() > 1e-12 * values.maxCoeff())) {
    std::ostringstream msg;
    msg << "pd.surface_correction = \"position_aware\": point " << point << " at (" << at.x() << ", " << at.y()
        << ", " << at.z() << ") has a family too flat for the " << which
        << " constraints (its moment matrix has eigenvalues " << values.minCoeff() << " to " << values.maxCoeff()
        << "); a body needs a few layers of points in every direction for the correction";
    throw NumericalError(msg.str());
  }
  return eigen.eigenvectors() * (eigen.eigenvectors().transpose() * rhs).cwiseQuotient(values);
}

}  // namespace

LpsBondWeights plainLpsWeights(const Family& family) {
  LpsBondWeights w;
  w.dilatation.resize(family.bondCount());
  w.deviatoric.resize(family.bondCount());
  for (size_t i = 0; i < family.size(); ++i) {
    const double inverse_m = family.m[i] > 0 ? 1.0 / family.m[i] : 0.0;
    for (int64_t b = family.begin(i); b < family.end(i); ++b) {
      w.dilatation[size_t(b)] = 3 * family.weight[size_t(b)] * inverse_m;
      w.deviatoric[size_t(b)] = 7.5 * family.weight[size_t(b)] * inverse_m;
    }
  }
  return w;
}

LpsBondWeights positionAwareWeights(const PointCloud& points, const Family& family, double horizon,
                                    PositionAwareSummary* summary) {
  LpsBondWeights w = plainLpsWeights(family);
  PositionAwareSummary report;
  for (size_t i = 0; i < family.size(); ++i) {
    if (!(family.m[i] > 0)) continue;  // no bonds: refused by checkLoadCarrying
    // c_b = ω V/m_i (times δ², to keep the moments of order one); the bases in ξ/δ.
    Mat6 dilatation_moments = Mat6::Zero(), deviatoric_moments = Mat6::Zero();
    Vec6 dilatation_rhs = unitStrainTraces(), deviatoric_rhs = unitStrainDeviatorNorms();
    for (int64_t b = family.begin(i); b < family.end(i); ++b) {
      const Vec3 xi = (points.x[size_t(family.neighbours[b])] - points.x[i]) / horizon;
      const double c = family.weight[size_t(b)] * horizon * horizon / family.m[i];
      const Vec6 e = strainProducts(xi), q = deviatoricSquares(xi);
      dilatation_moments.noalias() += c * e * e.transpose();
      deviatoric_moments.noalias() += c * q * q.transpose();
      dilatation_rhs -= 3 * c * e;
      deviatoric_rhs -= 7.5 * c * q;
    }
    const Vec6 lambda = multipliers(dilatation_moments, dilatation_rhs, i, points.x[i], "dilatation");
    const Vec6 tau = multipliers(deviatoric_moments, deviatoric_rhs, i, points.x[i], "deviatoric");
    for (int64_t b = family.begin(i); b < family.end(i); ++b) {
      const Vec3 xi = (points.x[size_t(family.neighbours[b])] - points.x[i]) / horizon;
      const double dilatation_factor = 1 + lambda.dot(strainProducts(xi)) / 3;
      const double deviatoric_factor = 1 + tau.dot(deviatoricSquares(xi)) / 7.5;
      w.dilatation[size_t(b)] *= dilatation_factor;
      w.deviatoric[size_t(b)] *= deviatoric_factor;
      report.largest_dilatation_change = std::max(report.largest_dilatation_change, std::abs(dilatation_factor - 1));
      report.largest_deviatoric_change = std::max(report.largest_deviatoric_change, std::abs(deviatoric_factor - 1));
      if (w.deviatoric[size_t(b)] < 0) ++report.negative_deviatoric_bonds;
    }
  }
  if (summary) *summary = report;
  return w;
}

}  // namespace obm::pd
