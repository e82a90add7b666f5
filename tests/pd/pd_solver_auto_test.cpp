// pd.solver = "auto" (the default): the path it picks for each kind of scene
// (docs/pd_benchmark.md, "solver = auto"), named in the log's first line,
// and explicit choices kept.
#include <gmsh.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "obm/pd/solver_path.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

const std::string kMaterial = "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n";

// Cube [0, n]³, h = 1, δ = 3.015 (≈ 115 directed bonds per point); `extra`
// goes into [pd]. Coupled: η_c at x < 2δ and an overlap; standalone: that
// layer clamped.
std::string cubeScene(int n, const std::string& extra, bool coupled) {
  const std::string e = std::to_string(n);
  std::string text = kMaterial + "[pd]\nspacing = 1.0\nhorizon = 3.015\n" + extra +
                     "body_force = [\"0\", \"0\", \"-1\"]\n[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [" + e + ", " + e +
                     ", " + e + "]\n";
  if (coupled)
    return text + "[[pd.regions]]\nkind = \"control\"\nwhere = \"x < 2*delta\"\n[[pd.overlap]]\nwhere = \"x < 3*delta\"\n";
  return text + "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 2*delta\"\nu = [\"0\", \"0\", \"0\"]\n";
}

RunMode modeOf(bool coupled) { return coupled ? RunMode::kCoupled : RunMode::kStandalone; }

// The first line a problem logs: the path and why.
std::string firstLogLine(const std::string& text, bool coupled) {
  std::ostringstream log;
  NonlocalProblem problem(pdtest::read(text, modeOf(coupled)), &log);
  problem.setup();
  return log.str().substr(0, log.str().find('\n'));
}

// Settings only: what "auto" decides is known before a point is built.
Settings settingsOf(const std::string& text, bool coupled) {
  auto scene = obm::scene::Scene::parse(text);
  return readDiscretization(scene, modeOf(coupled), /*build_points=*/false).settings;
}

// Tetrahedra of the box [0,a]³, size a/n.
std::filesystem::path writeTetMesh(const std::string& name, double a, int n) {
  const auto file = std::filesystem::temp_directory_path() / name;
  gmsh::initialize(0, nullptr, false);
  gmsh::option::setNumber("General.Terminal", 0);
  gmsh::model::add(name);
  gmsh::model::occ::addBox(0, 0, 0, a, a, a);
  gmsh::model::occ::synchronize();
  gmsh::option::setNumber("Mesh.MeshSizeMax", a / n);
  gmsh::model::mesh::generate(3);
  gmsh::write(file.string());
  gmsh::finalize();
  return file;
}

}  // namespace

TEST(PdSolverAuto, StandaloneLatticeTakesLatticeFft) {
  const std::string line = firstLogLine(cubeScene(8, "", false), false);
  EXPECT_EQ(line.rfind("solver \"lattice_fft\" (pd.solver = \"auto\"): standalone, 512 lattice points", 0), 0u)
      << line;
  EXPECT_NE(line.find("one solve, where CG costs less than a factorization"), std::string::npos) << line;
}

TEST(PdSolverAuto, StandaloneMeshPointsTakeMatrixFree) {
  const auto mesh = writeTetMesh("pd_auto_cube.msh", 6.0, 4);
  const std::string text = kMaterial + "[pd]\nspacing = 1.5\nhorizon = 2.25\nmesh = \"" + mesh.string() +
                           "\"\nbody_force = [\"0\", \"0\", \"-1\"]\n"
                           "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 2.3\"\nu = [\"0\", \"0\", \"0\"]\n";
  const std::string line = firstLogLine(text, false);
  EXPECT_EQ(line.rfind("solver \"matrix_free\" (pd.solver = \"auto\"): standalone, ", 0), 0u) << line;
  EXPECT_NE(line.find(" mesh points "), std::string::npos) << line;
  EXPECT_NE(line.find("CG with the bond loop"), std::string::npos) << line;
  std::filesystem::remove(mesh);
}

TEST(PdSolverAuto, SmallCoupledLatticeTakesDirect) {
  const std::string line = firstLogLine(cubeScene(8, "", true), true);
  EXPECT_EQ(line.rfind("solver \"direct\" (pd.solver = \"auto\"): coupled, 512 lattice points", 0), 0u) << line;
}

TEST(PdSolverAuto, LargeCoupledLatticeTakesLatticeFft) {
  // 20³ points at δ = 3.015 h: the direct estimate (≈ 3.7 GiB) above kAutoDirectFactorGiB.
  const Settings s = settingsOf(cubeScene(20, "", true), true);
  EXPECT_EQ(s.solver->name(), "lattice_fft") << s.solver_choice;
  EXPECT_NE(s.solver_choice.find("above the limit of auto (2.5 GiB)"), std::string::npos) << s.solver_choice;
}

TEST(PdSolverAuto, PathKeyKeepsTheChoiceToItsPath) {
  // Small and coupled would be direct; the lattice_fft key asks for that path.
  const Settings fft = settingsOf(cubeScene(8, "preconditioner = \"circulant\"\n", true), true);
  EXPECT_EQ(fft.solver->name(), "lattice_fft") << fft.solver_choice;
  const Settings direct = settingsOf(cubeScene(8, "condition_estimate = true\n", false), false);
  EXPECT_EQ(direct.solver->name(), "direct") << direct.solver_choice;
}

TEST(PdSolverAuto, MemoryLimitPassesOverAPath) {
  // Direct's factor estimate (all points free) above the limit: the next rule's path.
  const Settings s = settingsOf(cubeScene(8, "memory_limit_gib = 0.1\n", true), true);
  EXPECT_EQ(s.solver->name(), "lattice_fft") << s.solver_choice;
  EXPECT_NE(s.solver_choice.find("not direct: about"), std::string::npos) << s.solver_choice;
}

TEST(PdSolverAuto, ExplicitChoiceIsKept) {
  for (const char* path : {"direct", "matrix_free", "lattice_fft"}) {
    const std::string line = firstLogLine(cubeScene(8, "solver = \"" + std::string(path) + "\"\n", false), false);
    EXPECT_EQ(line, "solver \"" + std::string(path) + "\" (pd.solver)");
  }
}
