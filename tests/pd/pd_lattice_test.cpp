// The lattice FFT operator (solver = "lattice_fft") against the bond loop:
// the same K to round-off on bodies with free surfaces, a hole, a prenotch,
// partial volumes and every influence function; the stencil families against
// the kd-tree's; patch test, solutions and adjoints through NonlocalProblem.
#include <gtest/gtest.h>

#include <iostream>
#include <random>

#include "obm/errors.hpp"
#include "obm/pd/lattice.hpp"
#include "obm/pd/lattice_operator.hpp"
#include "obm/pd/lps_operator.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

TEST(LatticeFamilies, EqualTheKdTreeFamilies) {
  for (const char* quadrature : {"full", "partial"}) {
    auto d = pdtest::read(pdtest::cutBody("smooth", quadrature, "matrix_free"), RunMode::kStandalone);
    const Family tree = buildFamilies(d.points, d.settings);
    const LatticeFamilies lattice = buildLatticeFamilies(d.points, d.settings, buildStencil(d.settings), LatticeSites(d.points), false);
    ASSERT_EQ(lattice.family.offsets, tree.offsets) << quadrature;
    EXPECT_EQ(lattice.family.neighbours, tree.neighbours) << quadrature;
    EXPECT_EQ(lattice.family.cut_by_filter, tree.cut_by_filter) << quadrature;
    double weight = 0, m = 0;
    for (size_t b = 0; b < tree.bondCount(); ++b)
      weight = std::max(weight, std::abs(lattice.family.weight[b] - tree.weight[b]) / tree.weight[b]);
    for (size_t i = 0; i < tree.size(); ++i) m = std::max(m, std::abs(lattice.family.m[i] - tree.m[i]) / tree.m[i]);
    EXPECT_LT(weight, 1e-13) << quadrature;
    EXPECT_LT(m, 1e-13) << quadrature;
    EXPECT_GT(lattice.full_count, 0u);
    EXPECT_LT(lattice.full_count, d.points.size());
  }
}

TEST(LatticeFft, SameOperatorAsTheBondLoopForEveryInfluenceAndQuadrature) {
  for (const char* influence : {"smooth", "constant", "inverse_distance"})
    for (const char* quadrature : {"full", "partial"}) {
      auto d = pdtest::read(pdtest::cutBody(influence, quadrature, "lattice_fft"), RunMode::kStandalone);
      const Family family = buildFamilies(d.points, d.settings);
      const LpsOperator loop(d.points, family, d.settings.material);
      const LatticeLpsOperator fft(d.points, d.settings);
      ASSERT_GT(fft.fullCount(), 0u);
      const Eigen::VectorXd u = pdtest::randomField(d.points.size(), 11);
      const auto [apply, theta, blocks] = pdtest::fftAgainstLoop(fft, loop, u);
      // Adjoint identity vᵀ K u = uᵀ K v.
      const Eigen::VectorXd v = pdtest::randomField(d.points.size(), 12);
      const double vku = v.dot(fft.apply(u)), ukv = u.dot(fft.apply(v));
      const double symmetry = std::abs(vku - ukv) / (fft.apply(u).norm() * v.norm());
      std::cout << influence << "/" << quadrature << ": " << fft.fullCount() << " of " << d.points.size()
                << " points full; |K_fft u − K_loop u|/|K u| = " << apply << ", θ " << theta
                << ", diagonal blocks " << blocks << ", |vᵀKu − uᵀKv| " << symmetry << "\n";
      EXPECT_LT(apply, 1e-12) << influence << " " << quadrature;
      EXPECT_LT(theta, 1e-12) << influence << " " << quadrature;
      EXPECT_LT(blocks, 1e-12) << influence << " " << quadrature;
      EXPECT_LT(symmetry, 1e-12) << influence << " " << quadrature;
    }
}

TEST(LatticeFft, PatchTestGeneralAffineFieldNu02OffOriginBox) {
  // An off-origin non-cubic box, η = everything but a central box, values
  // from a general affine field: the free points reproduce it, with either
  // preconditioner.
  for (const char* preconditioner : {"reflected", "circulant"}) {
  std::string text =
      "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.2\n"
      "[exact]\nu = [\"1e-3 + 2e-3*x - 3e-3*y + 4e-3*z\", \"-5e-3 + 6e-3*x + 7e-3*y - 8e-3*z\","
      " \"9e-3 - 1e-2*x + 1.1e-2*y + 1.2e-2*z\"]\n"
      "[pd]\nspacing = 1.0\nhorizon = 3.015\nsolver = \"lattice_fft\"\ncg_tolerance = 1e-13\n"
      "[[pd.boxes]]\nmin = [-3, 5, 2]\nmax = [16, 20, 19]\n"
      "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"1\"\n"
      "[[pd.regions]]\nkind = \"free\"\nwhere = { box = [3, 11, 8, 10, 14, 13] }\n";
  text.insert(text.find("cg_tolerance"), "preconditioner = \"" + std::string(preconditioner) + "\"\n");
  NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
  problem.run();
  const Eigen::VectorXd u = problem.solve({});
  double e2 = 0, x2 = 0;
  for (size_t i = 0; i < problem.points().size(); ++i) {
    if (problem.points().region[i] != Region::kFree) continue;
    e2 += (u.segment<3>(3 * i) - problem.points().exact[i]).squaredNorm();
    x2 += problem.points().exact[i].squaredNorm();
  }
  std::cout << "lattice_fft patch, " << preconditioner << " preconditioner: relative error " << std::sqrt(e2 / x2)
            << " after " << problem.lastIterations() << " CG iterations\n";
  EXPECT_LT(std::sqrt(e2 / x2), 1e-10) << preconditioner;
  }
}

TEST(LatticeFft, PreconditionerKeyOutsideLatticeFftIsAnErrorNamingTheKey) {
  std::string text = pdtest::coupledScene("matrix_free");
  text.insert(text.find("[[pd.boxes]]"), "preconditioner = \"reflected\"\n");
  try {
    (void)pdtest::read(text, RunMode::kCoupled);
    FAIL() << "no ConfigError";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("pd.preconditioner: applies to solver = \"lattice_fft\" only"),
              std::string::npos)
        << e.what();
  }
}

TEST(LatticeFft, SolutionsAndAdjointsAgreeWithTheDirectPath) {
  for (double nu : {0.3, 0.2}) {
    NonlocalProblem direct(pdtest::read(pdtest::coupledScene("direct", nu), RunMode::kCoupled), nullptr);
    NonlocalProblem fft(pdtest::read(pdtest::coupledScene("lattice_fft", nu), RunMode::kCoupled), nullptr);
    direct.run();
    fft.run();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> uniform(-1e-3, 1e-3);
    std::vector<double> controls(direct.controlCount()), seed(3 * direct.overlapPoints().size());
    for (auto& c : controls) c = uniform(rng);
    for (auto& s : seed) s = uniform(rng);
    const Eigen::VectorXd u_direct = direct.solve(controls);
    const Eigen::VectorXd u_fft = fft.solve(controls);
    const std::vector<double> g_direct = direct.adjoint(seed), g_fft = fft.adjoint(seed);
    const double du = pdtest::relative(u_fft, u_direct);
    const double dg = pdtest::relative(Eigen::Map<const Eigen::VectorXd>(g_fft.data(), Eigen::Index(g_fft.size())),
                               Eigen::Map<const Eigen::VectorXd>(g_direct.data(), Eigen::Index(g_direct.size())));
    std::cout << "nu " << nu << ": lattice_fft vs direct: solution " << du << ", adjoint " << dg << "\n";
    // CG stops at |r| ≤ 1e-12 |rhs|; K_FF's condition number here is O(10²).
    EXPECT_LT(du, 1e-9);
    EXPECT_LT(dg, 1e-9);
    // A warm start from the previous answer takes no iteration for the same controls.
    (void)fft.solve(controls);
    EXPECT_EQ(fft.lastIterations(), 0u);
    // Seeds that shrink by orders of magnitude (as a coupled run converges)
    // keep their accuracy: the warm start is scaled, not taken as it is.
    for (double scale : {1e-3, 1e-6, 1e-9}) {
      std::vector<double> small(seed.size());
      for (auto& v : small) v = scale * uniform(rng);  // a new direction, much smaller
      const std::vector<double> a = direct.adjoint(small), b = fft.adjoint(small);
      const double d = pdtest::relative(Eigen::Map<const Eigen::VectorXd>(b.data(), Eigen::Index(b.size())),
                                Eigen::Map<const Eigen::VectorXd>(a.data(), Eigen::Index(a.size())));
      std::cout << "  adjoint seed × " << scale << ": lattice_fft vs direct " << d << " ("
                << fft.lastIterations() << " CG iterations)\n";
      EXPECT_LT(d, 1e-9) << scale;
    }
  }
}

TEST(LatticeFft, SpacingThatDoesNotDivideTheBoxIsAnErrorNamingTheKey) {
  std::string text = pdtest::coupledScene("lattice_fft");
  text.replace(text.find("max = [12, 6, 6]"), 16, "max = [12.4, 6, 6]");
  try {
    (void)pdtest::read(text, RunMode::kCoupled);
    FAIL() << "no ConfigError";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("pd.spacing: does not divide the extent of pd.boxes in x"),
              std::string::npos)
        << e.what();
  }
}

TEST(LatticeFft, WarmStartKeepsItsAccuracyWhenSeedsShrink) {
  // A coupled run's adjoint seeds shrink by orders of magnitude as it
  // converges. Each adjoint starts from the previous one's answer; taken as
  // it is, that start would leave a true residual at round-off of |K||x₀|
  // (measured before the fix: 2e-5 relative at a seed 1e-9 times the last).
  const std::string text =
      "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n"
      "[pd]\nspacing = 1.0\nhorizon = 3.015\nsolver = \"lattice_fft\"\n"
      "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [40, 8, 8]\n"
      "[[pd.regions]]\nkind = \"control\"\nwhere = \"x < 7\"\n"  // a cantilever: soft, so K_FF is ill-conditioned
      "[[pd.overlap]]\nwhere = \"x > 6 && x < 20\"\n";
  NonlocalProblem warm(pdtest::read(text, RunMode::kCoupled), nullptr);
  warm.run();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uniform(-1, 1);
  std::vector<double> seed(3 * warm.overlapPoints().size());
  for (auto& s : seed) s = uniform(rng);
  for (double scale : {1e-3, 1e-6, 1e-9}) {
    for (auto& s : seed) s = uniform(rng);
    (void)warm.adjoint(seed);
    for (auto& s : seed) s *= scale;  // the same seed, much smaller
    NonlocalProblem cold(pdtest::read(text, RunMode::kCoupled), nullptr);
    cold.run();
    const std::vector<double> a = cold.adjoint(seed), b = warm.adjoint(seed);
    const double d = pdtest::relative(Eigen::Map<const Eigen::VectorXd>(b.data(), Eigen::Index(b.size())),
                              Eigen::Map<const Eigen::VectorXd>(a.data(), Eigen::Index(a.size())));
    std::cout << "seed × " << scale << ": warm-started against cold-started adjoint " << d << "\n";
    EXPECT_LT(d, 1e-9) << scale;
  }
}
