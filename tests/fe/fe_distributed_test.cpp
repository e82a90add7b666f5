// The distributed FE solvers ([fe] solver = "cg_amg", "mumps") against the
// serial CHOLMOD path: forward, block of forwards, adjoint and point
// evaluation, to 1e-10 relative; and the dof partition. Runs on one rank and,
// through scripts/mpirun-private, on two (every test is collective).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "obm/errors.hpp"
#include "obm/fe/distributed_problem.hpp"
#include "obm/fe/parallel.hpp"
#include "obm/fe/participant.hpp"
#include "obm/fe/problem.hpp"
#include "obm/scene.hpp"

using namespace obm::fe;

namespace {

// Two boxes like the prenotched bar's local domain, with Dirichlet data on
// single components, a traction, a body force and controls on x = ±2.
std::string barScene(const std::string& solver, const std::string& element = "hex") {
  return R"(
[material]
bulk_modulus = 140e3
poisson_ratio = 0.3
[fe]
solver = ")" + solver + R"("
body_force = ["0", "-10*y", "5"]
[fe.mesh]
element = ")" + element + R"("
size = 0.5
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

std::unique_ptr<FeParticipant> participantFor(const std::string& text) {
  auto scene = obm::scene::Scene::parse(text, "distributed.toml");
  obm::sdk::RunContext context;
  return std::make_unique<FeParticipant>(scene, context);
}

double relativeDifference(const std::vector<double>& reference, const std::vector<double>& candidate) {
  EXPECT_EQ(reference.size(), candidate.size());
  double d = 0, scale = 0;
  for (size_t i = 0; i < reference.size(); ++i) {
    d = std::max(d, std::abs(reference[i] - candidate[i]));
    scale = std::max(scale, std::abs(reference[i]));
  }
  return d / scale;
}

std::vector<double> randomVector(size_t n, unsigned seed, double scale) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::vector<double> v(n);
  for (double& x : v) x = scale * unit(rng);
  return v;
}

// Overlap points in both boxes (the same on every rank: a fixed seed).
obm::sdk::OverlapCloud cloudInBoxes() {
  obm::sdk::OverlapCloud cloud;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int i = 0; i < 60; ++i) {
    const double x = (2.0 + 4.0 * unit(rng)) * (i % 2 ? 1 : -1);
    cloud.coordinates.insert(cloud.coordinates.end(), {x, 2 * unit(rng) - 1, 2 * unit(rng) - 1});
    cloud.weights.push_back(1.0);
  }
  return cloud;
}

void compareWithCholmod(const std::string& solver, const std::string& element) {
  auto serial = participantFor(barScene("cholmod", element));
  auto distributed = participantFor(barScene(solver, element));
  ASSERT_TRUE(distributed->problem().isDistributed());
  const obm::sdk::OverlapCloud cloud = cloudInBoxes();
  serial->receiveOverlapCloud(cloud);
  distributed->receiveOverlapCloud(cloud);
  const size_t controls = serial->describe().control_count;
  ASSERT_EQ(distributed->describe().control_count, controls);
  ASSERT_GT(controls, 0u);

  const std::vector<double> nu = randomVector(controls, 3, 1e-3);
  const auto reference = serial->forward(nu);
  const auto result = distributed->forward(nu);
  EXPECT_LT(relativeDifference(reference.overlap_values, result.overlap_values), 1e-10);
  // The nodal field itself, every free dof.
  const Eigen::VectorXd nu_vector = Eigen::Map<const Eigen::VectorXd>(nu.data(), nu.size());
  const Eigen::VectorXd u_serial = serial->problem().solve(nu_vector);
  const Eigen::VectorXd u_distributed = distributed->problem().solve(nu_vector);
  EXPECT_LT((u_serial - u_distributed).cwiseAbs().maxCoeff() / u_serial.cwiseAbs().maxCoeff(), 1e-10);

  const std::vector<std::vector<double>> block = {randomVector(controls, 4, 1e-3), randomVector(controls, 5, 1e-3),
                                                  std::vector<double>(controls, 0.0)};
  const auto references = serial->forwardBatch(block);
  const auto results = distributed->forwardBatch(block);
  ASSERT_EQ(results.size(), block.size());
  for (size_t v = 0; v < block.size(); ++v)
    EXPECT_LT(relativeDifference(references[v].overlap_values, results[v].overlap_values), 1e-10) << "column " << v;

  const std::vector<double> seed = randomVector(3 * cloud.size(), 6, 1.0);
  EXPECT_LT(relativeDifference(serial->adjoint(seed), distributed->adjoint(seed)), 1e-10);

  // evaluate(): the field of the last forward (the zero-control column).
  const std::vector<double> points = cloudInBoxes().coordinates;
  EXPECT_LT(relativeDifference(serial->evaluate(points), distributed->evaluate(points)), 1e-10);
}

}  // namespace

TEST(FeDistributed, CgAmgMatchesCholmodOnHexes) { compareWithCholmod("cg_amg", "hex"); }
TEST(FeDistributed, CgAmgMatchesCholmodOnTets) { compareWithCholmod("cg_amg", "tet"); }
TEST(FeDistributed, MumpsMatchesCholmodOnHexes) { compareWithCholmod("mumps", "hex"); }

TEST(FeDistributed, EveryRankOwnsAContiguousBalancedBlock) {
  auto scene = obm::scene::Scene::parse(barScene("cholmod"), "partition.toml");
  ElasticProblem problem(scene, ".", true);
  const size_t free_dofs = problem.freeDofCount();
  for (int ranks : {1, 2, 3, 7}) {
    const DofPartition p = partitionDofs(problem.mesh(), problem.dofKinds(), problem.blockIndex(), ranks);
    ASSERT_EQ(p.offsets.size(), static_cast<size_t>(ranks + 1));
    EXPECT_EQ(p.offsets.front(), 0);
    EXPECT_EQ(p.offsets.back(), static_cast<long long>(free_dofs));
    // A permutation of the free dofs...
    std::vector<long long> sorted = p.free_to_global;
    std::sort(sorted.begin(), sorted.end());
    for (size_t j = 0; j < sorted.size(); ++j) ASSERT_EQ(sorted[j], static_cast<long long>(j));
    // ...in which every node's free dofs lie in its owner's block, and the
    // blocks differ by at most one node's dofs from an even share.
    for (size_t a = 0; a < problem.mesh().nodeCount(); ++a)
      for (int k = 0; k < 3; ++k) {
        const int dof = static_cast<int>(3 * a + k);
        if (problem.dofKinds()[dof] != ElasticProblem::kFree) continue;
        const long long g = p.free_to_global[problem.blockIndex()[dof]];
        const int owner = p.node_owner[a];
        EXPECT_GE(g, p.offsets[owner]);
        EXPECT_LT(g, p.offsets[owner + 1]);
      }
    for (int r = 0; r < ranks; ++r)
      EXPECT_NEAR(double(p.offsets[r + 1] - p.offsets[r]), double(free_dofs) / ranks, 3.0) << ranks << " ranks";
    for (size_t e = 0; e < problem.mesh().elementCount(); ++e)
      EXPECT_EQ(p.element_owner[e], p.node_owner[problem.mesh().element(e)[0]]);
  }
}

TEST(FeDistributed, UnknownSolverIsRefusedNamingTheChoices) {
  auto scene = obm::scene::Scene::parse(barScene("lu"), "bad.toml");
  try {
    ElasticProblem problem(scene, ".", true);
    FAIL() << "solver = \"lu\" was accepted";
  } catch (const obm::ConfigError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("solver"), std::string::npos) << message;
    for (const char* choice : {"cholmod", "cg_amg", "mumps"})
      EXPECT_NE(message.find(choice), std::string::npos) << message;
  }
}

TEST(FeDistributed, FactorizationIsACholmodKey) {
  std::string text = barScene("mumps");
  text.replace(text.find("[fe]\n"), 5, "[fe]\nfactorization = \"simplicial\"\n");
  auto scene = obm::scene::Scene::parse(text, "bad.toml");
  try {
    ElasticProblem problem(scene, ".", true);
    FAIL() << "factorization with solver = \"mumps\" was accepted";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("factorization"), std::string::npos) << e.what();
  }
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  parallel::initialize();
  // Only rank 0 reports; every rank runs every (collective) test.
  if (parallel::rank() != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int status = RUN_ALL_TESTS();
  parallel::finalize();
  return status;
}
