// Quasi-static crack growth (docs/design.md §2.13): a small double
// cantilever beam grows its crack and stays mirror-symmetric, a resumed run
// equals an uninterrupted one, a checkpoint of another scene is refused, and
// a body that comes apart stops the run naming the step, its steps kept.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include "obm/errors.hpp"
#include "obm/pd/bond_failure.hpp"
#include "obm/pd/crack_growth.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

const std::string kFailure = "[pd.failure]\ncritical_stretch = 0.0042\ncrack_tip = [8, 5, 1.5]\n";

}  // namespace

namespace {

std::filesystem::path freshDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("obm_pd_growth_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

std::string fileText(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

const std::string kGrowth = kFailure +
                            "[pd.load_path]\nfactors = [1, 2, 2.5, 3, 3.5, 4, 4.5]\nloaded_where = \"y > 5\"\n";

// The point at each point's mirror image about y = 5 (and, with `z`, about z = 1.5 too).
std::vector<int32_t> mirrorPoints(const PointCloud& p, bool z) {
  using Key = std::tuple<long long, long long, long long>;
  auto key = [](const Vec3& x) {
    return Key{std::llround(2 * x[0]), std::llround(2 * x[1]), std::llround(2 * x[2])};
  };
  std::map<Key, int32_t> at;
  for (size_t i = 0; i < p.size(); ++i) at[key(p.x[i])] = int32_t(i);
  std::vector<int32_t> mirror(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    const Vec3 image(p.x[i][0], 10 - p.x[i][1], z ? 3 - p.x[i][2] : p.x[i][2]);
    mirror[i] = at.at(key(image));
  }
  return mirror;
}

}  // namespace

TEST(CrackGrowth, SmallRunGrowsItsCrackAndStaysMirrorSymmetric) {
  NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", kGrowth), RunMode::kStandalone), nullptr);
  problem.run();
  const std::filesystem::path dir = freshDir("symmetric");
  GrowthRun growth(problem, {}, dir);
  growth.run();
  const auto& steps = growth.steps();
  ASSERT_EQ(steps.size(), 7u);
  EXPECT_EQ(steps.front().broken_bonds, 0u);
  for (size_t k = 1; k < steps.size(); ++k) EXPECT_GE(steps[k].crack_length, steps[k - 1].crack_length);
  EXPECT_GE(steps.back().crack_length, 2.0) << "the crack must grow by a few spacings";
  // Softening: the last step carries less load than the peak.
  double peak = 0;
  for (const GrowthStep& s : steps) peak = std::max(peak, s.reaction);
  EXPECT_LT(steps.back().reaction, peak);
  for (bool z : {false, true}) {
    const std::vector<int32_t> mirror = mirrorPoints(problem.points(), z);
    BondList image;
    for (const auto& [i, j] : growth.failure().broken())
      image.emplace_back(std::min(mirror[size_t(i)], mirror[size_t(j)]), std::max(mirror[size_t(i)], mirror[size_t(j)]));
    mergeBonds(image, {});
    EXPECT_EQ(image, growth.failure().broken()) << (z ? "mirror in y and z" : "mirror in y");
  }
  // The outputs of every step: the header and a row each, a grid each.
  const std::string csv = fileText(dir / "growth.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 8);
  const std::string xdmf = fileText(dir / "growth_fields.xdmf");
  EXPECT_NE(xdmf.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_NE(xdmf.find("growth_fields.h5:/steps/7/damage"), std::string::npos);
}

TEST(CrackGrowth, ResumedRunEqualsTheUninterruptedOne) {
  const std::filesystem::path whole = freshDir("whole"), parts = freshDir("parts");
  BondList whole_broken;
  {
    NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", kGrowth), RunMode::kStandalone), nullptr);
    problem.run();
    GrowthRun growth(problem, {}, whole);
    growth.run();
    whole_broken = growth.failure().broken();
  }
  // Stopped after step 4 (bonds broke in step 4): a scene whose path ends there.
  {
    const std::string first_four = kFailure + "[pd.load_path]\nfactors = [1, 2, 2.5, 3]\nloaded_where = \"y > 5\"\n";
    NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", first_four), RunMode::kStandalone), nullptr);
    problem.run();
    GrowthRun growth(problem, {}, parts);
    growth.run();
    ASSERT_GT(growth.failure().broken().size(), 0u) << "the resume must start from a broken state";
  }
  NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", kGrowth), RunMode::kStandalone), nullptr);
  problem.run();
  GrowthRun growth(problem, {}, parts);
  growth.resume();
  growth.run();
  EXPECT_EQ(growth.failure().broken(), whole_broken);
  EXPECT_EQ(fileText(parts / "growth.csv"), fileText(whole / "growth.csv"));
  EXPECT_EQ(fileText(parts / "growth_checkpoint.txt"), fileText(whole / "growth_checkpoint.txt"));
}

TEST(CrackGrowth, ResumeRefusesAnotherScenesCheckpoint) {
  const std::filesystem::path dir = freshDir("other");
  {
    NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", kGrowth), RunMode::kStandalone), nullptr);
    problem.run();
    GrowthRun growth(problem, {}, dir);
    growth.run();
  }
  NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", kGrowth, 20), RunMode::kStandalone), nullptr);
  problem.run();
  GrowthRun growth(problem, {}, dir);
  try {
    growth.resume();
    FAIL() << "no ConfigError";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("not this scene's run"), std::string::npos) << e.what();
  }
}

TEST(CrackGrowth, BodyThatComesApartSaysSoAndKeepsItsSteps) {
  // A bar pulled at both ends with a critical stretch its first step exceeds everywhere.
  const std::string text =
      "[material]\nyoungs_modulus = 200.0\npoisson_ratio = 0.3\n"
      "[pd]\nspacing = 1.0\nhorizon = 2.015\nsolver = \"direct\"\n"
      "[pd.failure]\ncritical_stretch = 0.01\n[pd.load_path]\nfactors = [0.5, 20]\nloaded_where = \"x > 8\"\n"
      "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [10, 3, 3]\n"
      "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 2\"\nu = [\"0\", \"0\", \"0\"]\n"
      "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x > 8\"\nu = [\"0.01\", \"0\", \"0\"]\n";
  NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
  problem.run();
  const std::filesystem::path dir = freshDir("apart");
  GrowthRun growth(problem, {}, dir);
  try {
    growth.run();
    FAIL() << "no NumericalError";
  } catch (const obm::NumericalError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("stopped at step 2"), std::string::npos) << m;
    EXPECT_NE(m.find("the body has come apart"), std::string::npos) << m;
    EXPECT_NE(m.find("1 completed step(s) are written"), std::string::npos) << m;
  }
  EXPECT_EQ(readGrowthCheckpoint(dir / "growth_checkpoint.txt").step, 1u);
}


TEST(CrackGrowth, ResumeRefusesALoadPathThatDiffersFromTheRunsSteps) {
  const std::filesystem::path dir = freshDir("other_path");
  {
    NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", kGrowth), RunMode::kStandalone), nullptr);
    problem.run();
    GrowthRun growth(problem, {}, dir);
    growth.run();
  }
  const std::string other = kFailure + "[pd.load_path]\nfactors = [1, 2, 2.6, 3, 3.5, 4, 4.5, 5]\nloaded_where = \"y > 5\"\n";
  NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", other), RunMode::kStandalone), nullptr);
  problem.run();
  GrowthRun growth(problem, {}, dir);
  try {
    growth.resume();
    FAIL() << "no ConfigError";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("step 3 ran at load factor 2.5"), std::string::npos) << e.what();
  }
}

TEST(CrackGrowth, StepThatDoesNotSettleWithinMaxResolvesIsReported) {
  // At factor 3 the beam's crack starts and needs 6 rounds of breaking; 2 are allowed.
  const std::string tables = "[pd.failure]\ncritical_stretch = 0.0042\nmax_resolves = 2\n"
                             "[pd.load_path]\nfactors = [1, 3]\nloaded_where = \"y > 5\"\n";
  NonlocalProblem problem(pdtest::read(pdtest::dcbScene("direct", tables), RunMode::kStandalone), nullptr);
  problem.run();
  const std::filesystem::path dir = freshDir("unsettled");
  GrowthRun growth(problem, {}, dir);
  try {
    growth.run();
    FAIL() << "no NumericalError";
  } catch (const obm::NumericalError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("stopped at step 2 (load factor 3)"), std::string::npos) << m;
    EXPECT_NE(m.find("after 2 re-solves at this load (pd.failure.max_resolves = 2)"), std::string::npos) << m;
  }
  EXPECT_EQ(readGrowthCheckpoint(dir / "growth_checkpoint.txt").step, 1u);
}
