#pragma once
// The LPS stiffness K on a regular lattice by FFT convolution (solver =
// "lattice_fft"). For a point whose family is the whole stencil ("full") the
// rows of K are correlations with fixed kernels of the lattice offset ξ:
//   θ_i  = (3/m₀) Σ_ξ g(ξ)·u(x_i+ξ),                        g = w ξ
//   y_i  = −Σ_ξ β(ξ) q(x_i+ξ) − Σ_ξ g(ξ) t(x_i+ξ) + D_i u_i,   β = 15 G V w ξ⊗ξ/|ξ|²
// with q_j = (1/m₀ + 1/m_j) u_j, t_j = (3K − 5G) V θ_j / m_j and
// D_i = Σ_ξ β(ξ)(1/m₀ + 1/m_{i+ξ}) (stored per point). Every other point (near
// a surface, a hole, a bond filter) gets its θ and its row of K from its own
// bonds, the only bonds stored. The result is the bond loop's K to round-off.
// Eleven real FFTs per product; the grids are the lattice's own (no padding is
// needed: a full point's stencil never leaves the body, so no wrap-around
// reaches the rows that use the convolution).
#include <Eigen/Core>
#include <array>
#include <memory>
#include <vector>

#include "obm/pd/lattice.hpp"
#include "obm/pd/lps_operator.hpp"

namespace obm::pd {

class LatticeLpsOperator : public StiffnessOperator {
 public:
  // Throws Error when the cloud carries no lattice or its volumes are not h³,
  // ConfigError for a bond filter that cuts no bond, NumericalError for
  // points that cannot carry load (checkLoadCarrying).
  LatticeLpsOperator(const PointCloud& points, const Settings& settings);
  // Alike in shape to DistributedLpsOperator's: both declare the StiffnessOperator interface they implement.
  ~LatticeLpsOperator() override;
  LatticeLpsOperator(const LatticeLpsOperator&) = delete;
  LatticeLpsOperator& operator=(const LatticeLpsOperator&) = delete;

  // Bond failure: the points of the bonds of `broken` (i < j, all broken so
  // far or only the new ones) lose their full stencil and take their rows
  // from their remaining bonds; every m stays as built (docs/design.md §2.13),
  // so the full points' D_i and the kernels are unchanged.
  void removeBonds(const BondList& broken);

  // Not reentrant: the FFT work grids are members.
  void applyInto(const Eigen::VectorXd& u, Eigen::VectorXd& y) const override;
  Eigen::VectorXd dilatation(const Eigen::VectorXd& u) const override;
  std::vector<Eigen::Matrix3d> diagonalBlocks() const override;

  // Builds the preconditioner of lattice_fft CG for the rows `rows` (the free
  // points); precondition() then applies it: z ≈ K_FF⁻¹ r, where r and z hold
  // 3 values per entry of `rows` (point indices).
  void buildPreconditioner(PreconditionerKind kind, const std::vector<size_t>& rows);
  void precondition(const Eigen::VectorXd& r, const std::vector<size_t>& rows, Eigen::VectorXd& z) const;

  // The two kinds. Circulant: z = R C⁻¹ Rᵀ r for the periodic bulk operator C
  // on a padded FFT grid, shifted to be positive definite.
  void buildCirculantPreconditioner();
  void circulantInverse(const Eigen::VectorXd& r, const std::vector<size_t>& rows, Eigen::VectorXd& z) const;

  // The reflected preconditioner for the rows `rows` (the free points): per
  // component, the inverse of the bulk operator's diagonal part on the
  // lattice's box, each face reflected evenly (free) or oddly (its outer
  // layer mostly not in `rows`), by FFTW's cosine and sine transforms.
  void buildReflectedPreconditioner(const std::vector<size_t>& rows);
  void reflectedInverse(const Eigen::VectorXd& r, const std::vector<size_t>& rows, Eigen::VectorXd& z) const;


  // The stored bonds (full points have empty ranges; no weights: they are
  // the stencil's), m for every point.
  const Family& boundaryFamily() const { return families_.family; }
  const Stencil& stencil() const { return stencil_; }
  size_t fullCount() const { return families_.full_count; }
  // Bonds of point i (the stencil's size for a full point).
  size_t bondCount(size_t i) const;
  // Calls f(j) for every neighbour j of point i.
  template <class F>
  void forEachNeighbour(size_t i, F&& f) const;
  const std::array<long long, 3>& gridSize() const { return grid_; }

 private:
  struct Fft;
  // θ on all points: by convolution at full points, by their bonds elsewhere.
  void dilatationInto(const Eigen::VectorXd& u, Eigen::VectorXd& theta) const;
  // β̂ (6 components) and Im ĝ (3) on the grid of f.
  void computeKernelSpectra(Fft& f) const;
  void buildKernels();
  int32_t neighbourAt(size_t i, size_t q) const { return sites_.neighbour(i, stencil_.offset[q]); }

  const PointCloud& points_;
  Settings settings_;  // its bond filters, for families rebuilt without broken bonds
  BondList broken_;    // every bond removed so far
  Stencil stencil_;
  LatticeSites sites_;
  LatticeFamilies families_;
  double shear_modulus_ = 0, dilatation_modulus_ = 0, volume_ = 0;
  std::array<long long, 3> grid_{};
  std::vector<std::array<double, 6>> diagonal_;  // D_i (xx yy zz xy xz yz), full points
  // Each point's cell in the operator's and the preconditioner's grid.
  std::vector<uint32_t> gridIndices(const Fft& f) const;
  std::vector<uint32_t> grid_index_, preconditioner_index_;
  std::unique_ptr<Fft> fft_;                 // the operator's grids: the lattice's own size
  std::unique_ptr<Fft> preconditioner_fft_;  // padded grid of the circulant preconditioner
  struct Reflected;
  std::unique_ptr<Reflected> reflected_;
  mutable Eigen::VectorXd theta_, t_;        // work vectors of apply
  // Per stencil entry, for the rows computed from bonds: ξ/|ξ|, 15 G V w, w ξ.
  std::vector<Vec3> unit_, dilatation_kernel_;
  std::vector<double> bond_kernel_;
};

template <class F>
void LatticeLpsOperator::forEachNeighbour(size_t i, F&& f) const {
  const Family& family = families_.family;
  if (families_.full[i]) {
    for (size_t q = 0; q < stencil_.size(); ++q) f(size_t(neighbourAt(i, q)));
  } else {
    for (int64_t b = family.begin(i); b < family.end(i); ++b) f(size_t(family.neighbours[b]));
  }
}

}  // namespace obm::pd
