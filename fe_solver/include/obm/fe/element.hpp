#pragma once
// Finite elements for the Navier–Cauchy equation (paper eq. 7):
// σ = λ tr(ε) I + 2 μ ε, K_e = ∫_e Bᵀ D B. Voigt order xx, yy, zz, yz, xz, xy
// with engineering shear strains.
//
// Every element type is one traits struct (Tet4, Hex8 below) listed in
// ElementTypes: node count, boundary faces, gmsh and XDMF names, quadrature
// orders, shape functions and the reference centroid. Everything else (mesh
// extraction, boundary faces, assembly, tractions, strain recovery, point
// location, output) is written once against the traits and reaches the right
// type through withElement(). Adding an element type is adding its traits
// struct (and its face's, if new) to the lists below.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "obm/errors.hpp"
#include "obm/material.hpp"

namespace obm::fe {

enum class ElementType { kTet4, kHex8 };

// ---------------------------------------------------------------------------
// Face elements: the boundary faces of the volume elements, with their own
// shape functions (reference coordinates s ∈ ℝ²) and one quadrature rule for
// tractions.

template <int Points>
struct FaceRule {
  std::array<Eigen::Vector2d, Points> points;
  std::array<double, Points> weights;
};

// Three-node triangle on {s, t ≥ 0, s + t ≤ 1}.
struct Tri3 {
  static constexpr int kNodes = 3;
  static constexpr int kGmshType = 2;
  using Values = Eigen::Matrix<double, kNodes, 1>;
  using Gradients = Eigen::Matrix<double, kNodes, 2>;
  static Values shapeValues(const Eigen::Vector2d& s) {
    return Values(1 - s(0) - s(1), s(0), s(1));
  }
  static Gradients shapeGradients(const Eigen::Vector2d&) {
    return (Gradients() << -1, -1, 1, 0, 0, 1).finished();
  }
  // 3 points, exact for quadratics.
  static constexpr int kRulePoints = 3;
  static FaceRule<kRulePoints> rule() {
    return {{Eigen::Vector2d(1.0 / 6, 1.0 / 6), Eigen::Vector2d(2.0 / 3, 1.0 / 6),
             Eigen::Vector2d(1.0 / 6, 2.0 / 3)},
            {1.0 / 6, 1.0 / 6, 1.0 / 6}};
  }
};

// Four-node quadrangle on [-1,1]², nodes counter-clockwise.
struct Quad4 {
  static constexpr int kNodes = 4;
  static constexpr int kGmshType = 3;
  using Values = Eigen::Matrix<double, kNodes, 1>;
  using Gradients = Eigen::Matrix<double, kNodes, 2>;
  static Values shapeValues(const Eigen::Vector2d& p) {
    const double s = p(0), t = p(1);
    return Values(0.25 * (1 - s) * (1 - t), 0.25 * (1 + s) * (1 - t), 0.25 * (1 + s) * (1 + t),
                  0.25 * (1 - s) * (1 + t));
  }
  static Gradients shapeGradients(const Eigen::Vector2d& p) {
    const double s = p(0), t = p(1);
    Gradients G;
    G << -0.25 * (1 - t), -0.25 * (1 - s), 0.25 * (1 - t), -0.25 * (1 + s), 0.25 * (1 + t),
        0.25 * (1 + s), -0.25 * (1 + t), 0.25 * (1 - s);
    return G;
  }
  // 2×2 Gauss.
  static constexpr int kRulePoints = 4;
  static FaceRule<kRulePoints> rule() {
    const double g = 1 / std::sqrt(3.0);
    return {{Eigen::Vector2d(-g, -g), Eigen::Vector2d(-g, g), Eigen::Vector2d(g, -g),
             Eigen::Vector2d(g, g)},
            {1.0, 1.0, 1.0, 1.0}};
  }
};

// ---------------------------------------------------------------------------
// Volume elements. Each has:
//   kType, kName, kNodes, kGmshType, kXdmfTopology
//   Face, kFaces (local nodes of each face, ordered for the outward normal)
//   kStiffnessOrder, kLoadOrder: quadrature orders (see volumeRule)
//   kAffine: the isoparametric map is affine (one Newton step inverts it)
//   shapeValues(ξ), shapeGradients(ξ) (rows a, columns ξ), referenceCentroid(),
//   outside(ξ): how far ξ lies outside the reference element (≤ 0 inside)
//   rulePoints(order): the reference quadrature points and weights

struct QuadratureRule {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> weights;
};

// Tensor Gauss–Legendre rule on [-1,1]³ with `order` points per direction (1, 2 or 3).
QuadratureRule gaussHexRule(int order);
// On the reference tetrahedron: 1 (centroid) or, for order ≥ 2, 4 points (degree 2).
QuadratureRule tetRule(int order);

// P1 tetrahedron on the unit reference simplex.
struct Tet4 {
  static constexpr ElementType kType = ElementType::kTet4;
  static constexpr const char* kName = "P1 tetrahedron";
  static constexpr int kNodes = 4;
  static constexpr int kGmshType = 4;
  static constexpr const char* kXdmfTopology = "Tetrahedron";
  using Face = Tri3;
  static constexpr std::array<std::array<int, 3>, 4> kFaces = {
      {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}};
  static constexpr int kStiffnessOrder = 1;  // exact: B is constant
  static constexpr int kLoadOrder = 2;
  static constexpr bool kAffine = true;
  using Values = Eigen::Matrix<double, kNodes, 1>;
  using Gradients = Eigen::Matrix<double, kNodes, 3>;
  static Values shapeValues(const Eigen::Vector3d& xi) {
    return Values(1 - xi.sum(), xi(0), xi(1), xi(2));
  }
  static Gradients shapeGradients(const Eigen::Vector3d&) {
    return (Gradients() << -1, -1, -1, 1, 0, 0, 0, 1, 0, 0, 0, 1).finished();
  }
  static Eigen::Vector3d referenceCentroid() { return Eigen::Vector3d::Constant(0.25); }
  static double outside(const Eigen::Vector3d& xi) {
    return std::max({-xi(0), -xi(1), -xi(2), xi.sum() - 1});
  }
  static QuadratureRule rule(int order) { return tetRule(order); }
};

// Q1 hexahedron on [-1,1]³, gmsh's node order of its 8-node hexahedron.
struct Hex8 {
  static constexpr ElementType kType = ElementType::kHex8;
  static constexpr const char* kName = "Q1 hexahedron";
  static constexpr int kNodes = 8;
  static constexpr int kGmshType = 5;
  static constexpr const char* kXdmfTopology = "Hexahedron";
  using Face = Quad4;
  static constexpr std::array<std::array<int, 4>, 6> kFaces = {
      {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}}};
  static constexpr int kStiffnessOrder = 2;  // 2×2×2 Gauss: full integration
  static constexpr int kLoadOrder = 2;
  static constexpr bool kAffine = false;
  static constexpr double kNodeSigns[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                                              {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
  using Values = Eigen::Matrix<double, kNodes, 1>;
  using Gradients = Eigen::Matrix<double, kNodes, 3>;
  static Values shapeValues(const Eigen::Vector3d& xi) {
    Values N;
    for (int a = 0; a < kNodes; ++a)
      N(a) = 0.125 * (1 + kNodeSigns[a][0] * xi(0)) * (1 + kNodeSigns[a][1] * xi(1)) *
             (1 + kNodeSigns[a][2] * xi(2));
    return N;
  }
  static Gradients shapeGradients(const Eigen::Vector3d& xi) {
    Gradients G;
    for (int a = 0; a < kNodes; ++a) {
      const double* p = kNodeSigns[a];
      double fx = 1 + p[0] * xi(0), fy = 1 + p[1] * xi(1), fz = 1 + p[2] * xi(2);
      G(a, 0) = 0.125 * p[0] * fy * fz;
      G(a, 1) = 0.125 * fx * p[1] * fz;
      G(a, 2) = 0.125 * fx * fy * p[2];
    }
    return G;
  }
  static Eigen::Vector3d referenceCentroid() { return Eigen::Vector3d::Zero(); }
  static double outside(const Eigen::Vector3d& xi) { return xi.cwiseAbs().maxCoeff() - 1; }
  static QuadratureRule rule(int order) { return gaussHexRule(order); }
};

// Every element type; the position of each in the list is its ElementType value.
using ElementTypes = std::tuple<Tet4, Hex8>;

// Calls f(E{}) with the traits E of `type` (every E must give f's result the same type).
template <class F, size_t I = 0>
decltype(auto) withElement(ElementType type, F&& f) {
  using E = std::tuple_element_t<I, ElementTypes>;
  static_assert(static_cast<size_t>(E::kType) == I, "ElementTypes lists the types in ElementType order");
  if constexpr (I + 1 < std::tuple_size_v<ElementTypes>) {
    if (type != E::kType) return withElement<F, I + 1>(type, std::forward<F>(f));
  } else {
    if (type != E::kType) throw std::logic_error("element type missing from ElementTypes");
  }
  return f(E{});
}

// The traits as run-time values, for code that only needs numbers and names.
struct ElementInfo {
  ElementType type;
  const char* name;            // "P1 tetrahedron"
  int nodes;                   // per element
  int gmsh_type;               // gmsh element type code
  int gmsh_face_type;          // gmsh element type code of its faces
  int face_nodes;              // nodes per face
  const char* xdmf_topology;   // XDMF TopologyType
};
const ElementInfo& elementInfo(ElementType type);
// The element type whose gmsh code is `gmsh_type`, if any.
std::optional<ElementType> elementTypeFromGmsh(int gmsh_type);
// "P1 tetrahedron (gmsh type 4), Q1 hexahedron (gmsh type 5)"
std::string supportedElementList();

// ---------------------------------------------------------------------------
// Element kernels on fixed-size matrices.

using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Vector6 = Eigen::Matrix<double, 6, 1>;
template <class E>
using Coordinates = Eigen::Matrix<double, 3, E::kNodes>;  // node coordinates as columns
template <class E>
using NodalVector = Eigen::Matrix<double, 3 * E::kNodes, 1>;  // node-major, 3 per node
template <class E>
using StiffnessMatrix = Eigen::Matrix<double, 3 * E::kNodes, 3 * E::kNodes>;
template <class E>
using StrainDisplacement = Eigen::Matrix<double, 6, 3 * E::kNodes>;

Matrix6 elasticityMatrix(const Material& material);

// A volume rule with the shape functions evaluated at its points, built once
// per assembly and shared by every element.
template <class E>
struct ShapeRule {
  explicit ShapeRule(int order) {
    QuadratureRule rule = E::rule(order);
    weights = rule.weights;
    for (const Eigen::Vector3d& xi : rule.points) {
      values.push_back(E::shapeValues(xi));
      gradients.push_back(E::shapeGradients(xi));
    }
  }
  size_t size() const { return weights.size(); }
  std::vector<double> weights;
  std::vector<typename E::Values> values;
  std::vector<typename E::Gradients> gradients;
};

// B with rows ε (Voigt) and columns the nodal dofs, from dN/dx (rows a).
template <int N>
void strainDisplacement(const Eigen::Matrix<double, N, 3>& dN_dx, Eigen::Matrix<double, 6, 3 * N>& B) {
  B.setZero();
  for (int a = 0; a < N; ++a) {
    const double gx = dN_dx(a, 0), gy = dN_dx(a, 1), gz = dN_dx(a, 2);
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
}

// dN/dx = dN/dξ J⁻¹ with J = X dN/dξ; throws on a non-positive det J.
template <class E>
double physicalGradients(const Coordinates<E>& X, const typename E::Gradients& G,
                         typename E::Gradients& dN_dx) {
  const Eigen::Matrix3d J = X * G;  // J_kj = ∂x_k/∂ξ_j
  const double det = J.determinant();
  if (!(det > 0))
    throw NumericalError("element with non-positive Jacobian determinant " + std::to_string(det) +
                            " (inverted or degenerate element)");
  dN_dx.noalias() = G * J.inverse();
  return det;
}

// K_e by isoparametric quadrature into K (overwritten); B is scratch space.
template <class E>
void elementStiffness(const Coordinates<E>& X, const ShapeRule<E>& rule, const Matrix6& D,
                      StiffnessMatrix<E>& K, StrainDisplacement<E>& B) {
  typename E::Gradients dN_dx;
  Eigen::Matrix<double, 6, 3 * E::kNodes> DB;
  K.setZero();
  for (size_t q = 0; q < rule.size(); ++q) {
    const double det = physicalGradients<E>(X, rule.gradients[q], dN_dx);
    strainDisplacement<E::kNodes>(dN_dx, B);
    DB.noalias() = (rule.weights[q] * det) * (D * B);
    K.noalias() += B.transpose() * DB;
  }
}

template <class E>
double elementVolume(const Coordinates<E>& X, const ShapeRule<E>& rule) {
  double volume = 0;
  for (size_t q = 0; q < rule.size(); ++q) volume += rule.weights[q] * (X * rule.gradients[q]).determinant();
  return volume;
}

// Strain (Voigt) at reference point xi for element displacements u_e.
template <class E>
Vector6 elementStrain(const Coordinates<E>& X, const NodalVector<E>& u_e, const Eigen::Vector3d& xi) {
  const typename E::Gradients G = E::shapeGradients(xi);
  const Eigen::Matrix3d J = X * G;
  const typename E::Gradients dN_dx = G * J.inverse();
  StrainDisplacement<E> B;
  strainDisplacement<E::kNodes>(dN_dx, B);
  return B * u_e;
}

// Reference coordinates of physical point x in the element (one linear solve
// for an affine map, Newton on the isoparametric map otherwise), and how far
// outside the reference element they lie (≤ 0 inside).
struct LocalPoint {
  Eigen::Vector3d xi;
  double outside = 0;
  bool converged = true;
};

template <class E>
LocalPoint inverseMap(const Coordinates<E>& X, const Eigen::Vector3d& x) {
  LocalPoint p;
  if constexpr (E::kAffine) {
    // x(ξ) = x(0) + J ξ exactly.
    const Eigen::Matrix3d J = X * E::shapeGradients(Eigen::Vector3d::Zero());
    p.xi = J.lu().solve(x - X * E::shapeValues(Eigen::Vector3d::Zero()));
    p.outside = E::outside(p.xi);
    return p;
  }
  // Newton on x(ξ) = X N(ξ) from the centroid; for the multilinear maps of
  // Q1 a few steps suffice for points in or near the element.
  p.xi = E::referenceCentroid();
  p.converged = false;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector3d r = X * E::shapeValues(p.xi) - x;
    const Eigen::Matrix3d J = X * E::shapeGradients(p.xi);
    const Eigen::Vector3d step = J.lu().solve(r);
    p.xi -= step;
    if (!p.xi.allFinite() || p.xi.cwiseAbs().maxCoeff() > 10) break;
    if (step.norm() < 1e-12) {
      p.converged = true;
      break;
    }
  }
  p.outside = p.converged ? E::outside(p.xi) : 1e300;
  return p;
}

// Quadrature on a boundary face with nodes X (columns, in face order): calls
// f(x, N, w) per point with the face shape values N and the weight w including dA.
template <class Face, class F>
void forEachFacePoint(const Eigen::Matrix<double, 3, Face::kNodes>& X, F&& f) {
  static const FaceRule<Face::kRulePoints> rule = Face::rule();
  for (int q = 0; q < Face::kRulePoints; ++q) {
    const typename Face::Values N = Face::shapeValues(rule.points[q]);
    const Eigen::Matrix<double, 3, 2> T = X * Face::shapeGradients(rule.points[q]);
    const Eigen::Vector3d x = X * N;
    f(x, N, rule.weights[q] * T.col(0).cross(T.col(1)).norm());
  }
}

// ---------------------------------------------------------------------------
// The same kernels by run-time type, on dynamic matrices: for tests, tools and
// code outside loops over elements.

using ElementMatrix = Eigen::MatrixXd;

// Shape functions N_a(ξ) and reference gradients dN_a/dξ (rows a, columns ξ).
Eigen::VectorXd shapeValues(ElementType type, const Eigen::Vector3d& xi);
Eigen::MatrixXd shapeGradients(ElementType type, const Eigen::Vector3d& xi);
Eigen::Vector3d referenceCentroid(ElementType type);

// Gauss rule on the reference element: order is points per direction for
// hexahedra (1, 2 or 3); for tetrahedra 1 (centroid) or 4 (degree 2).
QuadratureRule volumeRule(ElementType type, int order);

// K_e by isoparametric quadrature (the production order is the traits'
// kStiffnessOrder: 1 for P1, 2 for Q1). Throws NumericalError on an inverted element.
ElementMatrix elementStiffness(const Eigen::MatrixXd& coords, ElementType type, const Matrix6& D,
                               int order);
// P1 closed form K_e = V Bᵀ D B with B from the inverse of the barycentric map:
// a second computation that tests the quadrature path.
ElementMatrix tetStiffnessClosedForm(const Eigen::MatrixXd& coords, const Matrix6& D);

Vector6 elementStrain(const Eigen::MatrixXd& coords, ElementType type, const Eigen::VectorXd& u_e,
                      const Eigen::Vector3d& xi);
LocalPoint inverseMap(const Eigen::MatrixXd& coords, ElementType type, const Eigen::Vector3d& x);

}  // namespace obm::fe
