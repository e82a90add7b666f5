#include "obm/pd/field_evaluation.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <iomanip>
#include <optional>
#include <sstream>

#include "obm/errors.hpp"
#include "point_tree.hpp"

namespace obm::pd {
namespace {

// The fit starts at the smallest radius that holds two layers of lattice points
// around an interior query and grows in quarter spacings: on a face, edge or
// corner only one layer lies within 1.5h in the outward directions, so the
// linear basis is not determined until the next layer enters (at 1.75h).
constexpr double kReachInSpacings = 1.5;
constexpr double kMaxRadiusInSpacings = 3.0;
constexpr double kRadiusStepInSpacings = 0.25;
// Largest accepted condition number of the 4×4 moment matrix (coordinates
// scaled by the radius, so it compares like with like). The value is fitted
// through the weighted design matrix, whose condition is the square root
// (1e4), so an affine field is still reproduced to about 1e-12. Lattice
// queries stay far below it: about 9 inside, 120–300 on faces, edges, corners.
constexpr double kMaxMomentCondition = 1e8;
// A cloud point exactly at the reach (a query one spacing beyond a face of a
// lattice) must be outside whatever the round-off: the relative hair decides.
constexpr double kReachHair = 1e-12;

struct Neighbour {
  Vec3 offset;  // cloud point − query
  double distance = 0;
  size_t index = 0;
};

std::string describe(size_t index, const Vec3& q) {
  std::ostringstream s;
  s << std::setprecision(12) << "query point " << index << " at (" << q[0] << ", " << q[1] << ", "
    << q[2] << ")";
  return s.str();
}

// Moving least squares with the basis (1, (x − q)/r) and weight (1 − (d/r)²)²:
// the fitted constant term is the value at q. The weight depends on the
// distance only, so a mirrored cloud and field give the mirrored value, and it
// vanishes at r, so a point whose distance is r up to round-off contributes
// nothing either way. Returns nothing when the points within r do not
// determine a linear field (fewer than four, or nearly coplanar).
std::optional<Vec3> fitAtQuery(const std::vector<Neighbour>& usable, double radius,
                               const Eigen::VectorXd& u) {
  size_t count = 0;
  for (const Neighbour& n : usable) count += n.distance < radius;
  if (count < 4) return std::nullopt;

  // Rows scaled by √weight = 1 − (d/r)², so that least squares on them is the
  // weighted fit without forming the squared-condition normal equations.
  Eigen::Matrix<double, Eigen::Dynamic, 4> design(count, 4);
  Eigen::Matrix<double, Eigen::Dynamic, 3> values(count, 3);
  Eigen::Index row = 0;
  for (const Neighbour& n : usable) {
    if (!(n.distance < radius)) continue;
    const double s = n.distance / radius;
    const double sqrt_weight = 1.0 - s * s;
    design(row, 0) = sqrt_weight;
    design.block<1, 3>(row, 1) = sqrt_weight * n.offset.transpose() / radius;
    values.row(row) = sqrt_weight * u.segment<3>(Eigen::Index(3 * n.index)).transpose();
    ++row;
  }

  const Eigen::Matrix4d moments = design.transpose() * design;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eigen(moments, Eigen::EigenvaluesOnly);
  const Eigen::Vector4d lambda = eigen.eigenvalues();  // ascending
  if (!(lambda[0] * kMaxMomentCondition > lambda[3])) return std::nullopt;

  const Eigen::Matrix<double, 4, 3> coefficients = design.colPivHouseholderQr().solve(values);
  return Vec3(coefficients.row(0).transpose());
}

}  // namespace

struct FieldEvaluator::Index {
  std::vector<Vec3> x;
  double spacing = 0;
  std::vector<Rectangle> bond_filters;
  PointsAdaptor adaptor{x};  // after x: it refers to it
  std::unique_ptr<PointTree> tree;
};

FieldEvaluator::FieldEvaluator(const PointCloud& points, double spacing,
                               std::vector<Rectangle> bond_filters)
    : index_(std::make_unique<Index>()) {
  if (!(spacing > 0) || !std::isfinite(spacing))
    throw ConfigError("field evaluation: the spacing must be positive and finite, got " +
                      std::to_string(spacing));
  if (points.size() == 0) throw ConfigError("field evaluation: the PD point cloud is empty");
  index_->x = points.x;
  index_->spacing = spacing;
  index_->bond_filters = std::move(bond_filters);
  index_->tree = std::make_unique<PointTree>(3, index_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  index_->tree->buildIndex();
}

FieldEvaluator::~FieldEvaluator() = default;
FieldEvaluator::FieldEvaluator(FieldEvaluator&&) noexcept = default;
FieldEvaluator& FieldEvaluator::operator=(FieldEvaluator&&) noexcept = default;

double FieldEvaluator::reach() const { return kReachInSpacings * index_->spacing; }
double FieldEvaluator::maxRadius() const { return kMaxRadiusInSpacings * index_->spacing; }
size_t FieldEvaluator::pointCount() const { return index_->x.size(); }

std::vector<double> FieldEvaluator::evaluate(const Eigen::VectorXd& u,
                                             const std::vector<double>& queries) const {
  const std::vector<Vec3>& x = index_->x;
  if (size_t(u.size()) != 3 * x.size())
    throw Error("field evaluation: the field has " + std::to_string(u.size()) +
                " values, expected 3 × " + std::to_string(x.size()) + " points");
  if (queries.size() % 3 != 0)
    throw ProtocolError("field evaluation: " + std::to_string(queries.size()) +
                        " query coordinates, not a multiple of 3");
  const size_t query_count = queries.size() / 3;
  // Malformed input is reported before any point is judged inside or outside.
  for (size_t i = 0; i < query_count; ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(queries[3 * i + k]))
        throw ProtocolError("field evaluation: query point " + std::to_string(i) +
                            " has a non-finite coordinate " + "xyz"[k] + " = " +
                            std::to_string(queries[3 * i + k]));

  const double h = index_->spacing;
  const double max_radius = maxRadius();
  const int radius_steps =
      int(std::lround((kMaxRadiusInSpacings - kReachInSpacings) / kRadiusStepInSpacings));
  std::vector<double> result(queries.size());
  std::vector<std::pair<size_t, double>> matches;
  std::vector<Neighbour> usable;
  const nanoflann::SearchParams params(32, 0, false);
  for (size_t i = 0; i < query_count; ++i) {
    const Vec3 q(queries[3 * i], queries[3 * i + 1], queries[3 * i + 2]);
    matches.clear();
    index_->tree->radiusSearch(q.data(), max_radius * max_radius, matches, params);

    double nearest = INFINITY;
    usable.clear();
    size_t behind_filter = 0;
    for (const auto& [j, d2] : matches) {
      const double distance = std::sqrt(d2);
      nearest = std::min(nearest, distance);
      bool cut = false;
      for (const Rectangle& filter : index_->bond_filters) cut = cut || filter.cuts(q, x[j]);
      if (cut) {
        ++behind_filter;
        continue;
      }
      usable.push_back({x[j] - q, distance, j});
    }
    if (!(nearest < reach() * (1 - kReachHair))) {
      std::ostringstream msg;
      msg << std::setprecision(6) << "field evaluation: " << describe(i, q)
          << " is outside the PD body: ";
      if (matches.empty())
        msg << "no PD point within " << max_radius << " (3 × spacing)";
      else
        msg << "the nearest PD point is " << nearest << " away, the reach is " << reach()
            << " (1.5 × spacing)";
      throw ConfigError(msg.str());
    }

    std::optional<Vec3> value;
    for (int step = 0; step <= radius_steps && !value; ++step)
      value = fitAtQuery(usable, (kReachInSpacings + step * kRadiusStepInSpacings) * h, u);
    if (!value) {
      std::ostringstream msg;
      msg << std::setprecision(6) << "field evaluation: " << describe(i, q)
          << " is outside the PD body or cut off by a bond filter: its " << usable.size()
          << " usable PD points within " << max_radius << " (3 × spacing; " << behind_filter
          << " more behind bond filters) do not determine a linear fit";
      throw ConfigError(msg.str());
    }
    if (!value->allFinite())
      throw NumericalError("field evaluation: the PD field is not finite near " + describe(i, q));
    for (int k = 0; k < 3; ++k) result[3 * i + k] = (*value)[k];
  }
  return result;
}

}  // namespace obm::pd
