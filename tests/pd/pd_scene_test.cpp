// Bad scene data: each fails with a message naming the key.
#include <gtest/gtest.h>

#include "obm/errors.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

const std::string kMaterial = "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n";
const std::string kBody = "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [8, 6, 6]\n"
                          "[[pd.regions]]\nkind = \"control\"\nwhere = \"x < 3\"\n"
                          "[[pd.overlap]]\nwhere = \"x > 2\"\n";

// The message of the ConfigError that building (families included) throws.
std::string configMessage(const std::string& text, RunMode mode = RunMode::kCoupled) {
  try {
    NonlocalProblem problem(pdtest::read(text, mode), nullptr);
    problem.setup();
  } catch (const obm::ConfigError& e) {
    return e.what();
  }
  return "no ConfigError";
}

}  // namespace

TEST(PdScene, NonPositiveHorizon) {
  const auto m = configMessage(kMaterial + "[pd]\nspacing = 1.0\nhorizon = 0.0\n" + kBody);
  EXPECT_NE(m.find("pd.horizon"), std::string::npos) << m;
}

TEST(PdScene, NonPositiveSpacing) {
  const auto m = configMessage(kMaterial + "[pd]\nspacing = -1.0\nhorizon = 2.0\n" + kBody);
  EXPECT_NE(m.find("pd.spacing"), std::string::npos) << m;
}

TEST(PdScene, HorizonBelowSpacing) {
  const auto m = configMessage(kMaterial + "[pd]\nspacing = 1.0\nhorizon = 0.5\n" + kBody);
  EXPECT_NE(m.find("scene.toml:6: pd.horizon"), std::string::npos) << m;
}

TEST(PdScene, PoissonRatioOutsideRange) {
  const auto m = configMessage("[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.5\n"
                               "[pd]\nspacing = 1.0\nhorizon = 1.5\n" + kBody);
  EXPECT_NE(m.find("material.poisson_ratio"), std::string::npos) << m;
}

TEST(PdScene, EmptyControlRegionInCoupledMode) {
  const auto m = configMessage(kMaterial + "[pd]\nspacing = 1.0\nhorizon = 1.5\n"
                               "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [8, 6, 6]\n"
                               "[[pd.regions]]\nkind = \"control\"\nwhere = \"x > 100\"\n"
                               "[[pd.overlap]]\nwhere = \"x > 2\"\n");
  EXPECT_NE(m.find("pd.regions"), std::string::npos) << m;
  EXPECT_NE(m.find("control"), std::string::npos) << m;
}

TEST(PdScene, EmptyOverlapInCoupledMode) {
  const auto m = configMessage(kMaterial + "[pd]\nspacing = 1.0\nhorizon = 1.5\n"
                               "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [8, 6, 6]\n"
                               "[[pd.regions]]\nkind = \"control\"\nwhere = \"x < 3\"\n"
                               "[[pd.overlap]]\nwhere = \"x > 100\"\n");
  EXPECT_NE(m.find("pd.overlap"), std::string::npos) << m;
}

TEST(PdScene, BondFilterOutsideBody) {
  const auto m = configMessage(kMaterial + "[pd]\nspacing = 1.0\nhorizon = 1.5\n" + kBody +
                               "[[pd.bond_filters]]\norigin = [20, 0, 0]\nedge_a = [0, 3, 0]\n"
                               "edge_b = [0, 0, 4]\n");
  EXPECT_NE(m.find("pd.bond_filters[0]"), std::string::npos) << m;
  EXPECT_NE(m.find("outside the body"), std::string::npos) << m;
}

TEST(PdScene, UnknownKeyIsAnError) {
  const auto m = configMessage(kMaterial + "[pd]\nspacing = 1.0\nhorizon = 1.5\nhorizn = 2\n" + kBody);
  EXPECT_NE(m.find("pd.horizn: unknown key"), std::string::npos) << m;
}

TEST(PdScene, MemoryEstimateRefusesHugeLattice) {
  const auto m = configMessage(kMaterial + "[pd]\nspacing = 0.001\nhorizon = 0.003015\n" + kBody);
  EXPECT_NE(m.find("pd.spacing"), std::string::npos) << m;
  EXPECT_NE(m.find("GiB"), std::string::npos) << m;
}

// The direct path's matrix holds the free points' rows only: a lattice whose
// free points would need too much is refused with the counts, the same
// lattice with most points prescribed is built and factorized.
TEST(PdScene, DirectMemoryEstimateCountsFreePoints) {
  auto scene = [](const std::string& dirichlet) {
    return kMaterial + "[pd]\nspacing = 0.25\nhorizon = 0.3015\nsolver = \"direct\"\nmemory_limit_gib = 0.5\n"
                       "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [8, 6, 6]\n"
                       "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"" + dirichlet + "\"\nu = [\"0\", \"0\", \"0\"]\n";
  };
  std::string refused;
  try {
    NonlocalProblem problem(pdtest::read(scene("x < 0.5"), RunMode::kStandalone), nullptr);
    problem.setup();
  } catch (const obm::ConfigError& e) {
    refused = e.what();
  }
  EXPECT_NE(refused.find("pd.spacing"), std::string::npos) << refused;
  EXPECT_NE(refused.find("(17280 free)"), std::string::npos) << refused;
  NonlocalProblem problem(pdtest::read(scene("x < 3 || x > 3.5"), RunMode::kStandalone), nullptr);
  EXPECT_NO_THROW(problem.setup());
}

// A one-layer slab: bonds all lie in a plane, so no point can carry load
// across it; the check reports it before any factorization.
TEST(PdScene, PointsThatCannotCarryLoadAreReported) {
  const std::string text = kMaterial +
                           "[pd]\nspacing = 1.0\nhorizon = 1.5\n"
                           "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [8, 6, 1]\n"
                           "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 3\"\nu = [\"0\", \"0\", \"0\"]\n";
  try {
    NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
    problem.setup();
    FAIL() << "no error";
  } catch (const obm::NumericalError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("48 point(s) have bonds that cannot carry load"), std::string::npos) << m;
  }
}

// Two blocks further apart than δ, only one constrained: the other floats, and
// the rigid-body modes are reported before any factorization.
TEST(PdScene, FloatingPieceIsReportedBeforeFactorization) {
  for (const char* solver : {"direct", "matrix_free"}) {
    const std::string text = kMaterial + "[pd]\nspacing = 1.0\nhorizon = 1.5\nsolver = \"" + solver +
                             "\"\n[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [4, 4, 4]\n"
                             "[[pd.boxes]]\nmin = [6, 0, 0]\nmax = [10, 4, 4]\n"
                             "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 2\"\nu = [\"0\", \"0\", \"0\"]\n";
    try {
      NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
      problem.run();
      FAIL() << "no error";
    } catch (const obm::NumericalError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("64 free point(s) are not connected"), std::string::npos) << m;
      EXPECT_NE(m.find("rigid-body modes"), std::string::npos) << m;
    }
  }
}

TEST(PdScene, NoConstraintAtAllIsReported) {
  const std::string text = kMaterial + "[pd]\nspacing = 1.0\nhorizon = 1.5\n"
                           "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [4, 4, 4]\n";
  try {
    NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
    problem.run();
    FAIL() << "no error";
  } catch (const obm::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("rigid-body modes"), std::string::npos) << e.what();
  }
}

// Cylindrical and box holes remove the points inside them.
TEST(PdScene, HolesRemovePoints) {
  const std::string text = kMaterial + "[pd]\nspacing = 1.0\nhorizon = 1.5\n"
                           "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [10, 10, 2]\n"
                           "[[pd.holes]]\nshape = \"cylinder\"\nbase = [5, 5, 0]\naxis = [0, 0, 2]\nradius = 2.0\n"
                           "[[pd.holes]]\nshape = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 2]\n";
  auto d = pdtest::read(text, RunMode::kStandalone);
  // Cell centres (i+0.5, j+0.5) within radius 2 of (5,5): 12 per layer; box hole: 1 per layer.
  EXPECT_EQ(d.points.size(), 2u * (100 - 12 - 1));
}
