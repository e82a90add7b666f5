#pragma once
// Finite elements for the Navier–Cauchy equation (paper eq. 7):
// σ = λ tr(ε) I + 2 μ ε, K_e = ∫_e Bᵀ D B. Voigt order xx, yy, zz, yz, xz, xy
// with engineering shear strains.
//
// Every element type is one traits struct (Tet4, Hex8, Tet10, Hex27 below)
// listed in ElementTypes: node count, boundary faces, gmsh and XDMF names,
// quadrature orders, shape functions and the reference centroid. Everything else (mesh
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

enum class ElementType { kTet4, kHex8, kTet10, kHex27 };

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

// The 1-D quadratic Lagrange polynomials on [-1, 1] with nodes -1, 0, 1,
// selected by the node's coordinate c, and their derivatives: the factors of
// the tensor-product elements Quad9 and Hex27.
constexpr double lagrange2(double c, double t) {
  return c < 0 ? 0.5 * t * (t - 1) : c > 0 ? 0.5 * t * (t + 1) : 1 - t * t;
}
constexpr double lagrange2Derivative(double c, double t) { return c < 0 ? t - 0.5 : c > 0 ? t + 0.5 : -2 * t; }

// Six-node triangle: the vertices as Tri3, then the midpoints of the edges
// 0-1, 1-2, 2-0 (gmsh's order).
struct Tri6 {
  static constexpr int kNodes = 6;
  static constexpr int kGmshType = 9;
  using Values = Eigen::Matrix<double, kNodes, 1>;
  using Gradients = Eigen::Matrix<double, kNodes, 2>;
  static Values shapeValues(const Eigen::Vector2d& s) {
    const double l0 = 1 - s(0) - s(1), l1 = s(0), l2 = s(1);
    return (Values() << l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), 4 * l0 * l1, 4 * l1 * l2,
            4 * l2 * l0)
        .finished();
  }
  static Gradients shapeGradients(const Eigen::Vector2d& s) {
    const double l0 = 1 - s(0) - s(1), l1 = s(0), l2 = s(1);
    Gradients G;
    G << -(4 * l0 - 1), -(4 * l0 - 1), 4 * l1 - 1, 0, 0, 4 * l2 - 1, 4 * (l0 - l1), -4 * l1, 4 * l2, 4 * l1,
        -4 * l2, 4 * (l0 - l2);
    return G;
  }
  // Six points, exact for degree 4: quadratic shape functions times a
  // quadratic traction, or a linear one on a curved face.
  static constexpr int kRulePoints = 6;
  static FaceRule<kRulePoints> rule() {
    const double a = 0.445948490915965, b = 0.091576213509771;
    const double wa = 0.5 * 0.223381589678011, wb = 0.5 * 0.109951743655322;
    return {{Eigen::Vector2d(a, a), Eigen::Vector2d(1 - 2 * a, a), Eigen::Vector2d(a, 1 - 2 * a),
             Eigen::Vector2d(b, b), Eigen::Vector2d(1 - 2 * b, b), Eigen::Vector2d(b, 1 - 2 * b)},
            {wa, wa, wa, wb, wb, wb}};
  }
};

// Nine-node quadrangle on [-1,1]²: corners as Quad4, then the midpoints of
// the edges 0-1, 1-2, 2-3, 3-0, then the centre (gmsh's order).
struct Quad9 {
  static constexpr int kNodes = 9;
  static constexpr int kGmshType = 10;
  static constexpr double kNodeCoordinates[9][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}, {0, -1},
                                                    {1, 0},   {0, 1},  {-1, 0}, {0, 0}};
  using Values = Eigen::Matrix<double, kNodes, 1>;
  using Gradients = Eigen::Matrix<double, kNodes, 2>;
  static Values shapeValues(const Eigen::Vector2d& p) {
    Values N;
    for (int a = 0; a < kNodes; ++a)
      N(a) = lagrange2(kNodeCoordinates[a][0], p(0)) * lagrange2(kNodeCoordinates[a][1], p(1));
    return N;
  }
  static Gradients shapeGradients(const Eigen::Vector2d& p) {
    Gradients G;
    for (int a = 0; a < kNodes; ++a) {
      const double* c = kNodeCoordinates[a];
      G(a, 0) = lagrange2Derivative(c[0], p(0)) * lagrange2(c[1], p(1));
      G(a, 1) = lagrange2(c[0], p(0)) * lagrange2Derivative(c[1], p(1));
    }
    return G;
  }
  // 3×3 Gauss: exact for biquintic integrands.
  static constexpr int kRulePoints = 9;
  static FaceRule<kRulePoints> rule() {
    const double g = std::sqrt(0.6), x[3] = {-g, 0, g}, w[3] = {5.0 / 9, 8.0 / 9, 5.0 / 9};
    FaceRule<kRulePoints> r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        r.points[3 * i + j] = Eigen::Vector2d(x[i], x[j]);
        r.weights[3 * i + j] = w[i] * w[j];
      }
    return r;
  }
};

// The faces of a quadratic element from its linear parent's faces: each
// face's corners, then the node at the midpoint of each edge (corner k to
// corner k + 1), then, for a quadrangle, the node at its centre. Nodes are
// found by their reference coordinates, so the face tables cannot disagree
// with the node table.
template <int Nodes, size_t Faces, size_t Corners, size_t FaceNodes>
constexpr std::array<std::array<int, FaceNodes>, Faces> quadraticFaces(
    const std::array<std::array<int, Corners>, Faces>& corners, const double (&coordinates)[Nodes][3]) {
  auto nodeAt = [&](const std::array<double, 3>& x) {
    for (int a = 0; a < Nodes; ++a)
      if (coordinates[a][0] == x[0] && coordinates[a][1] == x[1] && coordinates[a][2] == x[2]) return a;
    return -1;
  };
  std::array<std::array<int, FaceNodes>, Faces> faces{};
  for (size_t f = 0; f < Faces; ++f) {
    size_t next = 0;
    for (size_t k = 0; k < Corners; ++k) faces[f][next++] = corners[f][k];
    for (size_t k = 0; k < Corners; ++k) {
      const double* p = coordinates[corners[f][k]];
      const double* q = coordinates[corners[f][(k + 1) % Corners]];
      faces[f][next++] = nodeAt({0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])});
    }
    if (next < FaceNodes) {
      std::array<double, 3> centre{};
      for (size_t k = 0; k < Corners; ++k)
        for (int d = 0; d < 3; ++d) centre[d] += coordinates[corners[f][k]][d] / static_cast<double>(Corners);
      faces[f][next++] = nodeAt(centre);
    }
  }
  return faces;
}

// ---------------------------------------------------------------------------
// Volume elements. Each has:
//   kType, kName, kNodes, kGmshType, kXdmfTopology
//   Face, kFaces (local nodes of each face, ordered for the outward normal)
//   kStiffnessOrder, kLoadOrder: quadrature orders (see volumeRule)
//   kAffine: the isoparametric map is affine (one Newton step inverts it)
//   kXdmfNodeOrder: the element's nodes in XDMF's order (VTK's, which
//     ParaView reads), as indices into gmsh's order
//   shapeValues(ξ), shapeGradients(ξ) (rows a, columns ξ), referenceCentroid(),
//   outside(ξ): how far ξ lies outside the reference element (≤ 0 inside)
//   rulePoints(order): the reference quadrature points and weights

struct QuadratureRule {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> weights;
};

// Tensor Gauss–Legendre rule on [-1,1]³ with `order` points per direction (1, 2 or 3).
QuadratureRule gaussHexRule(int order);
// On the reference tetrahedron, by order: 1 the centroid (degree 1), 2 four
// points (degree 2), 3 and 4 the collapsed Gauss rules of 3³ and 4³ points
// (degree 3 and 5).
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
  static constexpr std::array<int, kNodes> kXdmfNodeOrder = {0, 1, 2, 3};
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
  static constexpr std::array<int, kNodes> kXdmfNodeOrder = {0, 1, 2, 3, 4, 5, 6, 7};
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

// P2 tetrahedron (10 nodes) on the unit reference simplex: the vertices as
// Tet4, then the midpoints of the edges 0-1, 1-2, 2-0, 3-0, 3-2, 3-1 (gmsh's
// order). Isoparametric, so a curved boundary (gmsh's order-2 mesh of a hole)
// is followed; its map is then not affine.
// Alike in shape to Hex8 and Hex27 on purpose: every element is a traits struct of the same static members.
struct Tet10 {
  static constexpr ElementType kType = ElementType::kTet10;
  static constexpr const char* kName = "P2 tetrahedron";
  static constexpr int kNodes = 10;
  static constexpr int kGmshType = 11;
  static constexpr const char* kXdmfTopology = "Tetrahedron_10";
  using Face = Tri6;
  static constexpr double kNodeCoordinates[10][3] = {{0, 0, 0},   {1, 0, 0},   {0, 1, 0},     {0, 0, 1},
                                                     {0.5, 0, 0}, {0.5, 0.5, 0}, {0, 0.5, 0}, {0, 0, 0.5},
                                                     {0, 0.5, 0.5}, {0.5, 0, 0.5}};
  // The two vertices of each edge node 4..9.
  static constexpr int kEdges[6][2] = {{0, 1}, {1, 2}, {2, 0}, {3, 0}, {3, 2}, {3, 1}};
  static constexpr auto kFaces = quadraticFaces<kNodes, 4, 3, 6>(Tet4::kFaces, kNodeCoordinates);
  static constexpr int kStiffnessOrder = 2;  // degree 2: exact for straight sides (B linear)
  static constexpr int kLoadOrder = 4;       // degree 5: quadratic N times a cubic load
  static constexpr bool kAffine = false;
  // VTK's quadratic tetrahedron: edges 0-1, 1-2, 2-0, 0-3, 1-3, 2-3.
  static constexpr std::array<int, kNodes> kXdmfNodeOrder = {0, 1, 2, 3, 4, 5, 6, 7, 9, 8};
  using Values = Eigen::Matrix<double, kNodes, 1>;
  using Gradients = Eigen::Matrix<double, kNodes, 3>;
  static Eigen::Vector4d barycentric(const Eigen::Vector3d& xi) { return {1 - xi.sum(), xi(0), xi(1), xi(2)}; }
  static Eigen::Matrix<double, 4, 3> barycentricGradients() {
    return (Eigen::Matrix<double, 4, 3>() << -1, -1, -1, 1, 0, 0, 0, 1, 0, 0, 0, 1).finished();
  }
  static Values shapeValues(const Eigen::Vector3d& xi) {
    const Eigen::Vector4d L = barycentric(xi);
    Values N;
    for (int a = 0; a < 4; ++a) N(a) = L(a) * (2 * L(a) - 1);
    for (int k = 0; k < 6; ++k) N(4 + k) = 4 * L(kEdges[k][0]) * L(kEdges[k][1]);
    return N;
  }
  static Gradients shapeGradients(const Eigen::Vector3d& xi) {
    const Eigen::Vector4d L = barycentric(xi);
    const Eigen::Matrix<double, 4, 3> dL = barycentricGradients();
    Gradients G;
    for (int a = 0; a < 4; ++a) G.row(a) = (4 * L(a) - 1) * dL.row(a);
    for (int k = 0; k < 6; ++k) {
      const int i = kEdges[k][0], j = kEdges[k][1];
      G.row(4 + k) = 4 * (L(j) * dL.row(i) + L(i) * dL.row(j));
    }
    return G;
  }
  static Eigen::Vector3d referenceCentroid() { return Eigen::Vector3d::Constant(0.25); }
  static double outside(const Eigen::Vector3d& xi) { return Tet4::outside(xi); }
  static QuadratureRule rule(int order) { return tetRule(order); }
};

// Q2 hexahedron (27 nodes, the complete tensor product) on [-1,1]³: the
// corners as Hex8, the midpoints of the edges 0-1, 0-3, 0-4, 1-2, 1-5, 2-3,
// 2-6, 3-7, 4-5, 4-7, 5-6, 6-7, the centres of the faces z = -1, y = -1,
// x = -1, x = 1, y = 1, z = 1, then the centre (gmsh's order 2 hexahedron;
// the 20-node serendipity element is its incomplete variant).
// Alike in shape to Tet10 on purpose: every element is a traits struct of the same static members.
struct Hex27 {
  static constexpr ElementType kType = ElementType::kHex27;
  static constexpr const char* kName = "Q2 hexahedron";
  static constexpr int kNodes = 27;
  static constexpr int kGmshType = 12;
  static constexpr const char* kXdmfTopology = "Hexahedron_27";
  using Face = Quad9;
  static constexpr double kNodeCoordinates[27][3] = {
      {-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1}, {-1, -1, 1}, {1, -1, 1}, {1, 1, 1},
      {-1, 1, 1},   {0, -1, -1}, {-1, 0, -1}, {-1, -1, 0}, {1, 0, -1}, {1, -1, 0}, {0, 1, -1},
      {1, 1, 0},    {-1, 1, 0}, {0, -1, 1},  {-1, 0, 1},  {1, 0, 1},  {0, 1, 1},  {0, 0, -1},
      {0, -1, 0},   {-1, 0, 0}, {1, 0, 0},   {0, 1, 0},   {0, 0, 1},  {0, 0, 0}};
  static constexpr auto kFaces = quadraticFaces<kNodes, 6, 4, 9>(Hex8::kFaces, kNodeCoordinates);
  static constexpr int kStiffnessOrder = 3;  // 3×3×3 Gauss: full integration
  static constexpr int kLoadOrder = 3;
  static constexpr bool kAffine = false;
  // VTK's triquadratic hexahedron: edges 0-1, 1-2, 2-3, 3-0, 4-5, 5-6, 6-7,
  // 7-4, 0-4, 1-5, 2-6, 3-7; faces x = -1, x = 1, y = -1, y = 1, z = -1, z = 1.
  static constexpr std::array<int, kNodes> kXdmfNodeOrder = {0,  1,  2,  3,  4,  5,  6,  7,  8,
                                                             11, 13, 9,  16, 18, 19, 17, 10, 12,
                                                             14, 15, 22, 23, 21, 24, 20, 25, 26};
  using Values = Eigen::Matrix<double, kNodes, 1>;
  using Gradients = Eigen::Matrix<double, kNodes, 3>;
  static Values shapeValues(const Eigen::Vector3d& xi) {
    Values N;
    for (int a = 0; a < kNodes; ++a) {
      const double* c = kNodeCoordinates[a];
      N(a) = lagrange2(c[0], xi(0)) * lagrange2(c[1], xi(1)) * lagrange2(c[2], xi(2));
    }
    return N;
  }
  static Gradients shapeGradients(const Eigen::Vector3d& xi) {
    Gradients G;
    for (int a = 0; a < kNodes; ++a) {
      const double* c = kNodeCoordinates[a];
      const double lx = lagrange2(c[0], xi(0)), ly = lagrange2(c[1], xi(1)), lz = lagrange2(c[2], xi(2));
      G(a, 0) = lagrange2Derivative(c[0], xi(0)) * ly * lz;
      G(a, 1) = lx * lagrange2Derivative(c[1], xi(1)) * lz;
      G(a, 2) = lx * ly * lagrange2Derivative(c[2], xi(2));
    }
    return G;
  }
  static Eigen::Vector3d referenceCentroid() { return Eigen::Vector3d::Zero(); }
  static double outside(const Eigen::Vector3d& xi) { return Hex8::outside(xi); }
  static QuadratureRule rule(int order) { return gaussHexRule(order); }
};

// Every element type; the position of each in the list is its ElementType value.
using ElementTypes = std::tuple<Tet4, Hex8, Tet10, Hex27>;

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
