// Bad input fails with a message naming the cause.
#include <gtest/gtest.h>

#include <fstream>

#include "fe_test_util.hpp"
#include "obm/errors.hpp"
#include "obm/fe/participant.hpp"

using namespace obm::fe;
using namespace obm::fe::testing;

namespace {

const char* kMaterial = "[material]\nbulk_modulus = 140e3\npoisson_ratio = 0.3\n";
const char* kBox = R"(
[fe.mesh]
element = "hex"
size = 0.5
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [2.0, 1.0, 1.0]
)";
const char* kClamp = R"(
[[fe.dirichlet]]
where = { x = 0.0 }
value = ["0", "0", "0"]
)";

template <class E>
std::string failureOf(const std::string& text, const std::filesystem::path& dir = ".") {
  try {
    auto scene = sceneFrom(text);
    obm::sdk::RunContext context;
    context.scene_file = dir / "test.toml";
    FeParticipant participant(scene, context);
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong exception type: ") + e.what();
  }
  return "no error";
}

}  // namespace

TEST(FeInput, MissingMeshFile) {
  std::string m = failureOf<obm::ConfigError>(std::string(kMaterial) + "[fe.mesh]\nfile = \"nowhere.msh\"\n");
  EXPECT_NE(m.find("nowhere.msh"), std::string::npos) << m;
  EXPECT_NE(m.find("does not exist"), std::string::npos) << m;
}

TEST(FeInput, UnknownPhysicalGroup) {
  std::string m = failureOf<obm::ConfigError>(std::string(kMaterial) + kBox +
                                              "[[fe.dirichlet]]\nwhere = { group = \"top_hole\" }\nvalue = [\"0\",\"0\",\"0\"]\n");
  EXPECT_NE(m.find("physical group 'top_hole'"), std::string::npos) << m;
}

TEST(FeInput, EmptyPhysicalGroupInGeoFile) {
  auto dir = tempDir("empty_group");
  std::ofstream(dir / "cube.geo") << "SetFactory(\"OpenCASCADE\");\nBox(1) = {0,0,0,1,1,1};\n"
                                     "Physical Volume(\"body\") = {1};\nPhysical Point(\"marker\") = {};\n"
                                     "Mesh.MeshSizeMax = 0.5;\n";
  std::string m = failureOf<obm::ConfigError>(
      std::string(kMaterial) + "[fe.mesh]\nfile = \"cube.geo\"\n[[fe.dirichlet]]\nwhere = { group = \"marker\" }\nvalue = [\"0\",\"0\",\"0\"]\n",
      dir);
  EXPECT_NE(m.find("physical group 'marker'"), std::string::npos) << m;
}

TEST(FeInput, BrokenGeoFileReportsGmshError) {
  auto dir = tempDir("broken_geo");
  std::ofstream(dir / "broken.geo") << "SetFactory(\"OpenCASCADE\");\nBox(1) = {0,0,0,1,1;\n";
  std::string m = failureOf<obm::ConfigError>(std::string(kMaterial) + "[fe.mesh]\nfile = \"broken.geo\"\n", dir);
  EXPECT_NE(m.find("broken.geo"), std::string::npos) << m;
  EXPECT_NE(m.find("syntax error"), std::string::npos) << m;
}

TEST(FeInput, NonPositiveModulus) {
  std::string m = failureOf<obm::ConfigError>("[material]\nbulk_modulus = -1.0\npoisson_ratio = 0.3\n" +
                                              std::string(kBox) + kClamp);
  EXPECT_NE(m.find("bulk_modulus"), std::string::npos) << m;
  EXPECT_NE(m.find("positive"), std::string::npos) << m;
}

TEST(FeInput, PoissonRatioOutOfRange) {
  for (const char* nu : {"0.5", "-1.0", "0.7"}) {
    std::string m = failureOf<obm::ConfigError>(std::string("[material]\nyoungs_modulus = 1.0\npoisson_ratio = ") +
                                                nu + "\n" + kBox + kClamp);
    EXPECT_NE(m.find("poisson_ratio"), std::string::npos) << nu << ": " << m;
  }
}

TEST(FeInput, RigidMotionNotRemoved) {
  // Only u_x fixed on x = 0: the bar can still translate in y and z.
  std::string m = failureOf<obm::NumericalError>(std::string(kMaterial) + kBox +
                                                 "[[fe.dirichlet]]\nwhere = { x = 0.0 }\ncomponents = [\"x\"]\nvalue = [\"0\"]\n");
  EXPECT_NE(m.find("singular"), std::string::npos) << m;
  EXPECT_NE(m.find("translation"), std::string::npos) << m;
}

TEST(FeInput, UnknownKeyNamesKeyAndLine) {
  std::string m = failureOf<obm::ConfigError>(std::string(kMaterial) + kBox + kClamp + "[fe.control]\nwhere = { x = 2.0 }\nvalu = [\"0\"]\n");
  EXPECT_NE(m.find("fe.control.valu: unknown key"), std::string::npos) << m;
  EXPECT_NE(m.find("test.toml:"), std::string::npos) << m;
}

TEST(FeInput, SelectorMatchingNoNodes) {
  std::string m = failureOf<obm::ConfigError>(std::string(kMaterial) + kBox +
                                              "[[fe.dirichlet]]\nwhere = { x = 5.0 }\nvalue = [\"0\",\"0\",\"0\"]\n");
  EXPECT_NE(m.find("fe.dirichlet[0].where"), std::string::npos) << m;
  EXPECT_NE(m.find("selects no mesh nodes"), std::string::npos) << m;
}

TEST(FeInput, OverlapPointOutsideMesh) {
  auto scene = sceneFrom(std::string(kMaterial) + kBox + kClamp);
  obm::sdk::RunContext context;
  FeParticipant participant(scene, context);
  obm::sdk::OverlapCloud cloud;
  cloud.coordinates = {1.0, 0.5, 0.5, 2.5, 0.5, 0.5, 1.0, 0.5, 1.2};
  cloud.weights = {1, 1, 1};
  try {
    participant.receiveOverlapCloud(cloud);
    FAIL() << "no error for points outside the mesh";
  } catch (const obm::ConfigError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("2 of 3 overlap points lie outside"), std::string::npos) << m;
    EXPECT_NE(m.find("(2.5, 0.5, 0.5)"), std::string::npos) << m;
  }
  // Points on the boundary are inside.
  cloud.coordinates = {2.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.5, 0.5};
  EXPECT_NO_THROW(participant.receiveOverlapCloud(cloud));
}

TEST(FeInput, ForwardBeforeCloudSaysWhatToDo) {
  auto scene = sceneFrom(std::string(kMaterial) + kBox + kClamp);
  obm::sdk::RunContext context;
  FeParticipant participant(scene, context);
  try {
    participant.forward({});
    FAIL();
  } catch (const obm::ProtocolError& e) {
    EXPECT_NE(std::string(e.what()).find("receiveOverlapCloud() has to be called first"), std::string::npos);
  }
}

TEST(FeInput, ControlNodesOnDirichletBoundaryKeepTheirData) {
  // Γ_c = the face y = 0 shares the edge x = 0, y = 0 with the clamped face:
  // those nodes stay Dirichlet nodes and are not controls (Γ_c = Γ_l \ Γ_D).
  auto scene = sceneFrom(std::string(kMaterial) + kBox + kClamp + "[fe.control]\nwhere = { y = 0.0 }\n");
  obm::sdk::RunContext context;
  FeParticipant participant(scene, context);
  // kBox: 2×1×1 with hexes of 0.5 → 5×3×3 nodes; face y = 0 has 5×3 nodes,
  // 3 of them on x = 0.
  EXPECT_EQ(participant.describe().control_count, 3u * (15 - 3));
  for (int node : participant.problem().controlNodes())
    EXPECT_GT(participant.problem().mesh().nodes[node][0], 0.0);
}

TEST(FeInput, CheckOnlyValidatesWithoutAssembling) {
  auto scene = sceneFrom(std::string(kMaterial) + kBox + kClamp);
  obm::sdk::RunContext context;
  context.scene_file = "test.toml";
  context.check_only = true;
  FeParticipant participant(scene, context);
  EXPECT_GT(participant.problem().freeDofCount(), 0u);
  // Nothing was factorized, and the problem refuses to assemble.
  EXPECT_THROW(participant.problem().solve(participant.problem().sceneControls()), obm::NumericalError);
  EXPECT_THROW(participant.problem().assemble(), std::logic_error);
}
