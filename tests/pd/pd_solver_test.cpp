// Nonlocal problem: adjoint against central finite differences of forward,
// direct (CHOLMOD) against matrix-free CG, and the prenotch bond filter.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <regex>
#include <sstream>

#include "obm/pd/nonlocal_problem.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

std::vector<double> randomVector(size_t n, unsigned seed, double scale = 1.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-scale, scale);
  std::vector<double> v(n);
  for (auto& x : v) x = uniform(rng);
  return v;
}

// J(ν) = ½ |d(ν) − t|² (W = I here; the coordinator applies W to the seed).
double objective(NonlocalProblem& problem, const std::vector<double>& nu, const std::vector<double>& target) {
  const auto d = problem.overlapValues(problem.solve(nu));
  double j = 0;
  for (size_t k = 0; k < d.size(); ++k) j += 0.5 * (d[k] - target[k]) * (d[k] - target[k]);
  return j;
}

void checkAdjointOn(const std::string& text, const std::string& solver, double nu_poisson) {
  NonlocalProblem problem(pdtest::read(text, RunMode::kCoupled), nullptr);
  problem.run();
  const size_t nc = problem.controlCount();
  const size_t no = 3 * problem.overlapPoints().size();
  ASSERT_GT(nc, 0u);
  const auto nu = randomVector(nc, 1, 1e-2);
  const auto target = randomVector(no, 2, 1e-2);
  const auto d = problem.overlapValues(problem.solve(nu));
  std::vector<double> residual(no);
  for (size_t k = 0; k < no; ++k) residual[k] = d[k] - target[k];
  const auto gradient = problem.adjoint(residual);
  ASSERT_EQ(gradient.size(), nc);
  for (unsigned trial = 0; trial < 3; ++trial) {
    const auto direction = randomVector(nc, 10 + trial);
    const double eps = 1e-3;
    std::vector<double> plus = nu, minus = nu;
    for (size_t k = 0; k < nc; ++k) {
      plus[k] += eps * direction[k];
      minus[k] -= eps * direction[k];
    }
    const double fd = (objective(problem, plus, target) - objective(problem, minus, target)) / (2 * eps);
    double g = 0;
    for (size_t k = 0; k < nc; ++k) g += gradient[k] * direction[k];
    std::cout << solver << " nu=" << nu_poisson << ": adjoint " << g << " central FD " << fd
              << " relative difference " << std::abs(g - fd) / std::abs(fd) << "\n";
    EXPECT_LT(std::abs(g - fd), 1e-6 * std::abs(fd));
  }
}

}  // namespace

void checkAdjoint(const std::string& solver, double nu_poisson) {
  checkAdjointOn(pdtest::coupledScene(solver, nu_poisson), solver, nu_poisson);
}

TEST(PdAdjoint, MatchesCentralDifferencesDirect) { checkAdjoint("direct", 0.3); }
TEST(PdAdjoint, MatchesCentralDifferencesDirectNu02) { checkAdjoint("direct", 0.2); }
TEST(PdAdjoint, MatchesCentralDifferencesMatrixFree) { checkAdjoint("matrix_free", 0.3); }
TEST(PdAdjoint, MatchesCentralDifferencesLatticeFft) { checkAdjoint("lattice_fft", 0.3); }
TEST(PdAdjoint, MatchesCentralDifferencesLatticeFftNu02) { checkAdjoint("lattice_fft", 0.2); }

// Overlap points in η_D (fixed data), ω and η_c at once.
TEST(PdAdjoint, MatchesCentralDifferencesWithDataPointsInOverlap) {
  for (const char* solver : {"direct", "matrix_free", "lattice_fft"}) {
    const std::string text =
        "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n"
        "[pd]\nspacing = 1.0\nhorizon = 1.5\nsolver = \"" + std::string(solver) + "\"\n"
        "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [12, 6, 6]\n"
        "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 3\"\nu = [\"0.01*y\", \"0\", \"0\"]\n"
        "[[pd.regions]]\nkind = \"control\"\nwhere = \"x > 9\"\n"
        "[[pd.overlap]]\nwhere = \"x > 1\"\n";
    checkAdjointOn(text, solver, 0.3);
  }
}

TEST(PdSolver, DirectAndMatrixFreeAgree) {
  for (double nu_poisson : {0.3, 0.2}) {
    NonlocalProblem direct(pdtest::read(pdtest::coupledScene("direct", nu_poisson), RunMode::kCoupled), nullptr);
    NonlocalProblem free(pdtest::read(pdtest::coupledScene("matrix_free", nu_poisson), RunMode::kCoupled), nullptr);
    direct.run();
    free.run();
    const auto nu = randomVector(direct.controlCount(), 3, 1e-2);
    const Eigen::VectorXd a = direct.solve(nu);
    const Eigen::VectorXd b = free.solve(nu);
    const double difference = (a - b).norm() / a.norm();
    std::cout << "nu=" << nu_poisson << ": direct vs matrix-free relative difference " << difference
              << " (" << free.lastIterations() << " CG iterations)\n";
    EXPECT_LT(difference, 1e-8);
    const auto seed = randomVector(3 * direct.overlapPoints().size(), 4);
    const auto ga = direct.adjoint(seed);
    const auto gb = free.adjoint(seed);
    double num = 0, den = 0;
    for (size_t k = 0; k < ga.size(); ++k) {
      num += (ga[k] - gb[k]) * (ga[k] - gb[k]);
      den += ga[k] * ga[k];
    }
    EXPECT_LT(std::sqrt(num / den), 1e-8);
  }
}

// Prenotch P = {0}×[1,4]×[−2,2] in the bar of §5.2.1 (PD part, coarse).
TEST(PdBondFilter, NoBondCrossesPrenotchAndBondsBesideItAreKept) {
  const std::string base =
      "[material]\nbulk_modulus = 140e3\npoisson_ratio = 0.3\n"
      "[pd]\nspacing = 0.5\nhorizon = 1.0\n"
      "[[pd.boxes]]\nmin = [-5, -4, -2]\nmax = [5, 4, 2]\n"
      "[[pd.regions]]\nkind = \"control\"\nwhere = \"abs(x) >= 3.5\"\n"
      "[[pd.overlap]]\nwhere = \"abs(x) > 2\"\n";
  const std::string notch =
      "[[pd.bond_filters]]\norigin = [0, 1, -2]\nedge_a = [0, 3, 0]\nedge_b = [0, 0, 4]\n";
  auto plain = pdtest::read(base, RunMode::kCoupled);
  auto notched = pdtest::read(base + notch, RunMode::kCoupled);
  const Family all = buildFamilies(plain.points, plain.settings);
  const Family cut = buildFamilies(notched.points, notched.settings);
  // Classify every bond crossing x = 0 by where it meets the plane.
  auto count = [&](const Family& f, const PointCloud& p, size_t& through, size_t& beside) {
    through = beside = 0;
    for (size_t i = 0; i < f.size(); ++i)
      for (int64_t b = f.begin(i); b < f.end(i); ++b) {
        const Vec3& a = p.x[i];
        const Vec3& c = p.x[f.neighbours[b]];
        if (a[0] * c[0] >= 0) continue;
        const double t = a[0] / (a[0] - c[0]);
        const Vec3 q = a + t * (c - a);
        if (q[1] >= 1 && q[1] <= 4) ++through;
        else ++beside;
      }
  };
  size_t through_all, beside_all, through_cut, beside_cut;
  count(all, plain.points, through_all, beside_all);
  count(cut, notched.points, through_cut, beside_cut);
  std::cout << "bonds crossing x=0: without filter " << through_all << " through P, " << beside_all
            << " beside; with filter " << through_cut << " through P, " << beside_cut
            << " beside; filter reports " << cut.cut_by_filter[0] << " cut\n";
  EXPECT_GT(through_all, 0u);
  EXPECT_EQ(through_cut, 0u);
  EXPECT_EQ(beside_cut, beside_all);
  EXPECT_GT(beside_cut, 0u);
  EXPECT_EQ(cut.cut_by_filter[0], through_all);
  EXPECT_EQ(cut.bondCount(), all.bondCount() - through_all);
  // And the notched problem still solves (every point keeps load-carrying bonds).
  NonlocalProblem problem(std::move(notched), nullptr);
  EXPECT_NO_THROW(problem.run());
}

#include <filesystem>

#include "obm/pd/output.hpp"

// The volume constraints written by one run, loaded back as displacements or
// as force densities, reproduce that run's solution (docs/design.md §6).
TEST(PdConstraints, RoundTripDisplacementAndForceModes) {
  const std::string text =
      "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n"
      "[pd]\nspacing = 1.0\nhorizon = 1.5\nbody_force = [\"1\", \"-2*x\", \"0.5*y\"]\n"
      "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [12, 6, 6]\n"
      "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 3\"\nu = [\"0.01*y\", \"0\", \"-0.02*z\"]\n"
      "[[pd.regions]]\nkind = \"control\"\nwhere = \"x > 9\"\n"
      "[[pd.overlap]]\nwhere = \"x > 2\"\n";
  NonlocalProblem original(pdtest::read(text, RunMode::kCoupled), nullptr);
  original.run();
  const auto nu = randomVector(original.controlCount(), 5, 1e-2);
  const Eigen::VectorXd u = original.solve(nu);
  const auto dir = std::filesystem::temp_directory_path() / "pd_constraints_test";
  std::filesystem::create_directories(dir);
  writeConstraints(dir / "pd_constraints.csv", original, u);
  writeSolution(dir, "pd_solution", original, u);
  EXPECT_TRUE(std::filesystem::exists(dir / "pd_solution.h5"));
  EXPECT_TRUE(std::filesystem::exists(dir / "pd_solution.xdmf"));
  const auto constraints = readConstraints(dir / "pd_constraints.csv");
  ASSERT_EQ(constraints.x.size(), original.controlPoints().size());
  for (ConstraintMode mode : {ConstraintMode::kDisplacement, ConstraintMode::kForce}) {
    auto d = pdtest::read(text, RunMode::kStandalone);
    const auto loaded = applyConstraints(d, constraints, mode, "pd_constraints.csv");
    NonlocalProblem again(std::move(d), nullptr);
    again.run();
    const Eigen::VectorXd v = again.solve(loaded);
    const double difference = (v - u).norm() / u.norm();
    std::cout << (mode == ConstraintMode::kForce ? "force" : "displacement")
              << " mode: relative difference to the original run " << difference << "\n";
    EXPECT_LT(difference, 1e-10);
  }
}

#include <Eigen/SparseCholesky>

// CHOLMOD's supernodal factor against Eigen's simplicial LDLᵀ of the same K_FF.
TEST(PdSolver, CholmodAgreesWithSimplicialFactorization) {
  for (double nu_poisson : {0.3, 0.2}) {
    NonlocalProblem problem(pdtest::read(pdtest::coupledScene("direct", nu_poisson), RunMode::kCoupled), nullptr);
    problem.run();
    const auto& k = problem.stiffnessFF();
    const auto b_values = randomVector(size_t(k.rows()), 9);
    const Eigen::VectorXd b = Eigen::Map<const Eigen::VectorXd>(b_values.data(), k.rows());
    const Eigen::VectorXd x = problem.solveFreeSystem(b);
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(k);
    ASSERT_EQ(ldlt.info(), Eigen::Success);
    const Eigen::VectorXd y = ldlt.solve(b);
    const double difference = (x - y).norm() / y.norm();
    const Eigen::VectorXd kx = k.selfadjointView<Eigen::Lower>() * x;
    const double residual = (kx - b).norm() / b.norm();
    std::cout << "nu=" << nu_poisson << ": CHOLMOD vs simplicial " << difference << ", residual "
              << residual << "\n";
    EXPECT_LT(difference, 1e-10);
    EXPECT_LT(residual, 1e-12);
  }
}

// A bond that crosses the filter plane exactly on the rectangle's edge is cut
// or kept the same way as its mirror image, although the lattice makes the
// two differ in the last bits: at h = 1/3 the bar's points x = ±1/6,
// y = 5/6 and 7/6 give crossings at y = 1 ± 1 ulp on the notch's edge y = 1
// (measured: 5 % asymmetry of the paper-size bar before this test).
TEST(PdBondFilter, EdgeCrossingsAreMirrorSymmetric) {
  const Rectangle notch{Vec3(0, 1, -2), Vec3(0, 3, 0), Vec3(0, 0, 4), ""};
  const double h = 1.0 / 3.0;
  auto lattice = [&](double low, int k) { return low + (k + 0.5) * h; };  // as the point builder places them
  int checked = 0;
  for (int i = 10; i < 20; ++i)
    for (int j = 10; j < 20; ++j)
      for (int a = 12; a < 24; ++a)
        for (int b = 12; b < 24; ++b) {
          const Vec3 p(lattice(-5, i), lattice(-4, a), 0.5), q(lattice(-5, j), lattice(-4, b), 0.5);
          const Vec3 mp(lattice(-5, 29 - i), p.y(), p.z()), mq(lattice(-5, 29 - j), q.y(), q.z());
          ASSERT_EQ(notch.cuts(p, q), notch.cuts(mp, mq)) << "bond " << p.transpose() << " -> " << q.transpose();
          ++checked;
        }
  EXPECT_EQ(checked, 14400);
}

// Each CG solve logs one line with its iterations and final relative residual
// (and the true residual when a warm start's answer was checked); the values
// are the solve's own.
TEST(PdSolver, EveryCgSolveLogsItsIterationsAndResidual) {
  for (const char* solver : {"matrix_free", "lattice_fft"}) {
    std::ostringstream log;
    NonlocalProblem problem(pdtest::read(pdtest::coupledScene(solver), RunMode::kCoupled), &log);
    problem.run();
    const double tolerance = problem.discretization().settings.cg_tolerance;
    const std::regex line(R"((forward|adjoint) CG: (\d+) iterations, relative residual ([0-9.e+-]+)( \(true ([0-9.e+-]+)\))?)");
    auto lastLine = [&] {
      const std::string text = log.str();
      const size_t end = text.find_last_of('\n');
      const size_t begin = text.find_last_of('\n', end - 1);
      return text.substr(begin + 1, end - begin - 1);
    };
    auto check = [&](const char* purpose, bool expect_true_residual) {
      const std::string text = lastLine();
      std::smatch m;
      ASSERT_TRUE(std::regex_match(text, m, line)) << text;
      EXPECT_EQ(m[1], purpose) << text;
      EXPECT_EQ(std::stoul(m[2]), problem.lastIterations()) << text;
      EXPECT_GT(problem.lastIterations(), 0u) << text;
      // Printed with 2 significant digits.
      EXPECT_NEAR(std::stod(m[3]), problem.lastRelativeResidual(), 0.051 * problem.lastRelativeResidual()) << text;
      EXPECT_LE(problem.lastRelativeResidual(), tolerance) << text;
      EXPECT_EQ(m[4].matched, expect_true_residual) << text;
      if (m[5].matched) {
        EXPECT_LT(std::stod(m[5]), 10 * tolerance) << text;
      }
    };
    const auto nu = randomVector(problem.controlCount(), 1, 1e-2);
    problem.solve(nu);
    check("forward", false);  // a cold start
    problem.adjoint(randomVector(3 * problem.overlapPoints().size(), 2, 1e-2));
    check("adjoint", false);
    problem.solve(randomVector(problem.controlCount(), 3, 1e-2));
    check("forward", true);  // warm: the answer is checked against K_FF once
    std::cout << solver << ": " << lastLine() << "\n";
  }
}

TEST(PdSolver, ConditionEstimateOnlyOnRequestAndOnlyForDirect) {
  std::string text = pdtest::coupledScene("direct");
  NonlocalProblem plain(pdtest::read(text, RunMode::kCoupled), nullptr);
  plain.run();
  EXPECT_GT(plain.rcondEstimate(), 0);     // CHOLMOD's, always
  EXPECT_EQ(plain.conditionEstimate(), 0);  // the power iteration: 20 solves, not paid by default
  const std::string asked_text = text.replace(text.find("[pd]\n"), 5, "[pd]\ncondition_estimate = true\n");
  NonlocalProblem asked(pdtest::read(asked_text, RunMode::kCoupled), nullptr);
  asked.run();
  EXPECT_GT(asked.conditionEstimate(), 1.0);
  std::string cg = pdtest::coupledScene("matrix_free");
  cg.replace(cg.find("[pd]\n"), 5, "[pd]\ncondition_estimate = true\n");
  try {
    pdtest::read(cg, RunMode::kCoupled);
    FAIL() << "condition_estimate accepted with solver = matrix_free";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("pd.condition_estimate"), std::string::npos) << e.what();
  }
}
