#include "obm/pd/bond_failure.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/pd/lattice.hpp"

namespace obm::pd {

void mergeBonds(BondList& into, const BondList& more) {
  into.insert(into.end(), more.begin(), more.end());
  std::sort(into.begin(), into.end());
  into.erase(std::unique(into.begin(), into.end()), into.end());
}

bool containsBond(const BondList& bonds, int32_t i, int32_t j) {
  return std::binary_search(bonds.begin(), bonds.end(), std::make_pair(std::min(i, j), std::max(i, j)));
}

namespace {

// ∫_a^b f by 8-point Gauss–Legendre on `panels` equal panels, with `kink`
// (where ω may have a corner, δ/2 for parabolic_decay) a panel boundary.
double integrate(const std::function<double(double)>& f, double a, double b, double kink, int panels = 64) {
  static constexpr std::array<double, 4> x{0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                           0.9602898564975363};
  static constexpr std::array<double, 4> w{0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                           0.1012285362903763};
  if (!(b > a)) return 0;
  auto piece = [&](double lo, double hi) {
    double sum = 0;
    const double h = (hi - lo) / panels;
    for (int p = 0; p < panels; ++p) {
      const double mid = lo + (p + 0.5) * h, half = 0.5 * h;
      for (size_t k = 0; k < x.size(); ++k) sum += w[k] * half * (f(mid - half * x[k]) + f(mid + half * x[k]));
    }
    return sum;
  };
  if (kink > a && kink < b) return piece(a, kink) + piece(kink, b);
  return piece(a, b);
}

}  // namespace

CutMoments cutMoments(const Settings& settings) {
  const InfluenceFunction omega(settings);
  const double delta = settings.horizon;
  const double kink = 0.5 * delta;
  CutMoments c;
  c.m = 4 * M_PI * integrate([&](double r) { return omega(r) * std::pow(r, 4); }, 0, delta, kink);
  c.linear = M_PI / c.m * integrate([&](double r) { return omega(r) * std::pow(r, 5); }, 0, delta, kink);
  // β(z): the share of m in the bonds of a point at distance z from the
  // plane that cross it (ξ_n > z), so (1 − z/r) of the sphere of radius r.
  auto beta = [&](double z) {
    return 2 * M_PI / c.m *
           integrate([&](double r) { return omega(r) * std::pow(r, 4) * (1 - z / r); }, z, delta, kink, 16);
  };
  c.quadratic = integrate([&](double z) { return std::pow(beta(z), 2); }, 0, delta, kink, 32);
  return c;
}

double energyReleaseCoefficient(const CutMoments& moments, const Material& material) {
  const double K = material.bulk_modulus, G = material.shear_modulus;
  return (18 * K - 15 * G) * moments.linear - (9 * K - 15 * G) * moments.quadratic;
}

double calibratedCriticalStretch(double fracture_energy, const Settings& settings, const std::string& key) {
  const CutMoments moments = cutMoments(settings);
  const double c = energyReleaseCoefficient(moments, settings.material);
  if (!(c > 0)) {
    std::ostringstream msg;
    msg << key << ": the LPS relation G_c = C s_c² (docs/design.md §2.13) has C = " << c
        << " ≤ 0 for this material (Poisson ratio " << settings.material.poisson_ratio
        << "): cutting a plane at a homogeneous stretch releases no energy, so G_c gives no critical stretch; "
           "give critical_stretch instead";
    throw ConfigError(msg.str());
  }
  return std::sqrt(fracture_energy / c);
}

Family withoutBonds(const Family& family, const BondList& broken) {
  Family result;
  result.m = family.m;  // kept: docs/design.md §2.13
  result.cut_by_filter = family.cut_by_filter;
  result.offsets.assign(family.size() + 1, 0);
  result.neighbours.reserve(family.bondCount());
  result.weight.reserve(family.weight.size());
  for (size_t i = 0; i < family.size(); ++i) {
    for (int64_t b = family.begin(i); b < family.end(i); ++b) {
      const int32_t j = family.neighbours[size_t(b)];
      if (containsBond(broken, int32_t(i), j)) continue;
      result.neighbours.push_back(j);
      if (!family.weight.empty()) result.weight.push_back(family.weight[size_t(b)]);
    }
    result.offsets[i + 1] = int64_t(result.neighbours.size());
  }
  return result;
}

BondFailure::BondFailure(const PointCloud& points, const Settings& settings, const FailureSettings& failure)
    : points_(points), failure_(failure) {
  // The bonds every path starts from: the lattice's stencil cut by surfaces
  // and filters, or the kd-tree's families (the same bonds, as the paths' tests check).
  family_ = points.lattice.empty()
                ? buildFamilies(points, settings)
                : buildLatticeFamilies(points, settings, buildStencil(settings), LatticeSites(points), false).family;
  std::vector<double>().swap(family_.weight);  // the criterion needs the bonds, not their weights
  broken_per_point_.assign(points.size(), 0);
}

bool BondFailure::isBond(int32_t i, int32_t j) const {
  if (i < 0 || j < 0 || size_t(i) >= family_.size() || size_t(j) >= family_.size()) return false;
  const auto first = family_.neighbours.begin() + family_.begin(size_t(i));
  const auto last = family_.neighbours.begin() + family_.end(size_t(i));
  return std::binary_search(first, last, j);
}

double BondFailure::stretch(size_t i, int32_t j, const Eigen::VectorXd& u) const {
  // The linearized stretch, consistent with the linear LPS energy: e/|ξ| = ξ·η/|ξ|².
  const Vec3 xi = points_.x[size_t(j)] - points_.x[i];
  const Vec3 eta = u.segment<3>(3 * Eigen::Index(j)) - u.segment<3>(3 * Eigen::Index(i));
  return xi.dot(eta) / xi.squaredNorm();
}

double BondFailure::largestStretchRatio(const Eigen::VectorXd& u) const {
  double largest = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < family_.size(); ++i)
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const int32_t j = family_.neighbours[size_t(b)];
      if (j < int32_t(i) || containsBond(broken_, int32_t(i), j)) continue;
      largest = std::max(largest, stretch(i, j, u));
    }
  return largest / failure_.critical_stretch;
}

BondList BondFailure::overThreshold(const Eigen::VectorXd& u) const {
  if (!(largestStretchRatio(u) > 1)) return {};
  const double band = failure_.critical_stretch * (1 - failure_.tie_tolerance);
  BondList result;
  for (size_t i = 0; i < family_.size(); ++i)
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const int32_t j = family_.neighbours[size_t(b)];
      if (j < int32_t(i) || containsBond(broken_, int32_t(i), j)) continue;
      if (stretch(i, j, u) >= band) result.emplace_back(int32_t(i), j);
    }
  return result;  // sorted: i increases, and j within each family
}

void BondFailure::markBroken(const BondList& bonds) {
  for (const auto& [i, j] : bonds) {
    if (containsBond(broken_, i, j)) continue;
    ++broken_per_point_[size_t(i)];
    ++broken_per_point_[size_t(j)];
  }
  mergeBonds(broken_, bonds);
}

std::vector<double> BondFailure::damage() const {
  std::vector<double> d(points_.size(), 0.0);
  for (size_t i = 0; i < d.size(); ++i)
    if (const size_t n = initialBondCount(i); n > 0) d[i] = double(broken_per_point_[i]) / double(n);
  return d;
}

double BondFailure::crackLength(const std::vector<double>& damage) const {
  if (!failure_.crack_tip) return std::numeric_limits<double>::quiet_NaN();
  double length = 0;
  for (size_t i = 0; i < damage.size(); ++i)
    if (damage[i] >= failure_.crack_damage)
      length = std::max(length, (points_.x[i] - *failure_.crack_tip).dot(failure_.crack_direction));
  return length;
}

}  // namespace obm::pd
