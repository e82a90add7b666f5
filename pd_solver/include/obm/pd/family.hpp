#pragma once
// Families F_i (docs/design.md §2): neighbours within δ from a KD-tree radius search,
// stored CSR-style once and reused by every kernel; influence functions and
// quadrature weights as small structs, apart from the loops that use them.
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "obm/expression.hpp"
#include "obm/pd/discretization.hpp"

namespace obm::pd {

// ω(r) of pd.influence. Built in: constant 1, 1/r, smooth (1 − r²/δ²)²,
// which vanishes at δ (docs/design.md §2: the smooth one converges under refinement
// at fixed δ; the constant one with full volumes does not, erratically), and
// Peridigm's "Parabolic Decay" and "Gaussian" (Peridigm,
// src/core/Peridigm_InfluenceFunction.hpp): 1 for r < δ/2, then
// −4 (r/δ)² + 4 (r/δ), 0 from δ on; exp(−r²/(0.4 δ)²). Or the scene's
// expression in r, delta and h.
class InfluenceFunction {
 public:
  // Compiles settings.influence_expression for InfluenceKind::kExpression
  // (ConfigError naming settings.influence_source when it does not parse).
  explicit InfluenceFunction(const Settings& settings);
  // ConfigError naming the source when the expression is negative or not
  // finite at r.
  double operator()(double r) const;
  // Why the expression cannot serve as ω at r ("negative (−0.2)", "not
  // finite"); empty when it can. Always empty for the built-in kinds.
  std::string defectAt(double r) const;

 private:
  double expressionAt(double r) const;  // NaN where it is not finite

  InfluenceKind kind_;
  double horizon_;
  std::shared_ptr<const Expression> expression_;
  std::string source_;
};

// pd.influence_expression, taken with influence = "expression" only (either
// without the other is refused): compiled and sampled at 4096 lengths on
// (0, reach] (reach = δ, or δ + h/2 with partial volumes: every bond length
// ω is evaluated at), where it must be non-negative, finite and somewhere
// positive. Fills s.influence_expression and s.influence_source.
void readInfluenceExpression(scene::Table& pd, const std::string& file, Settings& s);

struct Family {
  std::vector<int64_t> offsets;     // N + 1
  std::vector<int32_t> neighbours;  // sorted within each family
  std::vector<double> weight;       // ω_ij V_ij per directed bond
  std::vector<double> m;            // weighted volume m_i = Σ ω_ij |ξ|² V_ij
  std::vector<size_t> cut_by_filter;  // directed bonds omitted, per filter
  size_t size() const { return m.size(); }
  size_t bondCount() const { return neighbours.size(); }  // directed
  int64_t begin(size_t i) const { return offsets[i]; }
  int64_t end(size_t i) const { return offsets[i + 1]; }
};

// Builds families, applies the bond filters (a filter that cuts no bond lies
// outside the body: ConfigError naming it), checks symmetry.
// With `counted` < points.size() (a rank's piece of the body: its owned
// points first, then a ghost layer, docs/parallel.md) only the bonds of the
// first `counted` points are counted in cut_by_filter, and a filter that cuts
// none of them is not refused (the caller checks the sum over the ranks).
Family buildFamilies(const PointCloud& points, const Settings& settings,
                     size_t counted = static_cast<size_t>(-1));

// Throws NumericalError listing points with no bonds, or whose bonds cannot
// carry load in every direction (Σ ω ξ⊗ξ V_ij singular or ill-conditioned).
// Called before any factorization. Points with skip[i] != 0 (full lattice
// stencils, which carry load by construction) are not examined.
void checkLoadCarrying(const PointCloud& points, const Family& family,
                       const std::vector<char>* skip = nullptr);

}  // namespace obm::pd
