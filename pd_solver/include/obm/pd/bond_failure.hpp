#pragma once
// Bond failure (docs/design.md §2.13): a critical-stretch criterion on the
// linearized bond stretch s = ξ·η/|ξ|², its threshold given or calibrated
// from the fracture energy G_c by the LPS relation derived there, broken
// bonds kept permanently, the damage field and the crack length. The
// families of a path lose their broken bonds through withoutBonds(), which
// keeps every point's weighted volume m as it was before any bond broke.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "obm/pd/discretization.hpp"
#include "obm/pd/family.hpp"

namespace obm::pd {

// Undirected bonds (i, j) with i < j, sorted and unique.
using BondList = std::vector<std::pair<int32_t, int32_t>>;

// Adds `more` to `into`, keeping it sorted and unique.
void mergeBonds(BondList& into, const BondList& more);
bool containsBond(const BondList& bonds, int32_t i, int32_t j);

// [pd.failure] and [pd.load_path] as read (growth_settings.cpp).
struct FailureSettings {
  double critical_stretch = 0;  // s_c, given or calibrated from G_c
  double fracture_energy = 0;   // G_c; 0 when critical_stretch was given
  // Bonds over the threshold break together with those within this relative
  // band below it (a bond and its mirror image differ by round-off).
  double tie_tolerance = 1e-6;
  long long max_resolves = 100;  // re-solves at one load before the step is given up
  // The crack length: the farthest point with damage ≥ crack_damage along
  // crack_direction (unit) from crack_tip; absent without crack_tip.
  std::optional<Vec3> crack_tip;
  Vec3 crack_direction = Vec3::UnitX();
  double crack_damage = 0.3;
};

struct LoadPath {
  // Factors scaling the scene's prescribed displacements (η_D's values and
  // η_c's controls), one per step.
  std::vector<double> factors{1.0};
  // Where the reaction and the loaded displacement are measured: the
  // constrained points where this muParser condition holds; empty: those
  // whose prescribed displacement is not zero.
  std::string loaded_where;
};

struct GrowthSettings {
  FailureSettings failure;
  LoadPath load_path;
};

// Moments of ω for the energy released by cutting a plane (docs/design.md
// §2.13), of the continuum family of radius δ:
//   m  = 4π ∫₀^δ ω r⁴ dr,
//   β(z) = (2π/m) ∫_z^δ ω r⁴ (1 − z/r) dr  (the share of m a point at distance z loses),
//   I₁ = ∫₀^δ β dz = (π/m) ∫₀^δ ω r⁵ dr,   I₂ = ∫₀^δ β² dz.
struct CutMoments {
  double m = 0, linear = 0, quadratic = 0;  // m, I₁, I₂
};
// By Gauss–Legendre quadrature on panels of (0, δ] (exact to round-off for
// the polynomial influence functions, converged for the others).
CutMoments cutMoments(const Settings& settings);

// G_c = C s_c² with C = (18K − 15G) I₁ − (9K − 15G) I₂: the energy per unit
// area that breaking every bond crossing a plane releases at a homogeneous
// stretch s_c, m kept (docs/design.md §2.13).
double energyReleaseCoefficient(const CutMoments& moments, const Material& material);

// s_c = √(G_c / C); ConfigError (naming `key`) where C ≤ 0, which happens
// for Poisson ratios near 0 (the dilatation term then releases negative energy).
double calibratedCriticalStretch(double fracture_energy, const Settings& settings, const std::string& key);

// The family without the bonds of `broken` (in both directions), every m
// kept as it is: a broken bond stops carrying force, but the point's
// weighted volume, and so the stiffness of its other bonds, stays.
Family withoutBonds(const Family& family, const BondList& broken);

// The criterion's state: the intact bonds of every point (after the bond
// filters, before any failure), which bonds have broken, and the rule that
// breaks them. The same code on every solver path.
class BondFailure {
 public:
  BondFailure(const PointCloud& points, const Settings& settings, const FailureSettings& failure);

  // The intact bonds that break at displacement u by the rule of
  // docs/design.md §2.13: none unless some bond's stretch exceeds s_c; then
  // every bond with s ≥ s_c (1 − tie_tolerance). Sorted (i < j).
  BondList overThreshold(const Eigen::VectorXd& u) const;
  // The largest stretch of an intact bond, over s_c.
  double largestStretchRatio(const Eigen::VectorXd& u) const;
  // Marks them broken (permanently).
  void markBroken(const BondList& bonds);
  const BondList& broken() const { return broken_; }

  // Per point: broken bonds / initial bonds (0 for a point without bonds).
  std::vector<double> damage() const;
  // The crack length of docs/design.md §2.13 (NaN without crack_tip).
  double crackLength(const std::vector<double>& damage) const;
  // Whether (i, j) is one of the initial bonds.
  bool isBond(int32_t i, int32_t j) const;
  // Initial (directed) bonds of point i.
  size_t initialBondCount(size_t i) const { return size_t(family_.end(i) - family_.begin(i)); }

 private:
  double stretch(size_t i, int32_t j, const Eigen::VectorXd& u) const;

  const PointCloud& points_;
  FailureSettings failure_;
  Family family_;  // every bond after the bond filters
  BondList broken_;
  std::vector<int32_t> broken_per_point_;
};

}  // namespace obm::pd
