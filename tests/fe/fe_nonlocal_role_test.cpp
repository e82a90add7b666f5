// fe_solver in the nonlocal role ("swap the binary", docs/design.md §1): it reads
// [participant], announces the overlap cloud (nodes of its mesh in Ω_o with
// lumped nodal volumes as weights), forward() returns its nodal displacements
// there, the adjoint matches central differences, and with the controls set to
// the whole-domain FE solution on Γ_c it reproduces that solution (matching
// meshes: the sub-mesh equations are rows of the whole-mesh system).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "fe_test_util.hpp"
#include "obm/errors.hpp"
#include "obm/fe/participant.hpp"

using namespace obm::fe;
using namespace obm::fe::testing;

namespace {

const char* kMaterial = R"(
[material]
youngs_modulus = 200e3
poisson_ratio = 0.3
)";

// The nonlocal side of configs/swap_fe_fe.toml: [0,2.5]x[0,1]^2, u = 0 at x = 0,
// Γ_c at x = 2.5, overlap [1.5,2.5]. A [fe] section is present as in a real
// swap scene; the nonlocal role must not read it.
std::string nonlocalScene() {
  return std::string(kMaterial) + R"(
[fe.mesh]
element = "hex"
size = 0.25
[[fe.mesh.box]]
min = [1.5, 0.0, 0.0]
max = [4.0, 1.0, 1.0]

[participant]
body_force = ["0", "0", "-20"]
[participant.mesh]
element = "hex"
size = 0.25
[[participant.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [2.5, 1.0, 1.0]
[[participant.dirichlet]]
where = { x = 0.0 }
value = ["0", "0", "0"]
[participant.control]
where = { x = 2.5 }
[participant.overlap]
where = { box = [1.5, 0.0, 0.0, 2.5, 1.0, 1.0] }
)";
}

std::string wholeScene() {
  return std::string(kMaterial) + R"(
[fe]
body_force = ["0", "0", "-20"]
[fe.mesh]
element = "hex"
size = 0.25
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [4.0, 1.0, 1.0]
[[fe.dirichlet]]
where = { x = 0.0 }
value = ["0", "0", "0"]
[[fe.dirichlet]]
where = { x = 2.5 }
value = ["0.003", "-0.001", "0.002*y*z"]
)";
}

using Key = std::array<long long, 3>;
Key keyOf(double x, double y, double z) {
  return {std::llround(x * 1e8), std::llround(y * 1e8), std::llround(z * 1e8)};
}

}  // namespace

TEST(FeNonlocalRole, AnnouncesOverlapNodesWithLumpedVolumes) {
  auto scene = sceneFrom(nonlocalScene());
  obm::sdk::RunContext context;
  FeParticipant participant(scene, context, FeRole::kNonlocal);
  auto d = participant.describe();
  EXPECT_EQ(d.role, obm::sdk::Role::kNonlocal);
  EXPECT_EQ(d.control_count, 3u * 25u);  // 5 x 5 nodes on x = 2.5
  // [1.5,2.5] at spacing 0.25: 5 planes of 5 x 5 nodes.
  ASSERT_EQ(d.cloud.size(), 125u);
  const auto volumes = participant.problem().mesh().lumpedVolumes();
  double total = 0;
  for (size_t i = 0; i < d.cloud.size(); ++i) {
    EXPECT_GE(d.cloud.coordinates[3 * i], 1.5 - 1e-12);
    EXPECT_LE(d.cloud.coordinates[3 * i], 2.5 + 1e-12);
    EXPECT_EQ(d.cloud.weights[i], volumes[participant.problem().overlapNodes()[i]]);
    total += d.cloud.weights[i];
  }
  // Lumped volumes of the nodes in [1.5,2.5]: the interior planes carry whole
  // cells, the plane x = 1.5 half a layer of cells, the mesh end x = 2.5 half too.
  EXPECT_NEAR(total, 1.0 + 0.125, 1e-12);
  EXPECT_THROW(participant.receiveOverlapCloud(d.cloud), obm::ProtocolError);
}

TEST(FeNonlocalRole, AdjointMatchesCentralDifferences) {
  auto scene = sceneFrom(nonlocalScene());
  obm::sdk::RunContext context;
  FeParticipant participant(scene, context, FeRole::kNonlocal);
  auto d = participant.describe();
  const size_t nc = d.control_count;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-0.5, 0.5);
  std::vector<double> nu(nc), dir(nc), seed(3 * d.cloud.size());
  for (auto& v : nu) v = 1e-3 * unit(rng);
  for (auto& v : dir) v = unit(rng);
  for (auto& v : seed) v = unit(rng);
  auto g = participant.adjoint(seed);
  ASSERT_EQ(g.size(), nc);
  auto along = [&](double t) {
    std::vector<double> c(nc);
    for (size_t j = 0; j < nc; ++j) c[j] = nu[j] + t * dir[j];
    auto values = participant.forward(c).overlap_values;
    double s = 0;
    for (size_t i = 0; i < values.size(); ++i) s += seed[i] * values[i];
    return s;
  };
  const double eps = 1e-4;
  const double fd = (along(eps) - along(-eps)) / (2 * eps);
  double adj = 0;
  for (size_t j = 0; j < nc; ++j) adj += g[j] * dir[j];
  std::cout << "nonlocal-role adjoint " << adj << ", central FD " << fd << ", relative difference "
            << std::abs(adj - fd) / std::abs(fd) << "\n";
  EXPECT_LT(std::abs(adj - fd), 1e-7 * std::abs(fd));
}

TEST(FeNonlocalRole, ControlsFromWholeMeshReproduceIt) {
  // Whole mesh [0,4] with data at x = 2.5 as well: its field on [0,2.5] is the
  // sub-mesh solution with those data as controls, node for node.
  Solved whole = solveScene(wholeScene());
  std::map<Key, int> node_of;
  const auto& wn = whole.problem->mesh().nodes;
  for (size_t a = 0; a < wn.size(); ++a) node_of[keyOf(wn[a][0], wn[a][1], wn[a][2])] = static_cast<int>(a);

  auto scene = sceneFrom(nonlocalScene());
  obm::sdk::RunContext context;
  FeParticipant participant(scene, context, FeRole::kNonlocal);
  auto d = participant.describe();
  const auto& sub = participant.problem();
  std::vector<double> nu(d.control_count);
  for (size_t j = 0; j < sub.controlNodes().size(); ++j) {
    const auto& p = sub.mesh().nodes[sub.controlNodes()[j]];
    int a = node_of.at(keyOf(p[0], p[1], p[2]));
    for (int k = 0; k < 3; ++k) nu[3 * j + k] = whole.u(3 * a + k);
  }
  auto values = participant.forward(nu).overlap_values;
  double worst = 0, umax = whole.u.cwiseAbs().maxCoeff();
  for (size_t i = 0; i < d.cloud.size(); ++i) {
    auto it = node_of.find(keyOf(d.cloud.coordinates[3 * i], d.cloud.coordinates[3 * i + 1],
                                 d.cloud.coordinates[3 * i + 2]));
    ASSERT_NE(it, node_of.end()) << "overlap node " << i << " not in the whole mesh";
    for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(values[3 * i + k] - whole.u(3 * it->second + k)));
  }
  std::cout << "sub-mesh vs whole mesh at the overlap nodes: max |du| / max |u| = " << worst / umax << "\n";
  EXPECT_LT(worst, 1e-10 * umax);  // direct solves of the same equations: round-off
}

TEST(FeNonlocalRole, OverlapOnlyInNonlocalRole) {
  auto scene = sceneFrom(std::string(kMaterial) + R"(
[fe.mesh]
element = "hex"
size = 0.5
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]
[[fe.dirichlet]]
where = { x = 0.0 }
value = ["0", "0", "0"]
[fe.overlap]
where = { x = 1.0 }
)");
  obm::sdk::RunContext context;
  EXPECT_THROW(FeParticipant(scene, context, FeRole::kLocal), obm::ConfigError);
  auto missing = sceneFrom(std::string(kMaterial) + "[fe.mesh]\nsize = 0.5\n[[fe.mesh.box]]\nmin = [0.0,0.0,0.0]\nmax = [1.0,1.0,1.0]\n");
  EXPECT_THROW(FeParticipant(missing, context, FeRole::kNonlocal), obm::ConfigError);
}
