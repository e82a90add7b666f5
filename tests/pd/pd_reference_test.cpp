// [pd] reference: a pure-PD run of the whole domain, matched point by point
// by coordinates; forward() then reports error_reference_* (relative ℓ2 and
// volume-weighted). A point without a match is an error naming the key.
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>

#include "obm/errors.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "obm/pd/output.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

std::filesystem::path referenceRun() {
  // One folder per test process: CTest runs these tests in parallel, and a
  // shared folder let one test read another's half-written reference.
  auto dir = std::filesystem::temp_directory_path() / ("obm_pd_reference_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

// The whole bar of pdtest::coupledScene solved for some controls, written as a
// standalone run would write it.
Eigen::VectorXd writeReference(NonlocalProblem& whole) {
  whole.run();
  std::vector<double> nu(whole.controlCount());
  for (size_t j = 0; j < nu.size(); ++j) nu[j] = 1e-3 * double(j % 7) - 2e-3;
  Eigen::VectorXd u = whole.solve(nu);
  writeSolution(referenceRun(), "pd_solution", whole, u);
  return u;
}

double named(const NamedValues& values, const std::string& name) {
  for (auto& [n, v] : values)
    if (n == name) return v;
  ADD_FAILURE() << "no " << name;
  return -1;
}

std::string withReference(std::string text, const std::string& extra = "") {
  const std::string key = "[pd]\n";
  text.insert(text.find(key) + key.size(),
              "reference = \"" + (referenceRun() / "pd_solution.h5").string() + "\"\n" + extra);
  return text;
}

}  // namespace

TEST(PdReference, SameRunHasZeroErrorAndMatchesByCoordinates) {
  NonlocalProblem whole(pdtest::read(pdtest::coupledScene("direct"), RunMode::kCoupled), nullptr);
  const Eigen::VectorXd u = writeReference(whole);
  NonlocalProblem same(pdtest::read(withReference(pdtest::coupledScene("direct")), RunMode::kCoupled), nullptr);
  ASSERT_TRUE(same.points().has_reference);
  const auto errors = same.errors(u);
  EXPECT_EQ(named(errors, "error_reference_l2_relative"), 0.0);
  EXPECT_EQ(named(errors, "error_reference_weighted_relative"), 0.0);
  const auto off = same.errors(1.01 * u);
  EXPECT_NEAR(named(off, "error_reference_l2_relative"), 0.01, 1e-12);
  EXPECT_NEAR(named(off, "error_reference_weighted_relative"), 0.01, 1e-12);

  // A sub-box of the same lattice: every point finds its own.
  std::string sub = pdtest::coupledScene("direct");
  sub.replace(sub.find("max = [12, 6, 6]"), 16, "max = [7, 6, 6]");
  sub.replace(sub.find("x < 3 || x > 9"), 14, "x < 2 || x > 5");
  sub.replace(sub.find("x > 2 && x < 10"), 15, "x > 2 && x < 7");
  NonlocalProblem part(pdtest::read(withReference(sub), RunMode::kCoupled), nullptr);
  const auto& p = part.points();
  ASSERT_TRUE(p.has_reference);
  size_t checked = 0;
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = 0; j < whole.points().size(); ++j)
      if ((whole.points().x[j] - p.x[i]).norm() < 1e-9) {
        EXPECT_EQ(p.reference[i], Vec3(u.segment<3>(3 * j))) << "point " << i;
        ++checked;
      }
  EXPECT_EQ(checked, p.size());
}

TEST(PdReference, MissingPointIsAnErrorNamingTheKey) {
  NonlocalProblem whole(pdtest::read(pdtest::coupledScene("direct"), RunMode::kCoupled), nullptr);
  writeReference(whole);
  // A lattice shifted by h/2: no point of it is a reference point.
  std::string shifted = pdtest::coupledScene("direct");
  shifted.replace(shifted.find("min = [0, 0, 0]"), 15, "min = [0.5, 0, 0]");
  shifted.replace(shifted.find("max = [12, 6, 6]"), 16, "max = [12.5, 6, 6]");
  try {
    (void)pdtest::read(withReference(shifted), RunMode::kCoupled);
    FAIL() << "no ConfigError";
  } catch (const obm::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("pd.reference"), std::string::npos) << m;
    EXPECT_NE(m.find("has no point of the reference"), std::string::npos) << m;
  }
  // A missing file, likewise.
  try {
    std::string text = pdtest::coupledScene("direct");
    text.insert(text.find("[pd]\n") + 5, "reference = \"/nonexistent/pd_solution.h5\"\n");
    (void)pdtest::read(text, RunMode::kCoupled);
    FAIL() << "no ConfigError";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("pd.reference"), std::string::npos) << e.what();
  }
}
