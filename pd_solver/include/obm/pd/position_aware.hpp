#pragma once
// The influence functions of the LPS energy, per directed bond, and their
// position-aware correction ([pd] surface_correction = "position_aware").
//
// The LPS energy at a point (docs/design.md §2.12) in its general form:
//   W_i = (K/2) θ_i² + G Σ_j σ_ij (e_ij − θ_i |ξ|/3)² V_ij,   θ_i = Σ_j ω_ij ξ·η V_ij.
// Plain LPS takes ω_ij = 3 ω(|ξ|)/m_i and σ_ij = 15 ω(|ξ|)/(2 m_i): exact for
// every affine field in a full family of the continuum, wrong near a free
// surface (the family is cut) and, slightly, in the bulk of a lattice (its
// discrete moments are not the continuum's).
//
// The position-aware linear solid (PALS; Mitchell, Silling & Littlewood,
// J. Mech. Mater. Struct. 10 (2015) 539) corrects both influence functions
// point by point with Lagrange multipliers so that on the point's own family
//   θ_i = tr H            for the six unit strains H (so for every affine u = H x),
//   G Σ σ (e − θ|ξ|/3)² V = G |dev H|²   for the same six,
// the local model's values. Here the correction is weighted by ω itself,
//   ω_ij = (ω/m_i)(3 + λ_i·E(ξ/δ)),   σ_ij = (ω/m_i)(15/2 + τ_i·Q(ξ/δ)),
// E = (ξx², ξy², ξz², 2ξxξy, 2ξxξz, 2ξyξz), Q_k = (ξ·H_k ξ/|ξ| − |ξ| tr H_k/3)²,
// the least change of ω in the metric Σ (Δω)²/ω V, so that the corrected
// functions vanish where ω does (Peridigm's Pals model adds an unweighted
// quadratic, which does not vanish at δ). In a full lattice family the
// multipliers are small (the discrete moments' error); at a face they are not.
#include <cstddef>
#include <vector>

#include "obm/pd/family.hpp"

namespace obm::pd {

struct LpsBondWeights {
  std::vector<double> dilatation;  // ω_ij V_ij per directed bond
  std::vector<double> deviatoric;  // σ_ij V_ij per directed bond
};

// What the correction did, for the log.
struct PositionAwareSummary {
  double largest_dilatation_change = 0;  // max over bonds |ω_ij / ω⁰_ij − 1|
  double largest_deviatoric_change = 0;  // the same for σ
  size_t negative_deviatoric_bonds = 0;  // σ_ij < 0: the energy may lose convexity there
};

// Plain LPS's weights, 3 ω V/m_i and 15 ω V/(2 m_i).
LpsBondWeights plainLpsWeights(const Family& family);

// The position-aware weights. Throws NumericalError naming the first point
// whose family is too flat to carry the six constraints (its moment matrix
// singular), as a family in a body thinner than a layer would be.
LpsBondWeights positionAwareWeights(const PointCloud& points, const Family& family, double horizon,
                                    PositionAwareSummary* summary = nullptr);

}  // namespace obm::pd
