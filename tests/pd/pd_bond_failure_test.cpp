// Bond failure (docs/design.md §2.13): the G_c relation against closed forms
// and against the energy a cut plane releases on a lattice; every serial
// path breaks the same bonds as a dense bond-loop reference; bad
// [pd.failure] and [pd.load_path] data are refused naming the key.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "obm/errors.hpp"
#include "obm/pd/bond_failure.hpp"
#include "obm/pd/lattice.hpp"
#include "obm/pd/lps_operator.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

Settings settingsFor(const std::string& influence, double horizon, double spacing, double nu) {
  const std::string text = "[material]\nbulk_modulus = 140.0\npoisson_ratio = " + std::to_string(nu) +
                           "\n[pd]\nspacing = " + std::to_string(spacing) + "\nhorizon = " + std::to_string(horizon) +
                           "\n" + pdtest::influenceLines(influence) +
                           "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n"
                           "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"1\"\nu = [\"0\", \"0\", \"0\"]\n";
  auto scene = obm::scene::Scene::parse(text);
  return readDiscretization(scene, RunMode::kStandalone, /*build_points=*/false).settings;
}

// The discrete LPS energy of docs/design.md §2.5, point by point, from a
// family (its m as stored): V_i [(3K − 5G)/6 θ_i² + 15G/(2 m_i) Σ ω e² V_ij].
std::vector<double> pointEnergies(const PointCloud& p, const Family& f, const obm::Material& material,
                                  const Eigen::VectorXd& u) {
  const double K = material.bulk_modulus, G = material.shear_modulus;
  std::vector<double> energy(p.size(), 0.0);
  for (size_t i = 0; i < p.size(); ++i) {
    double theta = 0, bond = 0;
    for (int64_t b = f.begin(i); b < f.end(i); ++b) {
      const size_t j = size_t(f.neighbours[size_t(b)]);
      const Vec3 xi = p.x[j] - p.x[i];
      const double e = xi.dot(u.segment<3>(3 * Eigen::Index(j)) - u.segment<3>(3 * Eigen::Index(i))) / xi.norm();
      theta += f.weight[size_t(b)] * e * xi.norm();
      bond += f.weight[size_t(b)] * e * e;
    }
    theta *= 3 / f.m[i];
    energy[i] = p.volume[i] * ((3 * K - 5 * G) / 6 * theta * theta + 15 * G / (2 * f.m[i]) * bond);
  }
  return energy;
}

}  // namespace

// β(z) and its integrals in closed form (docs/design.md §2.13): for ω = 1,
// β = 1/2 − 5t/8 + t⁵/8, I₁ = 5δ/24, I₂ = δ ∫β²; for ω = 1/r,
// β = 1/2 − 2t/3 + t⁴/6, I₁ = δ/5, I₂ = 26δ/405 (t = z/δ).
TEST(BondFailure, CutMomentsMatchClosedForms) {
  const double delta = 2.5;
  const Settings constant = settingsFor("constant", delta, 0.5, 0.3);
  const CutMoments c = cutMoments(constant);
  EXPECT_NEAR(c.m, 4 * M_PI / 5 * std::pow(delta, 5), 1e-12 * c.m);
  EXPECT_NEAR(c.linear, 5 * delta / 24, 1e-13 * delta);
  const double constant_i2 = 1.0 / 4 + 25.0 / 192 + 1.0 / 704 - 5.0 / 16 + 1.0 / 48 - 10.0 / 448;
  EXPECT_NEAR(c.quadratic, constant_i2 * delta, 1e-12 * delta);
  const CutMoments r = cutMoments(settingsFor("inverse_distance", delta, 0.5, 0.3));
  EXPECT_NEAR(r.linear, delta / 5, 1e-13 * delta);
  EXPECT_NEAR(r.quadratic, 26 * delta / 405, 1e-12 * delta);
}

// Madenci & Oterkus' relation for ω = δ/|ξ|, G_c = (3μ + (3/4)⁴(K − 5μ/3)) δ s_c²,
// has the bond term this one has: where the dilatation term vanishes
// (3K = 5G, ν = 1/4) both are 3μδ.
TEST(BondFailure, RelationAgreesWithMadenciOterkusWhereTheDilatationTermVanishes) {
  const double delta = 1.7;
  const Settings s = settingsFor("inverse_distance", delta, 0.5, 0.25);
  const double c = energyReleaseCoefficient(cutMoments(s), s.material);
  EXPECT_NEAR(c, 3 * s.material.shear_modulus * delta, 1e-11 * c);
  const double g_c = 0.02;
  EXPECT_NEAR(calibratedCriticalStretch(g_c, s, "test"), std::sqrt(g_c / (3 * s.material.shear_modulus * delta)),
              1e-12);
}

TEST(BondFailure, RelationRefusesAMaterialWhoseCutReleasesNoEnergy) {
  const Settings s = settingsFor("smooth", 1.0, 0.5, 0.0);  // C < 0 at ν = 0 (docs/design.md §2.13)
  try {
    calibratedCriticalStretch(0.01, s, "pd.failure.fracture_energy");
    FAIL() << "no ConfigError";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("pd.failure.fracture_energy"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("critical_stretch"), std::string::npos) << e.what();
  }
}

// A lattice stretched homogeneously (u = s x, every bond at stretch s); all
// bonds crossing the plane z = Lz/2 are broken, m kept. The energy released
// by the points of the columns whose families are whole (away from the
// lateral faces) per unit area must be C s². Its deviation is the lattice's
// quadrature error of the moments, measured here (docs/design.md §2.13).
TEST(BondFailure, EnergyReleasedByACutPlaneIsFractureEnergyTimesArea) {
  struct Case {
    std::string influence;
    double delta_over_h, tolerance;
  };
  // Tolerances: the deviations measured (docs/design.md §2.13 lists them),
  // rounded up by about a fifth. With the smooth influence they shrink
  // monotonically as δ/h grows, which is checked too; the constant one's
  // quadrature is erratic (§2.6), and so is its deviation.
  const std::vector<Case> cases{{"constant", 3.015, 0.03},         {"inverse_distance", 3.015, 0.022},
                                {"smooth", 3.015, 0.053},          {"parabolic_decay", 3.015, 0.06},
                                {"gaussian", 3.015, 0.06},         {"expression:1 - r/delta", 3.015, 0.061},
                                {"constant", 4.015, 0.042},        {"smooth", 4.015, 0.027},
                                {"smooth", 5.015, 0.018},          {"smooth", 6.015, 0.0135}};
  std::vector<double> smooth_deviations;
  for (const Case& c : cases) {
    const double h = 1.0, delta = c.delta_over_h * h;
    const int reach = int(std::floor(delta));
    const int lateral = 2 * reach + 4, height = 4 * reach + 2;
    const std::string text =
        "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n[pd]\nspacing = 1.0\nhorizon = " +
        std::to_string(delta) + "\n" + pdtest::influenceLines(c.influence) + "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [" +
        std::to_string(lateral) + ", " + std::to_string(lateral) + ", " + std::to_string(height) +
        "]\n";
    const Discretization d = pdtest::read(text, RunMode::kStandalone);
    const PointCloud& p = d.points;
    const Family family = buildFamilies(p, d.settings);
    const double plane = 0.5 * height;
    BondList crossing;
    for (size_t i = 0; i < p.size(); ++i)
      for (int64_t b = family.begin(i); b < family.end(i); ++b) {
        const int32_t j = family.neighbours[size_t(b)];
        if (j > int32_t(i) && (p.x[i][2] - plane) * (p.x[size_t(j)][2] - plane) < 0) crossing.emplace_back(int32_t(i), j);
      }
    const Family cut = withoutBonds(family, crossing);
    const double s = 1e-3;
    Eigen::VectorXd u(Eigen::Index(3 * p.size()));
    for (size_t i = 0; i < p.size(); ++i) u.segment<3>(3 * Eigen::Index(i)) = s * p.x[i];
    const std::vector<double> before = pointEnergies(p, family, d.settings.material, u);
    const std::vector<double> after = pointEnergies(p, cut, d.settings.material, u);
    // The operator built on the cut family stores the same energy: ½ uᵀ K u.
    const LpsOperator cut_operator(p, cut, d.settings.material);
    double after_total = 0;
    for (double e : after) after_total += e;
    EXPECT_NEAR(0.5 * u.dot(cut_operator.apply(u)), after_total, 1e-10 * after_total) << c.influence;
    double released = 0;
    size_t columns = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      const bool inner = p.x[i][0] > reach && p.x[i][0] < lateral - reach && p.x[i][1] > reach &&
                         p.x[i][1] < lateral - reach;
      if (!inner) continue;
      released += before[i] - after[i];
      if (std::abs(p.x[i][2] - (plane + 0.5)) < 1e-9) ++columns;
    }
    const double area = double(columns) * h * h;
    const double expected = energyReleaseCoefficient(cutMoments(d.settings), d.settings.material) * s * s;
    const double deviation = released / area / expected - 1;
    std::cout << "cut plane, " << c.influence << ", delta/h = " << c.delta_over_h
              << ": released / (G_c area) - 1 = " << deviation << "\n";
    EXPECT_LT(std::abs(deviation), c.tolerance) << c.influence << " at δ/h = " << c.delta_over_h;
    if (c.influence == "smooth") smooth_deviations.push_back(std::abs(deviation));
  }
  for (size_t k = 1; k < smooth_deviations.size(); ++k)
    EXPECT_LT(smooth_deviations[k], smooth_deviations[k - 1]) << "the lattice's error must shrink as δ/h grows";
}

TEST(BondFailure, WithoutBondsKeepsWeightedVolumesAndSymmetry) {
  const Discretization d = pdtest::read(pdtest::cutBody("smooth", "full", "direct"), RunMode::kStandalone);
  const Family family = buildFamilies(d.points, d.settings);
  const BondList broken{{0, family.neighbours[size_t(family.begin(0))]}, {5, family.neighbours[size_t(family.end(5) - 1)]}};
  const Family cut = withoutBonds(family, broken);
  EXPECT_EQ(cut.bondCount(), family.bondCount() - 4);
  EXPECT_EQ(cut.m, family.m);
  EXPECT_NO_THROW(LpsOperator(d.points, cut, d.settings.material));  // throws on asymmetric families
}

namespace {

const std::string kFailure = "[pd.failure]\ncritical_stretch = 0.0042\ncrack_tip = [8, 5, 1.5]\n";

struct Equilibrium {
  BondList broken;
  Eigen::VectorXd u;
  size_t resolves = 0;
};

// One load, bonds broken and equilibrium found again until none breaks, on
// the scene's solver path.
Equilibrium breakOnPath(const std::string& solver, const FailureSettings& settings) {
  NonlocalProblem problem(pdtest::read(pdtest::dcbScene(solver, kFailure, 12), RunMode::kStandalone), nullptr);
  problem.run();
  BondFailure failure(problem.points(), problem.discretization().settings, settings);
  Equilibrium e;
  for (;;) {
    e.u = problem.solve({});
    const BondList breaking = failure.overThreshold(e.u);
    if (breaking.empty()) break;
    failure.markBroken(breaking);
    problem.removeBonds(breaking);
    ++e.resolves;
  }
  e.broken = failure.broken();
  return e;
}

// The same with K from the force formula (forceDensityByBondLoop, column by
// column, on the kd-tree families without the broken bonds) and a dense solve.
Equilibrium breakByBondLoopReference(const FailureSettings& settings) {
  const Discretization d = pdtest::read(pdtest::dcbScene("direct", kFailure, 12), RunMode::kStandalone);
  const PointCloud& p = d.points;
  const size_t n = p.size();
  const Family initial = buildFamilies(p, d.settings);
  BondFailure failure(p, d.settings, settings);
  std::vector<Eigen::Index> free_dofs;
  Eigen::VectorXd known = Eigen::VectorXd::Zero(Eigen::Index(3 * n));
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      if (p.region[i] == Region::kFree) free_dofs.push_back(Eigen::Index(3 * i + c));
      else known[Eigen::Index(3 * i + c)] = p.prescribed[i][c];
    }
  Equilibrium e;
  for (;;) {
    const Family family = withoutBonds(initial, failure.broken());
    const LpsOperator loop(p, family, d.settings.material);
    Eigen::MatrixXd k(Eigen::Index(3 * n), Eigen::Index(3 * n));
    for (Eigen::Index col = 0; col < k.cols(); ++col) {
      Eigen::VectorXd unit = Eigen::VectorXd::Zero(k.rows());
      unit[col] = 1;
      const Eigen::VectorXd l = loop.forceDensityByBondLoop(unit);
      for (size_t i = 0; i < n; ++i) k.block<3, 1>(Eigen::Index(3 * i), col) = -p.volume[i] * l.segment<3>(3 * Eigen::Index(i));
    }
    const Eigen::Index nf = Eigen::Index(free_dofs.size());
    Eigen::MatrixXd k_ff(nf, nf);
    Eigen::VectorXd rhs(nf);
    const Eigen::VectorXd k_known = k * known;
    for (Eigen::Index a = 0; a < nf; ++a) {
      rhs[a] = -k_known[free_dofs[size_t(a)]];
      for (Eigen::Index b = 0; b < nf; ++b) k_ff(a, b) = k(free_dofs[size_t(a)], free_dofs[size_t(b)]);
    }
    const Eigen::VectorXd u_free = k_ff.ldlt().solve(rhs);
    e.u = known;
    for (Eigen::Index a = 0; a < nf; ++a) e.u[free_dofs[size_t(a)]] = u_free[a];
    const BondList breaking = failure.overThreshold(e.u);
    if (breaking.empty()) break;
    failure.markBroken(breaking);
    ++e.resolves;
  }
  e.broken = failure.broken();
  return e;
}

}  // namespace

TEST(BondFailure, EveryPathBreaksTheBondsOfTheBondLoopReference) {
  // The threshold below the largest stretch of the intact body, so that
  // bonds break in several rounds before equilibrium holds.
  FailureSettings f;
  f.critical_stretch = 1;
  {
    NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", kFailure, 12), RunMode::kStandalone), nullptr);
    problem.run();
    f.critical_stretch = 0.6 * BondFailure(problem.points(), problem.discretization().settings, f)
                                   .largestStretchRatio(problem.solve({}));
  }
  const Equilibrium reference = breakByBondLoopReference(f);
  // The scene must exercise the rule: several rounds, bonds in each.
  ASSERT_GE(reference.resolves, 2u);
  ASSERT_GE(reference.broken.size(), 10u);
  std::cout << "reference: " << reference.broken.size() << " bonds broken in " << reference.resolves
            << " re-solves\n";
  for (const std::string solver : {"direct", "matrix_free", "lattice_fft"}) {
    const Equilibrium e = breakOnPath(solver, f);
    EXPECT_EQ(e.broken, reference.broken) << solver;
    EXPECT_EQ(e.resolves, reference.resolves) << solver;
    EXPECT_LT(pdtest::relative(e.u, reference.u), 1e-9) << solver;
  }
}

namespace {

std::string readError(const std::string& text, RunMode mode = RunMode::kStandalone) {
  try {
    pdtest::read(text, mode);
  } catch (const obm::ConfigError& e) {
    return e.what();
  }
  return "no ConfigError";
}

std::string withTables(const std::string& tables, const std::string& solver = "direct") {
  return pdtest::dcbScene(solver, tables, 12);
}

}  // namespace

TEST(BondFailureScene, BadThresholdsAreRefusedNamingTheKey) {
  for (const std::string value : {"-0.01", "0.0", "nan", "inf"}) {
    for (const std::string key : {"critical_stretch", "fracture_energy"}) {
      const std::string m = readError(withTables("[pd.failure]\n" + key + " = " + value + "\n"));
      EXPECT_NE(m.find("pd.failure." + key), std::string::npos) << key << " = " << value << ": " << m;
    }
  }
  const std::string both = readError(withTables("[pd.failure]\ncritical_stretch = 0.01\nfracture_energy = 0.01\n"));
  EXPECT_NE(both.find("pd.failure.fracture_energy: give either critical_stretch or fracture_energy"), std::string::npos)
      << both;
  const std::string none = readError(withTables("[pd.failure]\ncrack_tip = [8, 5, 1.5]\n"));
  EXPECT_NE(none.find("pd.failure.critical_stretch: bond failure needs"), std::string::npos) << none;
}

TEST(BondFailureScene, BadLoadPathsAreRefusedNamingTheKey) {
  const std::string failure = "[pd.failure]\ncritical_stretch = 0.01\n";
  const std::vector<std::pair<std::string, std::string>> cases{
      {"[pd.load_path]\nsteps = 0\n", "pd.load_path.steps"},
      {"[pd.load_path]\nsteps = -3\n", "pd.load_path.steps"},
      {"[pd.load_path]\nfactors = []\n", "pd.load_path.factors"},
      {"[pd.load_path]\nfactors = [1, nan]\n", "pd.load_path.factors"},
      {"[pd.load_path]\nfactors = [1, inf]\n", "pd.load_path.factors"},
      {"[pd.load_path]\nmax_factor = 2\n", "pd.load_path.steps"},
      {"[pd.load_path]\nsteps = 3\nmax_factor = nan\n", "pd.load_path.max_factor"},
      {"[pd.load_path]\nsteps = 3\nfactors = [1]\n", "pd.load_path.factors"},
      {"[pd.load_path]\nsteps = 3\nloaded_where = \"x <\"\n", "pd.load_path.loaded_where"},
  };
  for (const auto& [table, key] : cases) {
    const std::string m = readError(withTables(failure + table));
    EXPECT_NE(m.find(key), std::string::npos) << table << ": " << m;
  }
  const std::string alone = readError(withTables("[pd.load_path]\nsteps = 3\n"));
  EXPECT_NE(alone.find("pd.load_path: a load path needs [pd.failure]"), std::string::npos) << alone;
}

TEST(BondFailureScene, PathsThatCannotCarryFailureAreRefused) {
#ifdef OBM_HAVE_PETSC
  for (const std::string solver : {"petsc_matrix_free", "mumps"}) {
    const std::string m = readError(withTables("[pd.failure]\ncritical_stretch = 0.01\n", solver));
    EXPECT_NE(m.find("pd.solver: \"" + solver + "\" cannot carry [pd.failure]"), std::string::npos) << m;
    EXPECT_NE(m.find("MPI ranks"), std::string::npos) << m;
  }
#endif
  const std::string corrected =
      readError(withTables("surface_correction = \"position_aware\"\n[pd.failure]\ncritical_stretch = 0.01\n"));
  EXPECT_NE(corrected.find("pd.failure: bond failure is not built for surface_correction"), std::string::npos)
      << corrected;
  const std::string coupled = readError(pdtest::coupledScene("direct") + "[pd.failure]\ncritical_stretch = 0.01\n",
                                        RunMode::kCoupled);
  EXPECT_NE(coupled.find("pd.failure: bond failure runs in pd_solver standalone only"), std::string::npos) << coupled;
}

TEST(BondFailureScene, AutoChoosesAPathThatCarriesFailure) {
  const Discretization d =
      pdtest::read(withTables("[pd.failure]\ncritical_stretch = 0.01\n", "auto"), RunMode::kStandalone);
  EXPECT_TRUE(d.settings.solver->bondFailureRefusal().empty()) << d.settings.solver->name();
}
