#pragma once
// The linearized LPS stiffness (docs/design.md §2): K = ∂²E/∂u² with rows scaled by
// V_i (forces), in product form K = Bᵀ W_b B + Dᵀ W_θ D. Applied matrix-free
// from the families, or assembled (rows of selected points only) for CHOLMOD.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

#include "obm/pd/family.hpp"
#include "obm/pd/position_aware.hpp"

namespace obm::pd {

// K applied without a matrix: the bond loop (LpsOperator) or, on a lattice,
// FFT convolutions with a sparse exact correction (LatticeLpsOperator).
class StiffnessOperator {
 public:
  virtual ~StiffnessOperator() = default;
  // y = K u, both 3N interleaved; y is resized (no allocation when it has the size).
  virtual void applyInto(const Eigen::VectorXd& u, Eigen::VectorXd& y) const = 0;
  Eigen::VectorXd apply(const Eigen::VectorXd& u) const {
    Eigen::VectorXd y;
    applyInto(u, y);
    return y;
  }
  // θ_i = (3/m_i) Σ ω_ij (ξ·η) V_ij (docs/design.md §2).
  virtual Eigen::VectorXd dilatation(const Eigen::VectorXd& u) const = 0;
  // 3×3 diagonal blocks K_ii, for block-Jacobi preconditioning.
  virtual std::vector<Eigen::Matrix3d> diagonalBlocks() const = 0;
  // Weighted volume m_i = Σ ω_ij |ξ_ij|² V_ij (0 for a point without bonds).
  double weightedVolume(size_t i) const { return inverse_m_[i] > 0 ? 1.0 / inverse_m_[i] : 0.0; }

 protected:
  std::vector<double> inverse_m_;  // 1/m_i, 0 for a point without bonds
};

class LpsOperator : public StiffnessOperator {
 public:
  using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

  // Plain LPS. With `weights` (per directed bond, obm/pd/position_aware.hpp),
  // the general energy of their influence functions: its deviatoric part no
  // longer follows from θ, so K gains a second point functional
  // φ_i = Σ σ_ij ξ·η V_ij coupled to θ_i (docs/design.md §2.12).
  LpsOperator(const PointCloud& points, const Family& family, const Material& material,
              const LpsBondWeights* weights = nullptr);

  // y = K u in gather form: each point sums over its own bonds (the reverse
  // bond gives ∂θ_j/∂u_i), so the loop runs on all OpenMP threads race-free.
  void applyInto(const Eigen::VectorXd& u, Eigen::VectorXd& y) const override;
  Eigen::VectorXd dilatation(const Eigen::VectorXd& u) const override;
  // The two halves of applyInto() for the first `rows` points only (a rank's
  // owned points, docs/parallel.md): θ_i from u, then (K u)_i from u and
  // θ of i and its neighbours. θ and y keep their sizes beyond `rows`.
  void dilatationRows(const Eigen::VectorXd& u, size_t rows, Eigen::VectorXd& theta) const;
  // Plain LPS only (the distributed path refuses corrected weights).
  void applyRows(const Eigen::VectorXd& u, const Eigen::VectorXd& theta, size_t rows, Eigen::VectorXd& y) const;
  // L_i from the force formula of docs/design.md §2 / paper eq. (5), a direct loop over
  // bonds, independent of apply(): K u = −V_i L_i. Used to check assembly.
  Eigen::VectorXd forceDensityByBondLoop(const Eigen::VectorXd& u) const;
  // E(u) = Σ_i V_i W_i from the energy's definition (the weights the operator
  // was built with, plain LPS's when none were given), independent of the
  // product form: ½ uᵀ K u must equal it.
  double energyByDefinition(const Eigen::VectorXd& u) const;
  // Built with position-aware (or other non-plain) weights.
  bool corrected() const { return !phi_self_.empty(); }
  // Rows of K for the points with row_mask[i] != 0, all columns (3N × 3N,
  // other rows empty). The dilatation part couples points up to 2δ apart.
  RowMatrix assemble(const std::vector<char>& row_mask) const;
  std::vector<Eigen::Matrix3d> diagonalBlocks() const override;

 private:
  // y = K u with the second functional φ (corrected weights).
  void applyCorrected(const Eigen::VectorXd& u, Eigen::VectorXd& y) const;
  // Σ_j c_b·u_j + self_i·u_i per point: θ (theta_*) or φ (phi_*).
  void contractRows(const std::vector<Vec3>& coefficient, const std::vector<Vec3>& self, const Eigen::VectorXd& u,
                    size_t rows, Eigen::VectorXd& out) const;
  void buildCorrected(const LpsBondWeights& weights, double bulk_modulus);

  const PointCloud& points_;
  const Family& family_;
  double dilatation_modulus_;      // 3K − 5G (negative for ν < 1/4)
  double shear_modulus_;           // G
  std::vector<double> bond_stiffness_;  // 15G V_i ω V_ij (1/m_i + 1/m_j), per directed bond
  std::vector<Vec3> bond_unit_;         // ξ/|ξ|
  std::vector<Vec3> theta_coefficient_;  // ∂θ_i/∂u_j = (3/m_i) ω V_ij ξ, per bond
  std::vector<Vec3> theta_self_;         // ∂θ_i/∂u_i = −Σ_j of the above
  std::vector<double> theta_weight_;     // W_θ = (3K − 5G) V_i / 3; corrected: V_i (K + 2G s_i/9)
  // Corrected weights only (empty for plain LPS): φ's coefficients, the
  // θ–φ coupling −2G V_i/3 (the point energy is ½ W_θ θ² + W_θφ θ φ), and the
  // weights themselves for energyByDefinition().
  std::vector<Vec3> phi_coefficient_, phi_self_;
  std::vector<double> theta_phi_weight_;
  LpsBondWeights weights_;
  std::vector<int64_t> reverse_;  // bond j→i for each bond i→j
};

}  // namespace obm::pd
