#include "obm/fe/element.hpp"

#include <cmath>

#include "obm/errors.hpp"

namespace obm::fe {
namespace {

// gmsh's reference hexahedron [-1,1]³, node order of its 8-node hexahedron.
constexpr double kHexNodes[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                                    {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};

Eigen::MatrixXd strainDisplacement(const Eigen::MatrixXd& dN_dx) {
  const int n = static_cast<int>(dN_dx.rows());
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(6, 3 * n);
  for (int a = 0; a < n; ++a) {
    double gx = dN_dx(a, 0), gy = dN_dx(a, 1), gz = dN_dx(a, 2);
    B(0, 3 * a) = gx;
    B(1, 3 * a + 1) = gy;
    B(2, 3 * a + 2) = gz;
    B(3, 3 * a + 1) = gz;
    B(3, 3 * a + 2) = gy;
    B(4, 3 * a) = gz;
    B(4, 3 * a + 2) = gx;
    B(5, 3 * a) = gy;
    B(5, 3 * a + 1) = gx;
  }
  return B;
}

}  // namespace

Matrix6 elasticityMatrix(const Material& m) {
  const double lambda = m.lambda, mu = m.shear_modulus;
  Matrix6 D = Matrix6::Zero();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) D(i, j) = lambda;
    D(i, i) = lambda + 2 * mu;
    D(3 + i, 3 + i) = mu;
  }
  return D;
}

Eigen::VectorXd shapeValues(ElementType type, const Eigen::Vector3d& xi) {
  if (type == ElementType::kTet4) {
    Eigen::VectorXd N(4);
    N << 1 - xi.sum(), xi(0), xi(1), xi(2);
    return N;
  }
  Eigen::VectorXd N(8);
  for (int a = 0; a < 8; ++a)
    N(a) = 0.125 * (1 + kHexNodes[a][0] * xi(0)) * (1 + kHexNodes[a][1] * xi(1)) *
           (1 + kHexNodes[a][2] * xi(2));
  return N;
}

Eigen::MatrixXd shapeGradients(ElementType type, const Eigen::Vector3d& xi) {
  if (type == ElementType::kTet4) {
    Eigen::MatrixXd G(4, 3);
    G << -1, -1, -1, 1, 0, 0, 0, 1, 0, 0, 0, 1;
    return G;
  }
  Eigen::MatrixXd G(8, 3);
  for (int a = 0; a < 8; ++a) {
    const double* p = kHexNodes[a];
    double fx = 1 + p[0] * xi(0), fy = 1 + p[1] * xi(1), fz = 1 + p[2] * xi(2);
    G(a, 0) = 0.125 * p[0] * fy * fz;
    G(a, 1) = 0.125 * fx * p[1] * fz;
    G(a, 2) = 0.125 * fx * fy * p[2];
  }
  return G;
}

Eigen::MatrixXd elementCoordinates(const Mesh& mesh, size_t e) {
  const int n = nodesPerElement(mesh.type);
  Eigen::MatrixXd X(3, n);
  for (int a = 0; a < n; ++a)
    for (int k = 0; k < 3; ++k) X(k, a) = mesh.nodes[mesh.element(e)[a]][k];
  return X;
}

QuadratureRule volumeRule(ElementType type, int order) {
  QuadratureRule rule;
  if (type == ElementType::kTet4) {
    if (order <= 1) {
      rule.points.push_back(Eigen::Vector3d::Constant(0.25));
      rule.weights.push_back(1.0 / 6.0);
    } else {
      const double a = 0.5854101966249685, b = 0.1381966011250105;
      rule.points = {{b, b, b}, {a, b, b}, {b, a, b}, {b, b, a}};
      rule.weights.assign(4, 1.0 / 24.0);
    }
    return rule;
  }
  std::vector<double> x, w;
  if (order <= 1) {
    x = {0.0};
    w = {2.0};
  } else if (order == 2) {
    x = {-1 / std::sqrt(3.0), 1 / std::sqrt(3.0)};
    w = {1.0, 1.0};
  } else {
    x = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)};
    w = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  }
  for (size_t i = 0; i < x.size(); ++i)
    for (size_t j = 0; j < x.size(); ++j)
      for (size_t k = 0; k < x.size(); ++k) {
        rule.points.push_back({x[i], x[j], x[k]});
        rule.weights.push_back(w[i] * w[j] * w[k]);
      }
  return rule;
}

double elementVolume(const Mesh& mesh, size_t e) {
  Eigen::MatrixXd X = elementCoordinates(mesh, e);
  QuadratureRule rule = volumeRule(mesh.type, mesh.type == ElementType::kTet4 ? 1 : 2);
  double volume = 0;
  for (size_t q = 0; q < rule.points.size(); ++q)
    volume += rule.weights[q] * (X * shapeGradients(mesh.type, rule.points[q])).determinant();
  return volume;
}

ElementMatrix elementStiffness(const Eigen::MatrixXd& X, ElementType type, const Matrix6& D,
                               int order) {
  const int n = static_cast<int>(X.cols());
  ElementMatrix K = ElementMatrix::Zero(3 * n, 3 * n);
  QuadratureRule rule = volumeRule(type, order);
  for (size_t q = 0; q < rule.points.size(); ++q) {
    Eigen::MatrixXd G = shapeGradients(type, rule.points[q]);
    Eigen::Matrix3d J = X * G;  // J_kj = ∂x_k/∂ξ_j
    double det = J.determinant();
    if (!(det > 0))
      throw NumericalError("element with non-positive Jacobian determinant " + std::to_string(det) +
                           " (inverted or degenerate element)");
    Eigen::MatrixXd dN_dx = G * J.inverse();
    Eigen::MatrixXd B = strainDisplacement(dN_dx);
    K.noalias() += (rule.weights[q] * det) * B.transpose() * D * B;
  }
  return K;
}

ElementMatrix tetStiffnessClosedForm(const Eigen::MatrixXd& X, const Matrix6& D) {
  // Barycentric coordinates λ = A⁻¹ [1; x]: their gradients are the columns
  // 1..3 of A⁻¹, constant on the element; V = det(A) / 6.
  Eigen::Matrix4d A;
  A.row(0).setOnes();
  A.bottomRows(3) = X;
  Eigen::Matrix4d Ainv = A.inverse();
  Eigen::MatrixXd dN_dx = Ainv.rightCols(3);
  Eigen::MatrixXd B = strainDisplacement(dN_dx);
  return (std::abs(A.determinant()) / 6.0) * B.transpose() * D * B;
}

Eigen::Matrix<double, 6, 1> elementStrain(const Eigen::MatrixXd& X, ElementType type,
                                          const Eigen::VectorXd& u_e, const Eigen::Vector3d& xi) {
  Eigen::MatrixXd G = shapeGradients(type, xi);
  Eigen::Matrix3d J = X * G;
  return strainDisplacement(G * J.inverse()) * u_e;
}

Eigen::Vector3d referenceCentroid(ElementType type) {
  return type == ElementType::kTet4 ? Eigen::Vector3d::Constant(0.25) : Eigen::Vector3d::Zero();
}

LocalPoint inverseMap(const Eigen::MatrixXd& X, ElementType type, const Eigen::Vector3d& x) {
  LocalPoint p;
  if (type == ElementType::kTet4) {
    Eigen::Matrix3d J = X.rightCols(3).colwise() - X.col(0);
    p.xi = J.lu().solve(x - X.col(0));
    p.outside = std::max({-p.xi(0), -p.xi(1), -p.xi(2), p.xi.sum() - 1});
    return p;
  }
  // Newton on x(ξ) = X N(ξ); the map is trilinear, so a few steps suffice
  // for points in or near the element.
  p.xi.setZero();
  p.converged = false;
  for (int it = 0; it < 30; ++it) {
    Eigen::Vector3d r = X * shapeValues(type, p.xi) - x;
    Eigen::Matrix3d J = X * shapeGradients(type, p.xi);
    Eigen::Vector3d step = J.lu().solve(r);
    p.xi -= step;
    if (!p.xi.allFinite() || p.xi.cwiseAbs().maxCoeff() > 10) break;
    if (step.norm() < 1e-12) {
      p.converged = true;
      break;
    }
  }
  p.outside = p.converged ? p.xi.cwiseAbs().maxCoeff() - 1 : 1e300;
  return p;
}

}  // namespace obm::fe
