// PD points from a gmsh mesh: element centroids and volumes.
#include <gmsh.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "obm/errors.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

// A box [0,a]³ meshed by extrusion: `structured` gives n³ hexahedra (the same
// points as the lattice), otherwise unstructured tetrahedra.
std::filesystem::path writeBoxMesh(const std::string& name, double a, int n, bool structured) {
  const auto file = std::filesystem::temp_directory_path() / name;
  gmsh::initialize(0, nullptr, false);
  gmsh::option::setNumber("General.Terminal", 0);
  gmsh::model::add(name);
  if (structured) {
    const int p = gmsh::model::geo::addPoint(0, 0, 0, a / n);
    gmsh::vectorpair line, surface, volume;
    gmsh::model::geo::extrude({{0, p}}, a, 0, 0, line, {n}, {}, true);
    gmsh::model::geo::extrude({line[1]}, 0, a, 0, surface, {n}, {}, true);
    gmsh::model::geo::extrude({surface[1]}, 0, 0, a, volume, {n}, {}, true);
    gmsh::model::geo::synchronize();
  } else {
    gmsh::model::occ::addBox(0, 0, 0, a, a, a);
    gmsh::model::occ::synchronize();
    gmsh::option::setNumber("Mesh.MeshSizeMax", a / n);
  }
  gmsh::model::mesh::generate(3);
  gmsh::write(file.string());
  gmsh::finalize();
  return file;
}

}  // namespace

TEST(PdMesh, TetrahedraVolumesSumToTheBody) {
  const auto file = writeBoxMesh("pd_mesh_tets.msh", 2.0, 4, false);
  const std::string text = "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n"
                           "[pd]\nspacing = 0.5\nhorizon = 1.5\nmesh = \"" + file.string() + "\"\n";
  auto d = pdtest::read(text, RunMode::kStandalone);
  double total = 0;
  for (size_t i = 0; i < d.points.size(); ++i) {
    total += d.points.volume[i];
    EXPECT_TRUE((d.points.x[i].array() > 0).all() && (d.points.x[i].array() < 2).all());
  }
  std::cout << d.points.size() << " tetrahedra, total volume " << total << "\n";
  EXPECT_GT(d.points.size(), 64u);
  EXPECT_NEAR(total, 8.0, 1e-12);
}

// 15³ structured hexahedra: the same points as the lattice, so the affine
// patch test is exact there too.
TEST(PdMesh, StructuredHexMeshPassesPatchTest) {
  const auto file = writeBoxMesh("pd_mesh_hex.msh", 15.0, 15, true);
  std::string text = pdtest::patchScene(15, 6, 9, 0.3, "full");
  const std::string boxes = "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [15, 15, 15]\n";
  text.replace(text.find(boxes), boxes.size(), "mesh = \"" + file.string() + "\"\n");
  NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
  problem.run();
  ASSERT_EQ(problem.points().size(), 3375u);
  ASSERT_EQ(problem.points().count(Region::kFree), 27u);
  const Eigen::VectorXd u = problem.solve({});
  double e2 = 0, x2 = 0;
  for (size_t i = 0; i < problem.points().size(); ++i) {
    e2 += (u.segment<3>(3 * i) - problem.points().exact[i]).squaredNorm();
    x2 += problem.points().exact[i].squaredNorm();
  }
  std::cout << "hex-mesh patch test relative error " << std::sqrt(e2 / x2) << "\n";
  EXPECT_LT(std::sqrt(e2 / x2), 1e-10);
}

TEST(PdMesh, MissingMeshFileNamesTheKey) {
  const std::string text = "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n"
                           "[pd]\nspacing = 0.5\nhorizon = 1.5\nmesh = \"/nonexistent/x.msh\"\n";
  try {
    pdtest::read(text, RunMode::kStandalone);
    FAIL() << "no error";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("pd.mesh"), std::string::npos) << e.what();
  }
}

TEST(PdMesh, LatticeFftOnMeshPointsIsAnErrorNamingTheKey) {
  const std::string text = "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n"
                           "[pd]\nspacing = 0.5\nhorizon = 1.5\nsolver = \"lattice_fft\"\nmesh = \"/nonexistent/x.msh\"\n";
  try {
    pdtest::read(text, RunMode::kStandalone);
    FAIL() << "no error";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("pd.solver: lattice_fft needs a regular lattice"), std::string::npos)
        << e.what();
  }
}
