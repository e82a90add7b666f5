// LPS operator: patch test, assembled K against a loop over bonds, symmetry,
// and the quadratic consistency study of docs/design.md §2.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "obm/pd/lps_operator.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

double relativeErrorInFree(const NonlocalProblem& problem, const Eigen::VectorXd& u) {
  double e2 = 0, x2 = 0;
  const PointCloud& p = problem.points();
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.region[i] != Region::kFree) continue;
    e2 += (u.segment<3>(3 * i) - p.exact[i]).squaredNorm();
    x2 += p.exact[i].squaredNorm();
  }
  return std::sqrt(e2 / x2);
}

void runPatch(double nu, const std::string& quadrature, const std::string& solver = "direct") {
  // Partial volumes reach δ + h/2, so the interior needs a thicker η.
  const bool partial = quadrature == "partial";
  const int n = partial ? 17 : 15;
  std::string text = pdtest::patchScene(n, partial ? 7 : 6, partial ? 10 : 9, nu, quadrature);
  text.replace(text.find("[pd]\n"), 5, "[pd]\nsolver = \"" + solver + "\"\ncg_tolerance = 1e-13\n");
  auto d = pdtest::read(text, RunMode::kStandalone);
  NonlocalProblem problem(std::move(d), nullptr);
  problem.run();
  ASSERT_EQ(problem.points().count(Region::kFree), 27u);
  const Eigen::VectorXd u = problem.solve({});
  const double error = relativeErrorInFree(problem, u);
  std::cout << "patch nu=" << nu << " " << quadrature << " " << solver << ": relative error in omega " << error
            << "\n";
  EXPECT_LT(error, 1e-10);
}

}  // namespace

TEST(LpsPatch, AffineFieldExactNu03Full) { runPatch(0.3, "full"); }
TEST(LpsPatch, AffineFieldExactNu02Full) { runPatch(0.2, "full"); }  // 3K − 5G < 0
TEST(LpsPatch, AffineFieldExactNu03Partial) { runPatch(0.3, "partial"); }
TEST(LpsPatch, AffineFieldExactNu02Partial) { runPatch(0.2, "partial"); }
TEST(LpsPatch, AffineFieldExactNu03FullLatticeFft) { runPatch(0.3, "full", "lattice_fft"); }
TEST(LpsPatch, AffineFieldExactNu02PartialLatticeFft) { runPatch(0.2, "partial", "lattice_fft"); }

// K u (forces) must equal −V_i L_i from the force formula, and K must be symmetric,
// on a body with free surfaces (m_i varies) and a prenotch.
TEST(LpsOperator, AssembledMatchesBondLoopAndIsSymmetric) {
  for (const char* quadrature : {"full", "partial"}) {
    const std::string text =
        "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.2\n"
        "[pd]\nspacing = 1.0\nhorizon = 2.015\nquadrature = \"" + std::string(quadrature) +
        "\"\n[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [8, 7, 6]\n"
        "[[pd.bond_filters]]\norigin = [4, 3, 0]\nedge_a = [0, 4, 0]\nedge_b = [0, 0, 6]\n"
        "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 1\"\nu = [\"0\", \"0\", \"0\"]\n";
    auto d = pdtest::read(text, RunMode::kStandalone);
    Family family = buildFamilies(d.points, d.settings);
    LpsOperator op(d.points, family, d.settings.material);
    std::vector<char> all(d.points.size(), 1);
    const Eigen::SparseMatrix<double> k = op.assemble(all);  // column-major copy
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> uniform(-1, 1);
    Eigen::VectorXd u(3 * d.points.size());
    for (auto& v : u) v = uniform(rng);
    const Eigen::VectorXd ku = k * u;
    Eigen::VectorXd loop = op.forceDensityByBondLoop(u);
    for (size_t i = 0; i < d.points.size(); ++i) loop.segment<3>(3 * i) *= -d.points.volume[i];
    const double mismatch = (ku - loop).norm() / loop.norm();
    const double free_apply = (op.apply(u) - ku).norm() / ku.norm();
    const Eigen::SparseMatrix<double> kt = k.transpose();
    const double asymmetry = (k - kt).norm() / k.norm();
    std::cout << quadrature << ": |Ku - (-V L)|/|V L| = " << mismatch
              << ", matrix-free vs assembled " << free_apply << ", |K - K^T|/|K| = " << asymmetry
              << "\n";
    EXPECT_LT(mismatch, 1e-13);
    EXPECT_LT(free_apply, 1e-13);
    EXPECT_LT(asymmetry, 1e-14);
  }
}

// u = (x², 0, 0): L = 2(λ + 2μ) e_x (paper eq. 6, docs/design.md §2). δ fixed, h → 0.
TEST(LpsConsistency, QuadraticFieldConvergesForDefaultQuadrature) {
  const double delta = 1.0;
  const double lambda = 109.62, mu = 73.08;
  const double expected = 2 * (lambda + 2 * mu);
  struct Case {
    const char* influence;
    const char* quadrature;
  };
  std::vector<double> default_errors;
  for (Case c : {Case{"smooth", "full"}, Case{"constant", "full"}, Case{"smooth", "partial"}}) {
    std::vector<double> errors;
    std::vector<double> hs;
    for (int ratio : {2, 3, 4, 5}) {
      const double h = delta / ratio;
      // A ball of radius 2·reach around the origin holds every point the force
      // at the origin depends on (θ_j of its neighbours); the origin is a point.
      Discretization d;
      d.settings.spacing = h;
      d.settings.horizon = delta;
      d.settings.influence =
          std::string(c.influence) == "smooth" ? InfluenceKind::kSmooth : InfluenceKind::kConstant;
      d.settings.quadrature = std::string(c.quadrature) == "full" ? QuadratureKind::kFull
                                                                  : QuadratureKind::kPartial;
      d.settings.material = obm::Material::fromLame(lambda, mu);
      d.settings.deriveQuadratureAndConstants();
      const double radius = 2 * (delta + h) + 1e-9;
      const int k_max = int(std::ceil(radius / h));
      for (int iz = -k_max; iz <= k_max; ++iz)
        for (int iy = -k_max; iy <= k_max; ++iy)
          for (int ix = -k_max; ix <= k_max; ++ix) {
            const Vec3 x = h * Vec3(ix, iy, iz);
            if (x.norm() > radius) continue;
            d.points.x.push_back(x);
            d.points.volume.push_back(h * h * h);
            d.points.exact.push_back(Vec3(x[0] * x[0], 0, 0));
          }
      Family family = buildFamilies(d.points, d.settings);
      LpsOperator op(d.points, family, d.settings.material);
      Eigen::VectorXd u(3 * d.points.size());
      size_t centre = 0;
      for (size_t i = 0; i < d.points.size(); ++i) {
        u.segment<3>(3 * i) = d.points.exact[i];
        if (d.points.x[i].norm() < d.points.x[centre].norm()) centre = i;
      }
      ASSERT_LT(d.points.x[centre].norm(), 1e-9);
      const Eigen::VectorXd L = op.forceDensityByBondLoop(u);
      const double error = (L.segment<3>(3 * centre) - Vec3(expected, 0, 0)).norm() / expected;
      errors.push_back(error);
      hs.push_back(h);
    }
    std::cout << c.influence << "/" << c.quadrature << " (delta = 1):";
    for (size_t k = 0; k < errors.size(); ++k) {
      std::cout << "  h=" << hs[k] << " err=" << errors[k];
      if (k > 0) std::cout << " rate=" << std::log(errors[k - 1] / errors[k]) / std::log(hs[k - 1] / hs[k]);
    }
    std::cout << "\n";
    if (std::string(c.influence) == "smooth" && std::string(c.quadrature) == "full")
      default_errors = errors;
  }
  // The default (smooth influence, full volumes) converges monotonically.
  ASSERT_EQ(default_errors.size(), 4u);
  for (size_t k = 1; k < default_errors.size(); ++k) EXPECT_LT(default_errors[k], default_errors[k - 1]);
  EXPECT_LT(default_errors.back(), 2e-3);
}
