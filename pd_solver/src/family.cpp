#include "obm/pd/family.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "obm/errors.hpp"
#include "point_tree.hpp"

namespace obm::pd {

InfluenceFunction::InfluenceFunction(const Settings& settings)
    : kind_(settings.influence), horizon_(settings.horizon), source_(settings.influence_source) {
  if (kind_ == InfluenceKind::kExpression)
    expression_ = std::make_shared<const Expression>(
        settings.influence_expression,
        std::map<std::string, double>{{"delta", settings.horizon}, {"h", settings.spacing}}, source_,
        std::vector<std::string>{"r"});
}

double InfluenceFunction::expressionAt(double r) const {
  try {
    return (*expression_)(r, 0, 0);
  } catch (const NumericalError&) {  // not finite
    return std::numeric_limits<double>::quiet_NaN();
  }
}

std::string InfluenceFunction::defectAt(double r) const {
  if (kind_ != InfluenceKind::kExpression) return "";
  const double w = expressionAt(r);
  if (std::isnan(w)) return "not finite";
  if (w < 0) {
    std::ostringstream out;
    out << "negative (" << w << ")";
    return out.str();
  }
  return "";
}

double InfluenceFunction::operator()(double r) const {
  switch (kind_) {
    case InfluenceKind::kConstant:
      return 1.0;
    case InfluenceKind::kInverseDistance:
      return 1.0 / r;
    case InfluenceKind::kSmooth: {
      const double q = 1.0 - (r * r) / (horizon_ * horizon_);
      return q > 0 ? q * q : 0.0;
    }
    case InfluenceKind::kParabolicDecay: {
      // Zero from δ on, as in Peridigm; 4 s (1 − s) > 0 on [1/2, 1).
      const double s = r / horizon_;
      if (s >= 1) return 0.0;
      return s < 0.5 ? 1.0 : -4.0 * s * s + 4.0 * s;
    }
    case InfluenceKind::kGaussian: {
      const double width = 0.4 * horizon_;
      return std::exp(-(r * r) / (width * width));
    }
    case InfluenceKind::kExpression: {
      const double w = expressionAt(r);
      if (!(w >= 0)) {
        std::ostringstream msg;
        msg << source_ << ": ω = '" << expression_->text() << "' is " << defectAt(r) << " at the bond length r = " << r
            << " (δ = " << horizon_ << "): an influence function must be non-negative and finite";
        throw ConfigError(msg.str());
      }
      return w;
    }
  }
  return 0;
}

void readInfluenceExpression(scene::Table& pd, const std::string& file, Settings& s) {
  const bool wanted = s.influence == InfluenceKind::kExpression;
  if (pd.has("influence_expression") != wanted)
    pd.fail(wanted ? "influence" : "influence_expression",
            wanted ? "influence = \"expression\" needs influence_expression = \"...\" (ω in r, delta, h)"
                   : "applies to influence = \"expression\" only");
  if (!wanted) return;
  s.influence_expression = pd.text("influence_expression");
  s.influence_source = file + ":" + std::to_string(pd.lineOf("influence_expression")) + ": pd.influence_expression";
  // A text that does not parse is refused here, naming influence_source.
  const InfluenceFunction omega(s);
  const double reach = s.quadrature_rule.reach();
  constexpr int kSamples = 4096;
  bool positive = false;
  for (int k = 1; k <= kSamples; ++k) {
    const double r = reach * k / kSamples;
    if (const std::string defect = omega.defectAt(r); !defect.empty()) {
      std::ostringstream msg;
      msg << "ω = '" << s.influence_expression << "' is " << defect << " at r = " << r << " (δ = " << s.horizon
          << "); an influence function must be non-negative and finite on (0, "
          << (s.quadrature == QuadratureKind::kPartial ? "δ + h/2], the bond lengths partial volumes reach" : "δ]");
      pd.fail("influence_expression", msg.str());
    }
    positive = positive || omega(r) > 0;
  }
  if (!positive)
    pd.fail("influence_expression", "ω = '" + s.influence_expression + "' vanishes on all of (0, δ]: no bond would carry load");
}

double Quadrature::reach() const {
  return kind == QuadratureKind::kPartial ? horizon + 0.5 * spacing : horizon;
}

double Quadrature::fraction(double r) const {
  // The same relative hair as the search radius: a lattice distance equal to
  // δ must be in or out whatever the units (round-off decides otherwise).
  if (kind == QuadratureKind::kFull) return r <= horizon * (1 + 1e-12) ? 1.0 : 0.0;
  if (r <= horizon - 0.5 * spacing) return 1.0;
  if (r >= horizon + 0.5 * spacing) return 0.0;
  return (horizon + 0.5 * spacing - r) / spacing;
}

Family buildFamilies(const PointCloud& points, const Settings& settings, size_t counted) {
  const size_t n = points.size();
  const InfluenceFunction influence(settings);
  const Quadrature& quadrature = settings.quadrature_rule;
  // A hair of tolerance so that round-off in lattice coordinates does not
  // decide membership; δ = 3.015h keeps lattice distances away from δ anyway.
  const double radius = quadrature.reach() * (1 + 1e-12);

  PointsAdaptor adaptor{points.x};
  PointTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();

  Family family;
  family.offsets.assign(n + 1, 0);
  family.m.assign(n, 0.0);
  family.cut_by_filter.assign(settings.bond_filters.size(), 0);
  std::vector<std::pair<size_t, double>> matches;
  nanoflann::SearchParams params(32, 0, false);
  std::vector<int32_t> row;
  for (size_t i = 0; i < n; ++i) {
    matches.clear();
    tree.radiusSearch(points.x[i].data(), radius * radius, matches, params);
    row.clear();
    for (const auto& [j, d2] : matches) {
      if (j == i) continue;
      const double r = std::sqrt(d2);
      if (quadrature.fraction(r) <= 0 || influence(r) <= 0) continue;  // zero-weight bond
      bool cut = false;
      for (size_t f = 0; f < settings.bond_filters.size(); ++f)
        if (settings.bond_filters[f].cuts(points.x[i], points.x[j])) {
          if (i < counted) ++family.cut_by_filter[f];
          cut = true;
        }
      if (!cut) row.push_back(int32_t(j));
    }
    std::sort(row.begin(), row.end());
    for (int32_t j : row) {
      const double r = (points.x[j] - points.x[i]).norm();
      const double w = influence(r) * points.volume[j] * quadrature.fraction(r);
      family.neighbours.push_back(j);
      family.weight.push_back(w);
      family.m[i] += w * r * r;  // m_i, docs/design.md §2
    }
    family.offsets[i + 1] = int64_t(family.neighbours.size());
  }
  for (size_t f = 0; f < settings.bond_filters.size() && counted >= n; ++f)
    if (family.cut_by_filter[f] == 0)
      throw ConfigError(settings.bond_filters[f].name +
                        ": the bond filter cuts no bond: it lies outside the body "
                        "(check origin, edge_a, edge_b against pd.boxes)");

  // j ∈ F_i ⇔ i ∈ F_j (docs/design.md §2); a violation would make K unsymmetric.
  for (size_t i = 0; i < n; ++i)
    for (int64_t b = family.begin(i); b < family.end(i); ++b) {
      const size_t j = size_t(family.neighbours[b]);
      auto first = family.neighbours.begin() + family.begin(j);
      auto last = family.neighbours.begin() + family.end(j);
      if (!std::binary_search(first, last, int32_t(i)))
        throw NumericalError("families are not symmetric: point " + std::to_string(j) +
                             " misses neighbour " + std::to_string(i));
    }
  return family;
}

void checkLoadCarrying(const PointCloud& points, const Family& family, const std::vector<char>* skip) {
  std::vector<size_t> no_bonds, weak;
  for (size_t i = 0; i < family.size(); ++i) {
    if (skip && (*skip)[i]) continue;
    if (family.begin(i) == family.end(i)) {
      no_bonds.push_back(i);
      continue;
    }
    Eigen::Matrix3d shape = Eigen::Matrix3d::Zero();
    for (int64_t b = family.begin(i); b < family.end(i); ++b) {
      const Vec3 xi = points.x[family.neighbours[b]] - points.x[i];
      shape += family.weight[b] * xi * xi.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(shape, Eigen::EigenvaluesOnly);
    const auto ev = eig.eigenvalues();
    if (!(ev[0] > 1e-8 * ev[2])) weak.push_back(i);
  }
  if (no_bonds.empty() && weak.empty()) return;
  std::ostringstream msg;
  auto list = [&](const std::vector<size_t>& ids) {
    for (size_t k = 0; k < std::min<size_t>(ids.size(), 8); ++k) {
      const Vec3& x = points.x[ids[k]];
      msg << " (" << x[0] << ", " << x[1] << ", " << x[2] << ")";
    }
    if (ids.size() > 8) msg << " ...";
  };
  if (!no_bonds.empty()) {
    msg << no_bonds.size() << " point(s) have no bond after filtering:";
    list(no_bonds);
    msg << ". ";
  }
  if (!weak.empty()) {
    msg << weak.size() << " point(s) have bonds that cannot carry load in every direction "
        << "(Σ ω ξ⊗ξ V singular or ill-conditioned):";
    list(weak);
    msg << ". ";
  }
  msg << "Check pd.bond_filters, pd.holes and the horizon.";
  throw NumericalError(msg.str());
}

}  // namespace obm::pd
