// The quadratic elements (P2 tetrahedra, Q2 hexahedra) and their faces:
// shape functions against gmsh's own node tables, quadrature exactness, face
// tables by the divergence theorem, the quadratic patch test, the L2 rate on
// a smooth field, evaluation at points, output, and the mesh keys that make
// them (order, grading) with their bad input.
#include <gmsh.h>
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <fstream>
#include <random>

#include "fe_test_util.hpp"
#include "obm/errors.hpp"
#include "obm/expression.hpp"
#include "obm/fe/element.hpp"
#include "obm/fe/locator.hpp"
#include "obm/fe/mesh.hpp"
#include "obm/fe/output.hpp"

using namespace obm::fe;
using namespace obm::fe::testing;

namespace {

// gmsh's reference coordinates of the nodes of element type `gmsh_type`.
std::vector<double> gmshNodeCoordinates(int gmsh_type) {
  gmsh::initialize(0, nullptr, false);
  gmsh::option::setNumber("General.Terminal", 0);
  std::string name;
  int dim = 0, order = 0, nodes = 0, primary = 0;
  std::vector<double> coordinates;
  gmsh::model::mesh::getElementProperties(gmsh_type, name, dim, order, nodes, coordinates, primary);
  gmsh::finalize();
  return coordinates;
}

template <class E>
void checkVolumeShapeFunctions() {
  const std::vector<double> gmsh_nodes = gmshNodeCoordinates(E::kGmshType);
  ASSERT_EQ(gmsh_nodes.size(), 3u * E::kNodes) << E::kName;
  for (int a = 0; a < E::kNodes; ++a) {
    const Eigen::Vector3d xi(gmsh_nodes[3 * a], gmsh_nodes[3 * a + 1], gmsh_nodes[3 * a + 2]);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(E::kNodeCoordinates[a][k], xi(k)) << E::kName << " node " << a;
    // Kronecker property at gmsh's own nodes.
    const typename E::Values N = E::shapeValues(xi);
    for (int b = 0; b < E::kNodes; ++b) EXPECT_NEAR(N(b), a == b ? 1.0 : 0.0, 1e-14) << E::kName;
  }
  // Partition of unity, and gradients against central differences.
  std::mt19937 random(7);
  std::uniform_real_distribution<double> unit(0.05, 0.3);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Vector3d xi(unit(random), unit(random), unit(random));
    EXPECT_NEAR(E::shapeValues(xi).sum(), 1.0, 1e-14);
    const typename E::Gradients G = E::shapeGradients(xi);
    EXPECT_LT(G.colwise().sum().cwiseAbs().maxCoeff(), 1e-13);
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d plus = xi, minus = xi;
      plus(k) += h;
      minus(k) -= h;
      const typename E::Values d = (E::shapeValues(plus) - E::shapeValues(minus)) / (2 * h);
      EXPECT_LT((d - G.col(k)).cwiseAbs().maxCoeff(), 1e-8) << E::kName << " direction " << k;
    }
  }
}

// gmsh gives a face's reference coordinates in two dimensions.
template <class Face>
void checkFaceShapeFunctions() {
  const std::vector<double> gmsh_nodes = gmshNodeCoordinates(Face::kGmshType);
  ASSERT_EQ(static_cast<int>(gmsh_nodes.size()), 2 * Face::kNodes);
  for (int a = 0; a < Face::kNodes; ++a) {
    const Eigen::Vector2d s(gmsh_nodes[2 * a], gmsh_nodes[2 * a + 1]);
    const typename Face::Values N = Face::shapeValues(s);
    for (int b = 0; b < Face::kNodes; ++b) EXPECT_NEAR(N(b), a == b ? 1.0 : 0.0, 1e-14) << "face node " << a;
  }
  const Eigen::Vector2d s(0.21, 0.17);
  const typename Face::Gradients G = Face::shapeGradients(s);
  const double h = 1e-6;
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d plus = s, minus = s;
    plus(k) += h;
    minus(k) -= h;
    EXPECT_LT(((Face::shapeValues(plus) - Face::shapeValues(minus)) / (2 * h) - G.col(k)).cwiseAbs().maxCoeff(),
              1e-8);
  }
}

}  // namespace

TEST(FeQuadratic, ShapeFunctionsMatchGmshNodes) {
  checkVolumeShapeFunctions<Tet10>();
  checkVolumeShapeFunctions<Hex27>();
  checkFaceShapeFunctions<Tri6>();
  checkFaceShapeFunctions<Quad9>();
}

// ∫ ξ^a η^b ζ^c over the unit simplex = a! b! c! / (a + b + c + 3)!.
TEST(FeQuadratic, TetRulesIntegrateTheirDegreeExactly) {
  auto factorial = [](int n) { return std::tgamma(n + 1.0); };
  for (auto [order, degree] : {std::pair{2, 2}, std::pair{3, 3}, std::pair{4, 5}}) {
    const QuadratureRule rule = tetRule(order);
    for (int a = 0; a <= degree; ++a)
      for (int b = 0; a + b <= degree; ++b)
        for (int c = 0; a + b + c <= degree; ++c) {
          double sum = 0;
          for (size_t q = 0; q < rule.weights.size(); ++q)
            sum += rule.weights[q] * std::pow(rule.points[q](0), a) * std::pow(rule.points[q](1), b) *
                   std::pow(rule.points[q](2), c);
          const double exact = factorial(a) * factorial(b) * factorial(c) / factorial(a + b + c + 3);
          EXPECT_NEAR(sum, exact, 1e-15) << "order " << order << ": x^" << a << " y^" << b << " z^" << c;
        }
  }
}

namespace {

// The face tables and face rules close the surface: on a distorted
// straight-sided element, Σ_faces ∫ n dA = 0 and Σ_faces ∫ x·n dA = 3 |e|.
template <class E>
void checkFacesCloseTheElement(const Coordinates<E>& X) {
  using Face = typename E::Face;
  Eigen::Vector3d normal_sum = Eigen::Vector3d::Zero();
  double flux = 0;
  for (const auto& face : E::kFaces) {
    Eigen::Matrix<double, 3, Face::kNodes> Xf;
    for (int a = 0; a < Face::kNodes; ++a) Xf.col(a) = X.col(face[a]);
    static const FaceRule<Face::kRulePoints> rule = Face::rule();
    for (int q = 0; q < Face::kRulePoints; ++q) {
      const Eigen::Matrix<double, 3, 2> T = Xf * Face::shapeGradients(rule.points[q]);
      const Eigen::Vector3d n_dA = rule.weights[q] * T.col(0).cross(T.col(1));  // outward, times dA
      normal_sum += n_dA;
      flux += (Xf * Face::shapeValues(rule.points[q])).dot(n_dA);
    }
  }
  const ShapeRule<E> rule(E::kStiffnessOrder);
  const double volume = elementVolume<E>(X, rule);
  EXPECT_GT(volume, 0);
  EXPECT_LT(normal_sum.norm(), 1e-13) << E::kName;
  EXPECT_NEAR(flux, 3 * volume, 1e-13) << E::kName;
}

// A straight-sided element: the linear parent's map of a skewed cell.
template <class E>
Coordinates<E> skewedElement() {
  Eigen::Matrix3d A;
  A << 1.1, 0.2, -0.1, 0.05, 0.9, 0.15, 0.1, -0.05, 1.3;
  const Eigen::Vector3d shift(0.3, -0.2, 0.5);
  Coordinates<E> X;
  for (int a = 0; a < E::kNodes; ++a)
    X.col(a) = A * Eigen::Vector3d(E::kNodeCoordinates[a][0], E::kNodeCoordinates[a][1], E::kNodeCoordinates[a][2]) +
               shift;
  return X;
}

}  // namespace

TEST(FeQuadratic, FaceTablesCloseTheElement) {
  checkFacesCloseTheElement<Tet10>(skewedElement<Tet10>());
  checkFacesCloseTheElement<Hex27>(skewedElement<Hex27>());
}

namespace {

template <class E>
void checkRigidMotions() {
  const Matrix6 D = elasticityMatrix(obm::Material::fromLame(109.62, 73.08));
  const Coordinates<E> X = skewedElement<E>();
  const ElementMatrix K = elementStiffness(X, E::kType, D, E::kStiffnessOrder);
  for (int mode = 0; mode < 6; ++mode) {
    Eigen::VectorXd u(K.rows());
    for (int a = 0; a < E::kNodes; ++a) {
      const Eigen::Vector3d x = X.col(a);
      u.segment<3>(3 * a) = mode < 3 ? Eigen::Vector3d::Unit(mode) : Eigen::Vector3d::Unit(mode - 3).cross(x);
    }
    EXPECT_LT((K * u).norm(), 1e-10 * K.norm()) << E::kName << " mode " << mode;
  }
  EXPECT_LT((K - K.transpose()).norm(), 1e-12 * K.norm()) << E::kName;
  // Exactly six zero eigenvalues: full integration leaves no spurious mode.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(K);
  const Eigen::VectorXd values = eigen.eigenvalues();
  EXPECT_LT(values(5), 1e-10 * values.maxCoeff()) << E::kName;
  EXPECT_GT(values(6), 1e-6 * values.maxCoeff()) << E::kName;
}

}  // namespace

TEST(FeQuadratic, StiffnessHasExactlyTheRigidMotionsAsNullSpace) {
  checkRigidMotions<Tet10>();
  checkRigidMotions<Hex27>();
}

namespace {



std::string quadraticCube(const std::string& element, const std::string& sizing) {
  return "[fe.mesh]\nelement = \"" + element + "\"\norder = 2\n" + sizing +
         "\n[[fe.mesh.box]]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n";
}

// A quadratic field and its body force b = −div σ = −(λ+μ) ∇(div u) − μ Δu.
// u = (x² + yz, y² − xz, xy + z²)/100: div u = (2x + 2y + 2z)/100,
// ∇ div u = (2, 2, 2)/100, Δu = (2, 2, 2)/100.
const char* kQuadraticField = R"toml(
[exact]
u = ["(x^2 + y*z)/100", "(y^2 - x*z)/100", "(x*y + z^2)/100"]
body_force = ["-(lambda + 2*mu)*0.02", "-(lambda + 2*mu)*0.02", "-(lambda + 2*mu)*0.02"]
)toml";

}  // namespace

TEST(FeQuadratic, PatchTestReproducesAQuadraticField) {
  for (const auto& [element, sizing, type] :
       {std::tuple{"tet", "size = 0.4", ElementType::kTet10}, std::tuple{"hex", "size = 0.34", ElementType::kHex27}}) {
    Solved s = solveScene(std::string(kLame) + kQuadraticField + quadraticCube(element, sizing) + kWholeBoundaryExact);
    const Mesh& mesh = s.problem->mesh();
    std::cout << elementInfo(mesh.type).name << " patch: " << mesh.nodeCount() << " nodes, max nodal error "
              << s.max_error << " (field scale " << s.max_exact << ")\n";
    EXPECT_EQ(mesh.type, type);
    EXPECT_GT(mesh.nodeCount(), 100u);  // interior nodes carry the test
    EXPECT_LT(s.max_error, 1e-13);
    // The field between the nodes, through the point locator: exact too.
    obm::VectorExpression exact({"(x^2 + y*z)/100", "(y^2 - x*z)/100", "(x*y + z^2)/100"}, {}, "u");
    std::vector<double> points;
    std::mt19937 random(3);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int i = 0; i < 50; ++i)
      for (int k = 0; k < 3; ++k) points.push_back(unit(random));
    const PointLocator locator(mesh);
    const Eigen::SparseMatrix<double> S = locator.evaluationOperator(points, 1e-9);
    double worst = 0;
    for (int k = 0; k < 3; ++k) {
      Eigen::VectorXd component(mesh.nodeCount());
      for (size_t a = 0; a < mesh.nodeCount(); ++a) component(a) = s.u(3 * a + k);
      const Eigen::VectorXd at_points = S * component;
      for (int i = 0; i < 50; ++i) {
        const auto value = exact(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
        worst = std::max(worst, std::abs(at_points(i) - value[k]));
      }
    }
    EXPECT_LT(worst, 1e-13) << "evaluation between the nodes";
  }
}

namespace {

// ‖u_h − u‖_L2 by the element's load rule (degree 5 on P2, 3×3×3 Gauss on Q2).
double l2Error(const ElasticProblem& problem, const Eigen::VectorXd& u, const obm::VectorExpression& exact) {
  const Mesh& mesh = problem.mesh();
  return withElement(mesh.type, [&](auto element) {
    using E = decltype(element);
    const ShapeRule<E> rule(E::kLoadOrder);
    double sum = 0;
    for (size_t e = 0; e < mesh.elementCount(); ++e) {
      const Coordinates<E> X = mesh.coordinates<E>(e);
      const NodalVector<E> u_e = mesh.displacements<E>(e, u);
      for (size_t q = 0; q < rule.size(); ++q) {
        const Eigen::Vector3d x = X * rule.values[q];
        const double dv = rule.weights[q] * (X * rule.gradients[q]).determinant();
        const auto value = exact(x(0), x(1), x(2));
        for (int k = 0; k < 3; ++k) {
          double uh = 0;
          for (int a = 0; a < E::kNodes; ++a) uh += rule.values[q](a) * u_e(3 * a + k);
          sum += (uh - value[k]) * (uh - value[k]) * dv;
        }
      }
    }
    return std::sqrt(sum);
  });
}

}  // namespace

// u = (sin x cos y, 0, 0): div u = cos x cos y, so b = −(λ+μ) ∇ div u − μ Δu
// = ((λ + 3μ) sin x cos y, (λ + μ) cos x sin y, 0).
TEST(FeQuadratic, SmoothFieldConvergesAtThirdOrderInL2) {
  const std::string field = R"toml(
[exact]
u = ["sin(x)*cos(y)", "0", "0"]
body_force = ["(lambda + 3*mu)*sin(x)*cos(y)", "(lambda + mu)*cos(x)*sin(y)", "0"]
)toml";
  const obm::VectorExpression exact({"sin(x)*cos(y)", "0", "0"}, {}, "u");
  for (const char* element : {"tet", "hex"}) {
    std::vector<double> h, error;
    const std::vector<std::string> sizings =
        std::string(element) == "tet" ? std::vector<std::string>{"size = 0.5", "size = 0.15", "size = 0.1"}
                                      : std::vector<std::string>{"size = 0.5", "size = 0.34", "size = 0.25"};
    for (const std::string& sizing : sizings) {
      Solved s = solveScene(std::string(kLame) + field + quadraticCube(element, sizing) + kWholeBoundaryExact);
      h.push_back(std::cbrt(1.0 / s.problem->mesh().nodeCount()));
      error.push_back(l2Error(*s.problem, s.u, exact));
    }
    double worst = 1e9;
    for (size_t i = 0; i < h.size(); ++i) {
      std::printf("%s order 2: h_eff %.4f  L2 error %.3e", element, h[i], error[i]);
      if (i > 0) {
        const double rate = std::log(error[i - 1] / error[i]) / std::log(h[i - 1] / h[i]);
        std::printf("  rate %.2f", rate);
        worst = std::min(worst, rate);
      }
      std::printf("\n");
    }
    EXPECT_GE(worst, 2.8) << element;
  }
}

TEST(FeQuadratic, OutputListsNodesInXdmfOrder) {
  auto dir = tempDir("quadratic_output");
  auto scene = sceneFrom(std::string(kLame) + kQuadraticField + quadraticCube("tet", "size = 0.5") +
                         kWholeBoundaryExact);
  ElasticProblem problem(scene, ".");
  problem.assemble();
  problem.factorize();
  writeSolution(problem, problem.solve(problem.sceneControls()), dir);
  hid_t file = H5Fopen((dir / "fe_solution.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t set = H5Dopen2(file, "/mesh/topology", H5P_DEFAULT);
  const Mesh& mesh = problem.mesh();
  std::vector<long long> topology(10 * mesh.elementCount());
  H5Dread(set, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, topology.data());
  H5Dclose(set);
  H5Fclose(file);
  // XDMF's (VTK's) edges 1-3 and 2-3 are gmsh's nodes 9 and 8.
  for (size_t e = 0; e < mesh.elementCount(); ++e) {
    const int* nodes = mesh.element(e);
    ASSERT_EQ(topology[10 * e + 7], nodes[7]);
    ASSERT_EQ(topology[10 * e + 8], nodes[9]);
    ASSERT_EQ(topology[10 * e + 9], nodes[8]);
  }
  std::ifstream xdmf(dir / "fe_solution.xdmf");
  const std::string text((std::istreambuf_iterator<char>(xdmf)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Tetrahedron_10"), std::string::npos);
}

namespace {

Mesh meshFrom(const std::string& text, const std::filesystem::path& dir = ".") {
  obm::scene::Scene scene = sceneFrom(text);
  obm::scene::Table table = scene.requireSection("fe").requireSubtable("mesh");
  return readMesh(table, dir);
}

std::string meshError(const std::string& text, const std::filesystem::path& dir = ".") {
  try {
    meshFrom(text, dir);
  } catch (const obm::ConfigError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(FeQuadratic, GradedMeshIsFineInsideItsBoxAndCoarseFarAway) {
  const Mesh mesh = meshFrom(R"(
[fe.mesh]
[fe.mesh.grading]
min = [4.0, 4.0, 4.0]
max = [6.0, 6.0, 6.0]
fine = 0.25
coarse = 2.5
distance = 3.0
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [10.0, 10.0, 10.0]
)");
  // Mean edge lengths, inside the fine box and far from it.
  double inside_sum = 0, far_sum = 0;
  size_t inside_count = 0, far_count = 0;
  for (size_t e = 0; e < mesh.elementCount(); ++e) {
    const Eigen::MatrixXd X = elementCoordinates(mesh, e);
    const Eigen::Vector3d c = X.rowwise().mean();
    double edges = 0;
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) edges += (X.col(a) - X.col(b)).norm() / 6;
    if ((c.array() > 4.3).all() && (c.array() < 5.7).all()) inside_sum += edges, ++inside_count;
    if ((c - Eigen::Vector3d::Constant(5)).cwiseAbs().maxCoeff() > 4.0) far_sum += edges, ++far_count;
  }
  const double inside = inside_sum / inside_count, far = far_sum / far_count;
  std::cout << mesh.elementCount() << " elements; mean edge inside " << inside << ", far away " << far << "\n";
  // gmsh's tetrahedra come out about 1.3 times the field's size inside the
  // box (the Delaunay refinement stops there) and at it far away.
  EXPECT_LT(inside, 0.25 * 1.5);
  EXPECT_GT(far, 2.5 * 0.8);
  EXPECT_GT(far / inside, 5.0);
  // A uniform mesh at the fine size would have about 6 (10/0.25)³ = 384,000.
  EXPECT_LT(mesh.elementCount(), 40000u);
}

// The locator on a graded mesh, where the largest element is ten times the
// smallest: every point found in an element that holds it (the coordinate
// field, which every element reproduces, comes back to round-off), points
// near the fine box and far from it alike.
TEST(FeQuadratic, GradedMeshLocatesEveryPoint) {
  const Mesh mesh = meshFrom(R"(
[fe.mesh]
order = 2
[fe.mesh.grading]
min = [4.0, 4.0, 4.0]
max = [6.0, 6.0, 6.0]
fine = 0.25
coarse = 2.5
distance = 3.0
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [10.0, 10.0, 10.0]
)");
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> anywhere(0, 10), near_box(3.5, 6.5);
  std::vector<double> xyz;
  for (int i = 0; i < 1000; ++i) xyz.insert(xyz.end(), {anywhere(rng), anywhere(rng), anywhere(rng)});
  for (int i = 0; i < 1000; ++i) xyz.insert(xyz.end(), {near_box(rng), near_box(rng), near_box(rng)});
  const PointLocator locator(mesh);
  const Eigen::SparseMatrix<double> S = locator.evaluationOperator(xyz, 1e-9);
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    Eigen::VectorXd coordinate(Eigen::Index(mesh.nodeCount()));
    for (size_t a = 0; a < mesh.nodeCount(); ++a) coordinate(Eigen::Index(a)) = mesh.nodes[a][size_t(k)];
    const Eigen::VectorXd at = S * coordinate;
    for (size_t i = 0; i < xyz.size() / 3; ++i) worst = std::max(worst, std::abs(at(Eigen::Index(i)) - xyz[3 * i + k]));
  }
  EXPECT_LT(worst, 1e-10);
}

TEST(FeQuadratic, MeshKeysRefuseBadInput) {
  const std::string box = "\n[[fe.mesh.box]]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n";
  EXPECT_NE(meshError("[fe.mesh]\norder = 3\nsize = 0.5" + box).find("element order is 1"), std::string::npos);
  EXPECT_NE(meshError("[fe.mesh]\nelement = \"hex\"\nsize = 0.5\n[fe.mesh.grading]\nmin = [0.0, 0.0, 0.0]\n"
                      "max = [0.5, 0.5, 0.5]\nfine = 0.1\ncoarse = 0.5\ndistance = 0.2" + box)
                .find("grades tetrahedra only"),
            std::string::npos);
  EXPECT_NE(meshError("[fe.mesh]\nsize = 0.5\n[fe.mesh.grading]\nmin = [0.0, 0.0, 0.0]\nmax = [0.5, 0.5, 0.5]\n"
                      "fine = 0.1\ncoarse = 0.5\ndistance = 0.2" + box)
                .find("either size or"),
            std::string::npos);
  EXPECT_NE(meshError("[fe.mesh]\n[fe.mesh.grading]\nmin = [0.0, 0.0, 0.0]\nmax = [0.5, 0.5, 0.5]\n"
                      "fine = 0.5\ncoarse = 0.1\ndistance = 0.2" + box)
                .find("must be at least fine"),
            std::string::npos);
  EXPECT_NE(meshError("[fe.mesh]\n[fe.mesh.grading]\nmin = [0.0, 0.0, 0.0]\nmax = [0.5, 0.5, 0.5]\n"
                      "fine = 0.1\ncoarse = 0.5\ndistance = -1" + box)
                .find("distance"),
            std::string::npos);
}

TEST(FeQuadratic, MeshOfMixedOrdersIsRefused) {
  // One P1 and one P2 tetrahedron sharing the face 2-3-4, in MSH 2.2: in one
  // volume entity, and in two.
  auto dir = tempDir("mixed_orders");
  for (const char* second_entity : {"1", "2"}) {
    std::ofstream msh(dir / "mixed.msh");
    msh << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n11\n"
        << "1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n5 1 1 1\n"
        << "6 1 0.5 0.5\n7 0.5 1 0.5\n8 0.5 0.5 1\n9 0.5 0.5 0\n10 0.5 0 0.5\n11 0 0.5 0.5\n$EndNodes\n"
        << "$Elements\n2\n1 4 2 0 1 1 2 3 4\n2 11 2 0 " << second_entity << " 5 2 4 3 6 10 8 7 11 9\n$EndElements\n";
    msh.close();
    const std::string error = meshError("[fe.mesh]\nfile = \"mixed.msh\"\n", dir);
    const bool one_volume = std::string(second_entity) == "1";
    EXPECT_NE(error.find(one_volume ? "gmsh lists 1 of the file's 2 elements: an entity mixes element types"
                                    : "the mesh mixes P1 tetrahedron and P2 tetrahedron elements"),
              std::string::npos)
        << "second element in volume " << second_entity << ": " << error;
    EXPECT_NE(error.find("one element type (and order) per mesh"), std::string::npos) << error;
  }
  // order belongs to meshes fe_solver generates, not to a file that holds one.
  const std::string with_order = meshError("[fe.mesh]\nfile = \"mixed.msh\"\norder = 2\n", dir);
  EXPECT_NE(with_order.find("order applies only to geometry"), std::string::npos) << with_order;
}
