// FE solutions against analytic fields: patch test, uniaxial tension,
// quadratic convergence, adjoint vs finite differences, the standalone bar.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "fe_test_util.hpp"
#include "obm/expression.hpp"
#include "obm/fe/element.hpp"
#include "obm/fe/participant.hpp"

using namespace obm::fe;
using namespace obm::fe::testing;

namespace {


std::string cubeMesh(const std::string& element, double size) {
  return "[fe.mesh]\nelement = \"" + element + "\"\nsize = " + std::to_string(size) +
         "\n[[fe.mesh.box]]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n";
}


std::string patchScene(const std::string& element, double size) {
  return std::string(kLame) + R"(
[exact]
u = ["1e-3 + 2e-3*x - 1e-3*y + 3e-3*z", "-2e-3 + 1e-3*x + 4e-3*y - 2e-3*z", "5e-4 - 3e-3*x + 1e-3*y + 2e-3*z"]
)" + cubeMesh(element, size) + kWholeBoundaryExact;
}

}  // namespace

TEST(FePatch, AffineFieldOnUnstructuredTets) {
  Solved s = solveScene(patchScene("tet", 0.3));
  std::cout << "P1 patch: " << s.problem->mesh().nodeCount() << " nodes, max nodal error "
            << s.max_error << " (field scale " << s.max_exact << ")\n";
  EXPECT_EQ(s.problem->mesh().type, ElementType::kTet4);
  EXPECT_GT(s.problem->mesh().nodeCount(), 30u);  // has interior nodes
  EXPECT_LT(s.max_error, 1e-10);
}

TEST(FePatch, AffineFieldOnHexes) {
  Solved s = solveScene(patchScene("hex", 0.25));
  std::cout << "Q1 patch: " << s.problem->mesh().nodeCount() << " nodes, max nodal error "
            << s.max_error << "\n";
  EXPECT_EQ(s.problem->mesh().type, ElementType::kHex8);
  EXPECT_EQ(s.problem->mesh().elementCount(), 64u);
  EXPECT_LT(s.max_error, 1e-10);
}

namespace {

// Bar [0,4]x[0,1]x[0,1] pulled by σ on both ends; exactly six constraints
// remove rigid motion: u = 0 at the origin, u_x = u_y = 0 at (0,0,1),
// u_x = 0 at (0,1,0). Analytic: u = (σx/E, −νσy/E, −νσz/E).
std::string tensionScene(const std::string& element) {
  return R"(
[material]
youngs_modulus = 200e3
poisson_ratio = 0.3
[exact]
u = ["sigma*x/E", "-nu*sigma*y/E", "-nu*sigma*z/E"]
[fe.mesh]
element = ")" + element + R"("
size = 0.4
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [4.0, 1.0, 1.0]
[[fe.traction]]
where = { x = 4.0 }
value = ["250", "0", "0"]
[[fe.traction]]
where = { x = 0.0 }
value = ["-250", "0", "0"]
[[fe.dirichlet]]
where = { x = 0.0, y = 0.0, z = 0.0 }
value = ["0", "0", "0"]
[[fe.dirichlet]]
where = { x = 0.0, y = 0.0, z = 1.0 }
components = ["x", "y"]
value = ["0", "0"]
[[fe.dirichlet]]
where = { x = 0.0, y = 1.0, z = 0.0 }
components = ["x"]
value = ["0"]
)";
}

void checkTension(const std::string& element) {
  std::string text = tensionScene(element);
  // sigma is not a material constant: substitute it into the exact field.
  for (size_t p; (p = text.find("sigma")) != std::string::npos;) text.replace(p, 5, "250");
  Solved s = solveScene(text);
  std::cout << element << " uniaxial tension: " << s.problem->mesh().nodeCount()
            << " nodes, max nodal error " << s.max_error << " (max |u| " << s.max_exact << ")\n";
  EXPECT_GT(s.max_exact, 1e-3);
  EXPECT_LT(s.max_error, 1e-10);
}

}  // namespace

TEST(FeTension, UniaxialBarTets) { checkTension("tet"); }
TEST(FeTension, UniaxialBarHexes) { checkTension("hex"); }

TEST(FeConvergence, QuadraticFieldOnTetsConvergesAtSecondOrder) {
  const std::string exact = R"toml(
[exact]
u = ["x^2", "0", "0"]
body_force = ["-2*(lambda + 2*mu)", "0", "0"]
)toml";
  // The body force is b = −div σ(u) (paper eq. 7). Check that by substitution:
  // central differences of σ(u) for u = (x², 0, 0) at a point.
  {
    obm::Material m = obm::Material::fromLame(109.62, 73.08);
    obm::VectorExpression u({"x^2", "0", "0"}, m.constants(), "u");
    obm::Expression b("-2*(lambda + 2*mu)", m.constants(), "b");
    const double h = 1e-3, x0 = 0.37, y0 = 0.41, z0 = 0.29;
    auto sigma_xx = [&](double x) {
      double dux = (u(x + h, y0, z0)[0] - u(x - h, y0, z0)[0]) / (2 * h);
      return (m.lambda + 2 * m.shear_modulus) * dux;  // u_y = u_z = 0
    };
    double div = (sigma_xx(x0 + h) - sigma_xx(x0 - h)) / (2 * h);
    EXPECT_NEAR(-div, b(x0, y0, z0), 1e-6 * std::abs(b(x0, y0, z0)));
  }
  std::vector<double> sizes = {0.2, 0.14, 0.1, 0.07, 0.05};
  std::vector<double> errors, plain, h_eff;
  for (double size : sizes) {
    auto scene = obm::scene::Scene::parse(std::string(kLame) + exact + cubeMesh("tet", size) +
                                              kWholeBoundaryExact,
                                          "convergence.toml");
    obm::sdk::RunContext context;
    FeParticipant participant(scene, context);
    Eigen::VectorXd u = participant.problem().solve(participant.problem().sceneControls());
    auto d = participant.errorDiagnostics(u);
    plain.push_back(d[0].second);
    errors.push_back(d[1].second);
    h_eff.push_back(std::cbrt(1.0 / participant.problem().mesh().nodeCount()));
  }
  double worst = 1e9;
  for (size_t i = 0; i < sizes.size(); ++i) {
    std::printf("h = %.4f (nodes^-1/3 = %.4f): weighted error %.3e, plain l2 (eq. 13) %.3e", sizes[i],
                h_eff[i], errors[i], plain[i]);
    if (i > 0) {
      double rate = std::log(errors[i - 1] / errors[i]) / std::log(sizes[i - 1] / sizes[i]);
      double rate_eff = std::log(errors[i - 1] / errors[i]) / std::log(h_eff[i - 1] / h_eff[i]);
      std::printf(", rate %.2f (vs nodes^-1/3: %.2f)", rate, rate_eff);
      // gmsh does not realise the nominal size uniformly (coarse cubes get
      // extra points), so the rate is measured against h = N^(-1/3).
      worst = std::min(worst, rate_eff);
    }
    std::printf("\n");
  }
  EXPECT_GE(worst, 1.8);
}

namespace {

// Two-box local domain like the prenotched bar, small: controls on x = ±2.
std::string barLocalScene(const std::string& element) {
  return R"(
[material]
bulk_modulus = 140e3
poisson_ratio = 0.3
[fe]
body_force = ["0", "-10*y", "5"]
[fe.mesh]
element = ")" + element + R"("
size = 1.0
[[fe.mesh.box]]
min = [-6.0, -1.0, -1.0]
max = [-2.0, 1.0, 1.0]
[[fe.mesh.box]]
min = [2.0, -1.0, -1.0]
max = [6.0, 1.0, 1.0]
[[fe.dirichlet]]
where = { x = [-6.0, 6.0] }
components = ["x"]
value = ["0.01 * x / 6"]
[[fe.dirichlet]]
where = { x = [-6.0, 6.0], y = -1.0 }
components = ["y"]
value = ["0"]
[[fe.traction]]
where = { y = 1.0 }
value = ["0", "1.5", "x"]
[fe.control]
where = { x = [-2.0, 2.0] }
)";
}

void checkAdjoint(const std::string& element) {
  auto scene = obm::scene::Scene::parse(barLocalScene(element), "adjoint.toml");
  obm::sdk::RunContext context;
  FeParticipant participant(scene, context);
  auto description = participant.describe();
  ASSERT_GT(description.control_count, 0u);
  EXPECT_EQ(description.name, "fe_solver");
  EXPECT_TRUE(description.has_adjoint);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  obm::sdk::OverlapCloud cloud;
  for (int i = 0; i < 40; ++i) {
    double x = (2.0 + 3.5 * unit(rng)) * (i % 2 ? 1 : -1);
    cloud.coordinates.insert(cloud.coordinates.end(), {x, -1 + 2 * unit(rng), -1 + 2 * unit(rng)});
    cloud.weights.push_back(0.1);
  }
  participant.receiveOverlapCloud(cloud);
  const size_t nc = description.control_count;
  std::vector<double> nu(nc), dir(nc), seed(3 * cloud.size());
  for (auto& v : nu) v = 1e-2 * (unit(rng) - 0.5);
  for (auto& v : dir) v = unit(rng) - 0.5;
  for (auto& v : seed) v = unit(rng) - 0.5;
  std::vector<double> g = participant.adjoint(seed);
  ASSERT_EQ(g.size(), nc);
  const double eps = 1e-3;
  auto along = [&](double t) {
    std::vector<double> c(nc);
    for (size_t j = 0; j < nc; ++j) c[j] = nu[j] + t * dir[j];
    auto d = participant.forward(c).overlap_values;
    double sum = 0;
    for (size_t i = 0; i < d.size(); ++i) sum += seed[i] * d[i];
    return sum;
  };
  double fd = (along(eps) - along(-eps)) / (2 * eps);
  double adj = 0;
  for (size_t j = 0; j < nc; ++j) adj += g[j] * dir[j];
  std::cout << element << " adjoint: " << nc << " controls, s.(dd/dnu) p: adjoint " << adj
            << ", central FD " << fd << ", relative difference " << std::abs(adj - fd) / std::abs(fd) << "\n";
  EXPECT_LT(std::abs(adj - fd), 1e-6 * std::abs(fd));
  // Single components as well (the first and the last control).
  for (size_t j : {size_t(0), nc - 1}) {
    std::fill(dir.begin(), dir.end(), 0.0);
    dir[j] = 1;
    double fdj = (along(eps) - along(-eps)) / (2 * eps);
    EXPECT_NEAR(g[j], fdj, 1e-6 * std::max(std::abs(fdj), 1e-3 * std::abs(fd))) << "control " << j;
  }
}

}  // namespace

TEST(FeAdjoint, MatchesCentralDifferencesTets) { checkAdjoint("tet"); }
TEST(FeAdjoint, MatchesCentralDifferencesHexes) { checkAdjoint("hex"); }

TEST(FeStandalone, BarSceneRunsAndWritesOutputs) {
  auto dir = tempDir("standalone_bar");
  std::filesystem::remove_all(dir);
  runStandalone(std::filesystem::path(OBM_CONFIG_DIR) / "fe_standalone_bar.toml", dir);
  EXPECT_TRUE(std::filesystem::exists(dir / "fe_solution.h5"));
  EXPECT_TRUE(std::filesystem::exists(dir / "fe_solution.xdmf"));
  EXPECT_TRUE(std::filesystem::exists(dir / "resolved_fe_solver_local.toml"));
  // One resolved scene, under the name a coupled run gives it.
  size_t resolved = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    resolved += entry.path().filename().string().find("resolved") != std::string::npos;
  EXPECT_EQ(resolved, 1u);
}

TEST(FeStandalone, BarUniformStretchIsExact) {
  // With u_x = ±0.05 at the ends and free lateral faces the bar stretches
  // uniformly: u = (εx, −νε(y+4), −νε(z+2)), ε = 0.05/18.
  auto scene = obm::scene::Scene::load(std::filesystem::path(OBM_CONFIG_DIR) / "fe_standalone_bar.toml");
  ElasticProblem problem(scene, OBM_CONFIG_DIR);
  problem.assemble();
  problem.factorize();
  Eigen::VectorXd u = problem.solve(problem.sceneControls());
  const double eps = 0.05 / 18, nu = 0.3;
  double worst = 0;
  for (size_t a = 0; a < problem.mesh().nodeCount(); ++a) {
    const auto& p = problem.mesh().nodes[a];
    Eigen::Vector3d exact(eps * p[0], -nu * eps * (p[1] + 4), -nu * eps * (p[2] + 2));
    worst = std::max(worst, (u.segment<3>(3 * a) - exact).cwiseAbs().maxCoeff());
  }
  std::cout << "standalone bar: " << problem.mesh().nodeCount() << " nodes, max error vs uniform stretch "
            << worst << " mm\n";
  EXPECT_LT(worst, 1e-10);
}

TEST(FePatch, AffineFieldOnDistortedHexes) {
  // 4×4×4 hexahedra of the unit cube with interior nodes moved at random
  // (non-affine elements): Q1 still contains affine fields, so the patch
  // test must hold to round-off. Written as MSH 2.2 and read through gmsh.
  const int n = 4;
  auto dir = tempDir("distorted_hex");
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> shake(-0.3 / n, 0.3 / n);
  std::ofstream msh(dir / "distorted.msh");
  msh.precision(17);
  msh << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n" << (n + 1) * (n + 1) * (n + 1) << "\n";
  auto id = [&](int i, int j, int k) { return 1 + i + (n + 1) * (j + (n + 1) * k); };
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        bool interior = i > 0 && i < n && j > 0 && j < n && k > 0 && k < n;
        double dx = interior ? shake(rng) : 0, dy = interior ? shake(rng) : 0, dz = interior ? shake(rng) : 0;
        msh << id(i, j, k) << " " << double(i) / n + dx << " " << double(j) / n + dy << " " << double(k) / n + dz << "\n";
      }
  msh << "$EndNodes\n$Elements\n" << n * n * n << "\n";
  int e = 1;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        msh << e++ << " 5 2 1 1 " << id(i, j, k) << " " << id(i + 1, j, k) << " " << id(i + 1, j + 1, k) << " "
            << id(i, j + 1, k) << " " << id(i, j, k + 1) << " " << id(i + 1, j, k + 1) << " "
            << id(i + 1, j + 1, k + 1) << " " << id(i, j + 1, k + 1) << "\n";
  msh << "$EndElements\n";
  msh.close();
  std::string text = std::string(kLame) + R"toml(
[exact]
u = ["1e-3 + 2e-3*x - 1e-3*y + 3e-3*z", "-2e-3 + 1e-3*x + 4e-3*y - 2e-3*z", "5e-4 - 3e-3*x + 1e-3*y + 2e-3*z"]
[fe.mesh]
file = "distorted.msh"
)toml" + kWholeBoundaryExact;
  Solved s = solveScene(text, dir);
  std::cout << "Q1 distorted patch: " << s.problem->mesh().elementCount() << " elements, max nodal error "
            << s.max_error << "\n";
  EXPECT_EQ(s.problem->mesh().elementCount(), size_t(n * n * n));
  EXPECT_LT(s.max_error, 1e-10);
  // The mesh really is distorted: some element is not a cube of side 1/n.
  EXPECT_GT(std::abs(elementVolume(s.problem->mesh(), 21) - 1.0 / (n * n * n)), 1e-4);
}

TEST(FeSolver, SupernodalAndSimplicialCholeskyAgree) {
  std::string text = barLocalScene("hex");
  Solved supernodal = solveScene(text);
  text.replace(text.find("[fe]\n"), 5, "[fe]\nfactorization = \"simplicial\"\n");
  Solved simplicial = solveScene(text);
  double diff = (supernodal.u - simplicial.u).norm() / supernodal.u.norm();
  std::cout << "supernodal vs simplicial CHOLMOD: relative difference " << diff << "\n";
  EXPECT_GT(supernodal.u.norm(), 0);
  EXPECT_LT(diff, 1e-12);
}

// The solver path's diagnostic `name` after the solve, 0 when it reports none.
double solverDiagnostic(const ElasticProblem& problem, const std::string& name) {
  for (const auto& [key, value] : problem.solverDiagnostics())
    if (key == name) return value;
  return 0;
}

TEST(FeSolver, ConditionEstimateOnlyOnRequest) {
  std::string text = barLocalScene("hex");
  Solved plain = solveScene(text);
  EXPECT_GT(solverDiagnostic(*plain.problem, "rcond_estimate"), 0);      // CHOLMOD's, always
  EXPECT_EQ(solverDiagnostic(*plain.problem, "condition_estimate"), 0);  // the power iteration: 20 solves, not paid by default
  text.replace(text.find("[fe]\n"), 5, "[fe]\ncondition_estimate = true\n");
  Solved asked = solveScene(text);
  EXPECT_GT(solverDiagnostic(*asked.problem, "condition_estimate"), 1.0);
  EXPECT_LT((asked.u - plain.u).norm(), 1e-14 * plain.u.norm());
}
