#include "obm/fe/element.hpp"

#include <cmath>

#include "obm/errors.hpp"

namespace obm::fe {
namespace {

template <class E>
Coordinates<E> fixedCoordinates(const Eigen::MatrixXd& X) {
  if (X.rows() != 3 || X.cols() != E::kNodes)
    throw std::invalid_argument(std::string(E::kName) + " needs 3 x " + std::to_string(E::kNodes) +
                                " node coordinates, got " + std::to_string(X.rows()) + " x " +
                                std::to_string(X.cols()));
  return X;
}

template <class E>
ElementInfo makeInfo() {
  return {E::kType, E::kName, E::kNodes, E::kGmshType, E::Face::kGmshType, E::Face::kNodes, E::kXdmfTopology};
}

}  // namespace

QuadratureRule gaussHexRule(int order) {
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
  QuadratureRule rule;
  for (size_t i = 0; i < x.size(); ++i)
    for (size_t j = 0; j < x.size(); ++j)
      for (size_t k = 0; k < x.size(); ++k) {
        rule.points.push_back({x[i], x[j], x[k]});
        rule.weights.push_back(w[i] * w[j] * w[k]);
      }
  return rule;
}

namespace {
// Gauss–Legendre nodes and weights on [0, 1] with n = 1..4 points.
void gaussOnUnitInterval(int n, std::vector<double>& x, std::vector<double>& w) {
  std::vector<double> t, v;
  switch (n) {
    case 1: t = {0.0}; v = {2.0}; break;
    case 2: t = {-1 / std::sqrt(3.0), 1 / std::sqrt(3.0)}; v = {1.0, 1.0}; break;
    case 3: t = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)}; v = {5.0 / 9, 8.0 / 9, 5.0 / 9}; break;
    default: {
      const double r = std::sqrt(6.0 / 5.0), a = std::sqrt(3.0 / 7.0 - 2.0 / 7.0 * r),
                   b = std::sqrt(3.0 / 7.0 + 2.0 / 7.0 * r);
      const double wa = (18 + std::sqrt(30.0)) / 36, wb = (18 - std::sqrt(30.0)) / 36;
      t = {-b, -a, a, b};
      v = {wb, wa, wa, wb};
    }
  }
  x.clear();
  w.clear();
  for (size_t i = 0; i < t.size(); ++i) {
    x.push_back(0.5 * (1 + t[i]));
    w.push_back(0.5 * v[i]);
  }
}
}  // namespace

QuadratureRule tetRule(int order) {
  QuadratureRule rule;
  if (order <= 1) {
    rule.points.push_back(Eigen::Vector3d::Constant(0.25));
    rule.weights.push_back(1.0 / 6.0);
  } else if (order == 2) {
    const double a = 0.5854101966249685, b = 0.1381966011250105;
    rule.points = {{b, b, b}, {a, b, b}, {b, a, b}, {b, b, a}};
    rule.weights.assign(4, 1.0 / 24.0);
  } else {
    // The unit cube collapsed onto the simplex, ξ = u, η = (1 - u) v,
    // ζ = (1 - u)(1 - v) w, with Jacobian (1 - u)² (1 - v): n Gauss points
    // per direction integrate degree 2n - 3 exactly (the Jacobian takes two).
    std::vector<double> x, w;
    gaussOnUnitInterval(order, x, w);
    for (size_t i = 0; i < x.size(); ++i)
      for (size_t j = 0; j < x.size(); ++j)
        for (size_t k = 0; k < x.size(); ++k) {
          const double u = x[i], v = x[j], s = x[k];
          rule.points.push_back({u, (1 - u) * v, (1 - u) * (1 - v) * s});
          rule.weights.push_back(w[i] * w[j] * w[k] * (1 - u) * (1 - u) * (1 - v));
        }
  }
  return rule;
}

const ElementInfo& elementInfo(ElementType type) {
  return *withElement(type, [](auto element) -> const ElementInfo* {
    static const ElementInfo info = makeInfo<decltype(element)>();
    return &info;
  });
}

std::optional<ElementType> elementTypeFromGmsh(int gmsh_type) {
  return [&]<class... E>(std::tuple<E...>*) -> std::optional<ElementType> {
    std::optional<ElementType> found;
    ((gmsh_type == E::kGmshType ? (found = E::kType, true) : false) || ...);
    return found;
  }(static_cast<ElementTypes*>(nullptr));
}

std::string supportedElementList() {
  return []<class... E>(std::tuple<E...>*) {
    std::string list;
    ((list += (list.empty() ? "" : ", ") + std::string(E::kName) + " (gmsh type " +
              std::to_string(E::kGmshType) + ")"),
     ...);
    return list;
  }(static_cast<ElementTypes*>(nullptr));
}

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
  return withElement(type, [&](auto element) -> Eigen::VectorXd { return decltype(element)::shapeValues(xi); });
}

Eigen::MatrixXd shapeGradients(ElementType type, const Eigen::Vector3d& xi) {
  return withElement(type, [&](auto element) -> Eigen::MatrixXd { return decltype(element)::shapeGradients(xi); });
}

Eigen::Vector3d referenceCentroid(ElementType type) {
  return withElement(type, [](auto element) { return decltype(element)::referenceCentroid(); });
}

QuadratureRule volumeRule(ElementType type, int order) {
  return withElement(type, [&](auto element) { return decltype(element)::rule(order); });
}

ElementMatrix elementStiffness(const Eigen::MatrixXd& X, ElementType type, const Matrix6& D, int order) {
  return withElement(type, [&](auto element) -> ElementMatrix {
    using E = decltype(element);
    StiffnessMatrix<E> K;
    StrainDisplacement<E> B;
    elementStiffness<E>(fixedCoordinates<E>(X), ShapeRule<E>(order), D, K, B);
    return K;
  });
}

ElementMatrix tetStiffnessClosedForm(const Eigen::MatrixXd& X, const Matrix6& D) {
  // Barycentric coordinates λ = A⁻¹ [1; x]: their gradients are the columns
  // 1..3 of A⁻¹, constant on the element; V = det(A) / 6.
  Eigen::Matrix4d A;
  A.row(0).setOnes();
  A.bottomRows(3) = fixedCoordinates<Tet4>(X);
  const Eigen::Matrix4d Ainv = A.inverse();
  const Tet4::Gradients dN_dx = Ainv.rightCols(3);
  StrainDisplacement<Tet4> B;
  strainDisplacement<Tet4::kNodes>(dN_dx, B);
  return (std::abs(A.determinant()) / 6.0) * B.transpose() * D * B;
}

Vector6 elementStrain(const Eigen::MatrixXd& X, ElementType type, const Eigen::VectorXd& u_e,
                      const Eigen::Vector3d& xi) {
  return withElement(type, [&](auto element) {
    using E = decltype(element);
    if (u_e.size() != 3 * E::kNodes)
      throw std::invalid_argument(std::string(E::kName) + " needs " + std::to_string(3 * E::kNodes) +
                                  " nodal displacements, got " + std::to_string(u_e.size()));
    return elementStrain<E>(fixedCoordinates<E>(X), NodalVector<E>(u_e), xi);
  });
}

LocalPoint inverseMap(const Eigen::MatrixXd& X, ElementType type, const Eigen::Vector3d& x) {
  return withElement(type, [&](auto element) {
    using E = decltype(element);
    return inverseMap<E>(fixedCoordinates<E>(X), x);
  });
}

}  // namespace obm::fe
