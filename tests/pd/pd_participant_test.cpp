// The PD participant without a bus: what describe() announces, what forward()
// and adjoint() return, and what finalize() writes.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "pd_participant.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

TEST(PdParticipant, DescribeForwardAdjointFinalize) {
  const std::string text = pdtest::coupledScene("direct") +
                           "[exact]\nu = [\"1e-3*x\", \"0\", \"0\"]\n";
  auto problem = std::make_unique<NonlocalProblem>(pdtest::read(text, RunMode::kCoupled), nullptr);
  problem->run();
  const size_t controls = problem->controlCount();
  const size_t overlap = problem->overlapPoints().size();
  const auto dir = std::filesystem::temp_directory_path() / "pd_participant_test";
  std::filesystem::remove_all(dir);
  PdParticipant participant(std::move(problem), dir);
  const auto d = participant.describe();
  EXPECT_EQ(d.name, "pd_solver");
  EXPECT_EQ(d.role, obm::sdk::Role::kNonlocal);
  EXPECT_TRUE(d.has_adjoint);
  // Bar [0,12]×[0,6]×[0,6], h = 1: η_c has x < 3 or x > 9 (6 of 12 slabs).
  EXPECT_EQ(controls, 3u * 6 * 36);
  EXPECT_EQ(d.control_count, controls);
  EXPECT_EQ(d.cloud.size(), overlap);
  EXPECT_EQ(overlap, 8u * 36);  // 2 < x < 10
  EXPECT_EQ(d.cloud.coordinates.size(), 3 * overlap);
  for (double w : d.cloud.weights) EXPECT_DOUBLE_EQ(w, 1.0);
  std::vector<double> nu(controls, 1e-3);
  const auto result = participant.forward(nu);
  EXPECT_EQ(result.overlap_values.size(), 3 * overlap);
  bool has_l2 = false, has_weighted = false;
  for (auto& [name, value] : result.diagnostics) {
    has_l2 = has_l2 || name == "error_l2";
    has_weighted = has_weighted || name == "error_weighted";
  }
  EXPECT_TRUE(has_l2 && has_weighted);
  EXPECT_EQ(participant.adjoint(std::vector<double>(3 * overlap, 1.0)).size(), controls);
  participant.finalize(nu);
  EXPECT_TRUE(std::filesystem::exists(dir / "pd_solution.h5"));
  EXPECT_TRUE(std::filesystem::exists(dir / "pd_solution.xdmf"));
  EXPECT_TRUE(std::filesystem::exists(dir / "pd_constraints.csv"));
}
