#pragma once
// P1 tetrahedra and Q1 hexahedra for the Navier–Cauchy equation (paper eq. 7):
// σ = λ tr(ε) I + 2 μ ε, K_e = ∫_e Bᵀ D B. Voigt order xx, yy, zz, yz, xz, xy
// with engineering shear strains.
#include <Eigen/Dense>
#include <array>

#include "obm/fe/mesh.hpp"
#include "obm/material.hpp"

namespace obm::fe {

using Matrix6 = Eigen::Matrix<double, 6, 6>;
using ElementMatrix = Eigen::MatrixXd;

Matrix6 elasticityMatrix(const Material& material);

// Shape functions N_a(ξ) and reference gradients dN_a/dξ (rows a, columns ξ).
Eigen::VectorXd shapeValues(ElementType type, const Eigen::Vector3d& xi);
Eigen::MatrixXd shapeGradients(ElementType type, const Eigen::Vector3d& xi);

// Node coordinates of element e as columns (3 × n).
Eigen::MatrixXd elementCoordinates(const Mesh& mesh, size_t e);
double elementVolume(const Mesh& mesh, size_t e);

// Gauss rule on the reference element: order is points per direction for
// hexahedra (1, 2 or 3); for tetrahedra 1 (centroid) or 4 (degree 2).
struct QuadratureRule {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> weights;
};
QuadratureRule volumeRule(ElementType type, int order);

// K_e by isoparametric quadrature (the production path: order 2 for Q1, 1 for P1).
ElementMatrix elementStiffness(const Eigen::MatrixXd& coords, ElementType type, const Matrix6& D,
                               int order);
// P1 closed form K_e = V Bᵀ D B with B from the inverse of the barycentric map:
// a second computation that tests the quadrature path.
ElementMatrix tetStiffnessClosedForm(const Eigen::MatrixXd& coords, const Matrix6& D);

// Strain (Voigt) at reference point xi for element displacements u_e (3n, node-major).
Eigen::Matrix<double, 6, 1> elementStrain(const Eigen::MatrixXd& coords, ElementType type,
                                          const Eigen::VectorXd& u_e, const Eigen::Vector3d& xi);
Eigen::Vector3d referenceCentroid(ElementType type);

// Reference coordinates of physical point x in the element (barycentric solve
// for P1, Newton on the isoparametric map for Q1), and how far outside the
// reference element they lie (≤ 0 inside).
struct LocalPoint {
  Eigen::Vector3d xi;
  double outside = 0;
  bool converged = true;
};
LocalPoint inverseMap(const Eigen::MatrixXd& coords, ElementType type, const Eigen::Vector3d& x);

}  // namespace obm::fe
