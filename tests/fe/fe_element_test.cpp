// Element stiffness matrices checked against a second computation.
#include <gtest/gtest.h>

#include "obm/fe/element.hpp"

using namespace obm::fe;

namespace {

obm::Material steel() { return obm::Material::fromLame(109.62, 73.08); }

// An affinely distorted hexahedron: for it the Q1 integrand is a polynomial
// of degree ≤ 2 per direction, so 2×2×2 Gauss is exact and 3×3×3 must agree.
Eigen::MatrixXd affineHex() {
  const double ref[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                            {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  Eigen::Matrix3d A;
  A << 1.3, 0.2, -0.1, 0.1, 0.9, 0.3, -0.2, 0.1, 1.1;
  Eigen::Vector3d shift(0.5, -1.0, 2.0);
  Eigen::MatrixXd X(3, 8);
  for (int a = 0; a < 8; ++a) X.col(a) = A * Eigen::Vector3d(ref[a][0], ref[a][1], ref[a][2]) + shift;
  return X;
}

}  // namespace

TEST(FeElement, HexStiffnessGauss3MatchesGauss2OnAffineElement) {
  Matrix6 D = elasticityMatrix(steel());
  Eigen::MatrixXd X = affineHex();
  ElementMatrix k2 = elementStiffness(X, ElementType::kHex8, D, 2);
  ElementMatrix k3 = elementStiffness(X, ElementType::kHex8, D, 3);
  double diff = (k2 - k3).norm() / k3.norm();
  std::cout << "Q1 |K(2x2x2) - K(3x3x3)| / |K| = " << diff << "\n";
  EXPECT_LT(diff, 1e-13);
  EXPECT_LT((k2 - k2.transpose()).norm(), 1e-12 * k2.norm());
  // One-point quadrature under-integrates (hourglass modes): the test can fail.
  ElementMatrix k1 = elementStiffness(X, ElementType::kHex8, D, 1);
  EXPECT_GT((k1 - k3).norm() / k3.norm(), 1e-3);
}

TEST(FeElement, HexRigidMotionsAreInTheNullSpace) {
  Matrix6 D = elasticityMatrix(steel());
  Eigen::MatrixXd X = affineHex();
  ElementMatrix k = elementStiffness(X, ElementType::kHex8, D, 2);
  for (int mode = 0; mode < 6; ++mode) {
    Eigen::VectorXd r(24);
    for (int a = 0; a < 8; ++a) {
      Eigen::Vector3d v = mode < 3 ? Eigen::Vector3d::Unit(mode).eval()
                                   : Eigen::Vector3d::Unit(mode - 3).cross(Eigen::Vector3d(X.col(a))).eval();
      r.segment<3>(3 * a) = v;
    }
    EXPECT_LT((k * r).norm(), 1e-12 * k.norm() * r.norm()) << "mode " << mode;
  }
}

TEST(FeElement, TetClosedFormMatchesQuadrature) {
  Matrix6 D = elasticityMatrix(steel());
  Eigen::MatrixXd X(3, 4);
  X << 0.1, 1.2, 0.3, 0.2, -0.1, 0.2, 0.9, 0.1, 0.0, 0.1, 0.2, 1.3;
  ElementMatrix closed = tetStiffnessClosedForm(X, D);
  ElementMatrix one = elementStiffness(X, ElementType::kTet4, D, 1);
  ElementMatrix four = elementStiffness(X, ElementType::kTet4, D, 2);
  double d1 = (closed - one).norm() / closed.norm(), d4 = (closed - four).norm() / closed.norm();
  std::cout << "P1 closed form vs 1-point: " << d1 << ", vs 4-point: " << d4 << "\n";
  EXPECT_LT(d1, 1e-13);
  EXPECT_LT(d4, 1e-13);
}

TEST(FeElement, InverseMapRecoversReferencePoint) {
  Eigen::MatrixXd X = affineHex();
  // Make it non-affine so that Newton has work to do.
  X(0, 6) += 0.2;
  X(2, 6) -= 0.1;
  Eigen::Vector3d xi(0.3, -0.7, 0.55);
  Eigen::Vector3d x = X * shapeValues(ElementType::kHex8, xi);
  LocalPoint p = inverseMap(X, ElementType::kHex8, x);
  EXPECT_TRUE(p.converged);
  EXPECT_LT((p.xi - xi).norm(), 1e-12);
  EXPECT_LT(p.outside, 0);
}
