// Meshes from the gmsh API: box unions, structured hexahedra, the C(T) .geo,
// point evaluation, and the HDF5 output read back.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <fstream>
#include <random>

#include "fe_test_util.hpp"
#include "obm/fe/locator.hpp"
#include "obm/fe/output.hpp"
#include "obm/errors.hpp"
#include "obm/fe/participant.hpp"

using namespace obm::fe;
using namespace obm::fe::testing;

namespace {
const char* kMaterial = "[material]\nbulk_modulus = 150e3\npoisson_ratio = 0.27\n";
}

TEST(FeMesh, CtSpecimenGeoHasPinHoleGroupsAndVolume) {
  auto scene = sceneFrom(std::string(kMaterial) + R"(
[fe.mesh]
file = "ct_specimen.geo"
size = 1.5
[[fe.dirichlet]]
where = { group = "top_hole" }
value = ["0", "0.03", "0"]
[[fe.dirichlet]]
where = { group = "bottom_hole" }
value = ["0", "-0.03", "0"]
)");
  ElasticProblem problem(scene, OBM_CONFIG_DIR);
  const Mesh& mesh = problem.mesh();
  EXPECT_EQ(mesh.type, ElementType::kTet4);
  ASSERT_TRUE(mesh.groups.count("top_hole"));
  ASSERT_TRUE(mesh.groups.count("bottom_hole"));
  ASSERT_TRUE(mesh.groups.count("specimen"));
  // W = 20, B = 1: 1.25W × 1.2W minus two holes of radius W/8 minus the notch
  // slot (0.25W + a) × N, times B. Faceted holes make the mesh slightly larger.
  const double W = 20, B = 1, a = 10, N = 0.8, r = W / 8;
  const double volume = (1.25 * W * 1.2 * W - 2 * M_PI * r * r - (0.25 * W + a) * N) * B;
  std::cout << "C(T): " << mesh.nodeCount() << " nodes, volume " << mesh.totalVolume() << " vs " << volume << "\n";
  EXPECT_NEAR(mesh.totalVolume(), volume, 5e-3 * volume);
  for (const char* hole : {"top_hole", "bottom_hole"}) {
    double yc = std::string(hole) == "top_hole" ? 0.275 * W : -0.275 * W;
    for (int n : mesh.groups.at(hole)) {
      const auto& p = mesh.nodes[n];
      EXPECT_NEAR(std::hypot(p[0], p[1] - yc), r, 1e-6) << hole;
    }
  }
}

TEST(FeMesh, BoxUnionGivesTwoBlocksOfStructuredHexes) {
  auto scene = sceneFrom(std::string(kMaterial) + R"(
[fe.mesh]
element = "hex"
size = 1.0
[[fe.mesh.box]]
min = [-18.0, -4.0, -2.0]
max = [-2.0, 4.0, 2.0]
divisions = [8, 4, 2]
[[fe.mesh.box]]
min = [2.0, -4.0, -2.0]
max = [18.0, 4.0, 2.0]
[[fe.dirichlet]]
where = { x = [-18.0, 18.0] }
value = ["0", "0", "0"]
)");
  ElasticProblem problem(scene, ".", true);
  EXPECT_EQ(problem.mesh().elementCount(), 8u * 4 * 2 + 16u * 8 * 4);
  EXPECT_NEAR(problem.mesh().totalVolume(), 2 * 16 * 8 * 4, 1e-9);
}

void checkTouchingBoxes(const std::string& element) {
  // Two tet boxes sharing the face x = 1: fragment() must make one conforming
  // mesh, so an affine field is still reproduced (no hanging interface).
  auto scene = sceneFrom(std::string(kMaterial) + R"(
[exact]
u = ["1e-3*x + 2e-3*y", "-1e-3*z", "3e-3*x"]
[fe.mesh]
element = ")" + element + R"("
size = 0.25
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]
[[fe.mesh.box]]
min = [1.0, 0.0, 0.0]
max = [2.0, 1.0, 1.0]
[[fe.dirichlet]]
where = { condition = "x < 1e-9 || x > 2 - 1e-9 || min(y, z) < 1e-9 || max(y, z) > 1 - 1e-9" }
exact = true
)");
  ElasticProblem problem(scene, ".");
  problem.assemble();
  problem.factorize();
  Eigen::VectorXd u = problem.solve(problem.sceneControls());
  EXPECT_LT((u - problem.exactNodal()).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_NEAR(problem.mesh().totalVolume(), 2.0, 1e-12);
  if (element == "hex") {
    EXPECT_EQ(problem.mesh().elementCount(), 128u);
  }
}

TEST(FeMesh, TouchingBoxesAreConformingTets) { checkTouchingBoxes("tet"); }
TEST(FeMesh, TouchingBoxesAreConformingHexes) { checkTouchingBoxes("hex"); }

namespace {

void checkEvaluation(const std::string& element) {
  auto scene = sceneFrom(std::string(kMaterial) + R"(
[exact]
u = ["0.1 + x - 2*y + 0.5*z", "3*x*0 + y", "x + y + z"]
[fe.mesh]
element = ")" + element + R"("
size = 0.35
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [2.0, 1.0, 1.0]
[[fe.dirichlet]]
where = { x = 0.0 }
value = ["0", "0", "0"]
)");
  ElasticProblem problem(scene, ".", true);
  PointLocator locator(problem.mesh());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<double> xyz;
  for (int i = 0; i < 200; ++i) xyz.insert(xyz.end(), {2 * unit(rng), unit(rng), unit(rng)});
  SparseMatrix S = locator.evaluationOperator(xyz, 1e-6);
  Eigen::VectorXd exact = problem.exactNodal();
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    Eigen::VectorXd uk(problem.mesh().nodeCount());
    for (size_t a = 0; a < problem.mesh().nodeCount(); ++a) uk(a) = exact(3 * a + k);
    Eigen::VectorXd at_points = S * uk;
    for (int i = 0; i < 200; ++i) {
      double x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
      double value = k == 0 ? 0.1 + x - 2 * y + 0.5 * z : k == 1 ? y : x + y + z;
      worst = std::max(worst, std::abs(at_points(i) - value));
    }
  }
  // Rows of S are partitions of unity.
  Eigen::VectorXd ones = S * Eigen::VectorXd::Ones(S.cols());
  EXPECT_LT((ones.array() - 1).abs().maxCoeff(), 1e-12);
  std::cout << element << " evaluation of an affine field at 200 points: max error " << worst << "\n";
  EXPECT_LT(worst, 1e-12);
}

}  // namespace

TEST(FeEvaluation, AffineFieldAtPointsTets) { checkEvaluation("tet"); }
TEST(FeEvaluation, AffineFieldAtPointsHexes) { checkEvaluation("hex"); }

TEST(FeOutput, HdfDatasetsHaveMeshSizes) {
  auto dir = tempDir("output");
  auto scene = sceneFrom(std::string(kMaterial) + R"(
[fe.mesh]
element = "hex"
size = 0.5
[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [2.0, 1.0, 1.0]
[[fe.dirichlet]]
where = { x = 0.0 }
value = ["0", "0", "0"]
[[fe.traction]]
where = { x = 2.0 }
value = ["0", "-1", "0"]
)");
  ElasticProblem problem(scene, ".");
  problem.assemble();
  problem.factorize();
  Eigen::VectorXd u = problem.solve(problem.sceneControls());
  writeSolution(problem, u, dir);
  hid_t file = H5Fopen((dir / "fe_solution.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  auto dims = [&](const char* name) {
    hid_t set = H5Dopen2(file, name, H5P_DEFAULT);
    hid_t space = H5Dget_space(set);
    hsize_t d[2] = {0, 1};
    H5Sget_simple_extent_dims(space, d, nullptr);
    H5Sclose(space);
    H5Dclose(set);
    return std::make_pair(d[0], d[1]);
  };
  const Mesh& mesh = problem.mesh();
  EXPECT_EQ(dims("/mesh/coordinates"), std::make_pair(hsize_t(mesh.nodeCount()), hsize_t(3)));
  EXPECT_EQ(dims("/mesh/topology"), std::make_pair(hsize_t(mesh.elementCount()), hsize_t(8)));
  EXPECT_EQ(dims("/fields/displacement").first, mesh.nodeCount());
  EXPECT_EQ(dims("/fields/stress"), std::make_pair(hsize_t(mesh.elementCount()), hsize_t(6)));
  std::vector<double> disp(3 * mesh.nodeCount());
  hid_t set = H5Dopen2(file, "/fields/displacement", H5P_DEFAULT);
  H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, disp.data());
  H5Dclose(set);
  H5Fclose(file);
  for (size_t i = 0; i < disp.size(); ++i) ASSERT_EQ(disp[i], u(i));
  EXPECT_LT(u.minCoeff(), 0);  // the tip bends down
  EXPECT_TRUE(std::filesystem::exists(dir / "fe_solution.xdmf"));
}

TEST(FeMesh, MshFileWithPhysicalGroups) {
  // Two hexahedra [0,2]×[0,1]×[0,1] in MSH 2.2 with a physical surface
  // "left" (x = 0) and a physical volume "body".
  auto dir = tempDir("msh");
  std::ofstream msh(dir / "two_hex.msh");
  msh << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 1 \"left\"\n3 2 \"body\"\n$EndPhysicalNames\n"
      << "$Nodes\n12\n";
  int tag = 1;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 3; ++i) msh << tag++ << " " << i << " " << j << " " << k << "\n";
  // node(i,j,k) = 1 + i + 3 j + 6 k
  auto n = [](int i, int j, int k) { return 1 + i + 3 * j + 6 * k; };
  msh << "$EndNodes\n$Elements\n3\n"
      << "1 3 2 1 1 " << n(0, 0, 0) << " " << n(0, 1, 0) << " " << n(0, 1, 1) << " " << n(0, 0, 1) << "\n";
  for (int e = 0; e < 2; ++e)
    msh << 2 + e << " 5 2 2 1 " << n(e, 0, 0) << " " << n(e + 1, 0, 0) << " " << n(e + 1, 1, 0) << " "
        << n(e, 1, 0) << " " << n(e, 0, 1) << " " << n(e + 1, 0, 1) << " " << n(e + 1, 1, 1) << " "
        << n(e, 1, 1) << "\n";
  msh << "$EndElements\n";
  msh.close();
  auto scene = sceneFrom(std::string(kMaterial) + R"(
[fe.mesh]
file = "two_hex.msh"
[[fe.dirichlet]]
where = { group = "left" }
value = ["0", "0", "0"]
[[fe.traction]]
where = { x = 2.0 }
value = ["100", "0", "0"]
)");
  ElasticProblem problem(scene, dir);
  EXPECT_EQ(problem.mesh().type, ElementType::kHex8);
  EXPECT_EQ(problem.mesh().nodeCount(), 12u);
  EXPECT_EQ(problem.mesh().elementCount(), 2u);
  EXPECT_EQ(problem.mesh().groups.at("left").size(), 4u);
  EXPECT_NEAR(problem.mesh().totalVolume(), 2.0, 1e-14);
  problem.assemble();
  problem.factorize();
  Eigen::VectorXd u = problem.solve(problem.sceneControls());
  EXPECT_GT(u(3 * (n(2, 1, 1) - 1)), 0);  // pulled in +x
  // A size for a file that already holds a mesh is a mistake worth naming.
  auto sized = sceneFrom(std::string(kMaterial) + "[fe.mesh]\nfile = \"two_hex.msh\"\nsize = 0.5\n");
  try {
    ElasticProblem p(sized, dir, true);
    FAIL() << "size accepted for a .msh";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fe.mesh.size"), std::string::npos) << e.what();
  }
}

TEST(FeMesh, CtSpecimenWithCutAroundCrackTip) {
  // The local domain of the coupled C(T) run: the box [5,15]×[−4,4] around
  // the crack tip is removed; its faces form the group "interface" (Γ_c).
  auto scene = sceneFrom(std::string(kMaterial) + R"(
[fe.mesh]
file = "ct_specimen.geo"
parameters = ["cut = 1", "h = 1.5"]
[[fe.dirichlet]]
where = { group = "top_hole" }
value = ["0", "0.03", "0"]
[[fe.dirichlet]]
where = { group = "bottom_hole" }
value = ["0", "-0.03", "0"]
[fe.control]
where = { group = "interface" }
)");
  ElasticProblem problem(scene, OBM_CONFIG_DIR, true);
  const Mesh& mesh = problem.mesh();
  ASSERT_TRUE(mesh.groups.count("interface"));
  const double W = 20, a = 10, N = 0.8, r = W / 8;
  // The notch already removed (a − 5) × N of the cut box.
  const double volume = 1.25 * W * 1.2 * W - 2 * M_PI * r * r - (0.25 * W + a) * N - (10 * 8 - (a - 5) * N);
  EXPECT_NEAR(mesh.totalVolume(), volume, 5e-3 * volume);
  for (int n : mesh.groups.at("interface")) {
    const auto& p = mesh.nodes[n];
    bool on_box = std::abs(p[0] - 5) < 1e-9 || std::abs(p[0] - 15) < 1e-9 || std::abs(std::abs(p[1]) - 4) < 1e-9;
    EXPECT_TRUE(on_box) << p[0] << " " << p[1] << " " << p[2];
  }
  EXPECT_EQ(problem.controlCount(), 3 * mesh.groups.at("interface").size());
}

TEST(FeMesh, GeoParameterWithoutValueIsRejected) {
  auto scene = sceneFrom(std::string(kMaterial) + "[fe.mesh]\nfile = \"ct_specimen.geo\"\nparameters = [\"cut\"]\n");
  try {
    ElasticProblem problem(scene, OBM_CONFIG_DIR, true);
    FAIL();
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fe.mesh.parameters"), std::string::npos) << e.what();
  }
}
