// ccx_participant against fe_solver on the same scene: forward overlap values
// equal to CalculiX's printed precision, the adjoint from ccx's reaction
// forces against finite differences of ccx's own forward, and every way a ccx
// run can fail named with its cause. Every solve here is a real ccx run.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <random>

#include "obm/errors.hpp"
#include "obm/fe/participant.hpp"
#include "obm/scene.hpp"
#include "src/deck.hpp"
#include "src/participant.hpp"
#include "src/results.hpp"

namespace obm::calculix {
namespace {

std::filesystem::path tempDir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("obm_calculix_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// A 2 × 1 × 1 block held at x = 0, its controls on x = 2, and (with loads)
// a traction on y = 1 and a body force, so that every kind of data reaches
// the deck.
std::string blockScene(const std::string& element, int order, const std::string& calculix = "", bool loads = true) {
  const std::string traction = R"(
[[fe.traction]]
where = { y = 1.0 }
value = ["0.1 * x", "0", "0.2"]
)";
  return R"(
[material]
youngs_modulus = 200.0
poisson_ratio = 0.3

[fe]
)" + std::string(loads ? R"(body_force = ["0", "0", "-0.5"])" : "") + R"(

[fe.mesh]
element = ")" + element + R"("
order = )" + std::to_string(order) + R"(
size = 0.34

[[fe.mesh.box]]
min = [0.0, 0.0, 0.0]
max = [2.0, 1.0, 1.0]

[[fe.dirichlet]]
where = { x = 0.0 }
value = ["0", "0.001 * y", "0"]
)" + (loads ? traction : "") + R"(
[fe.control]
where = { x = 2.0 }
)" + calculix;
}

struct Pair {
  std::filesystem::path dir;
  std::unique_ptr<CalculixParticipant> ccx;
  std::unique_ptr<fe::FeParticipant> fe;
  sdk::OverlapCloud cloud;
};

sdk::RunContext contextIn(const std::filesystem::path& dir, const std::string& name) {
  sdk::RunContext context;
  context.scene_file = dir / "scene.toml";
  context.run_dir = dir / name;
  context.role = sdk::Role::kLocal;
  return context;
}

// Points inside the block (none on a node), the same cloud for both.
sdk::OverlapCloud cloudInBlock() {
  sdk::OverlapCloud cloud;
  for (double x = 0.13; x < 2; x += 0.29)
    for (double y = 0.07; y < 1; y += 0.23)
      for (double z = 0.11; z < 1; z += 0.31) {
        cloud.coordinates.insert(cloud.coordinates.end(), {x, y, z});
        cloud.weights.push_back(1.0);
      }
  return cloud;
}

// In a fresh folder, unless `keep_folder` (a stand-in for ccx is there already).
Pair makePair(const std::string& name, const std::string& text, bool with_fe = true, bool keep_folder = false) {
  Pair p;
  p.dir = keep_folder ? std::filesystem::temp_directory_path() / ("obm_calculix_test_" + name) : tempDir(name);
  std::ofstream(p.dir / "scene.toml") << text;
  scene::Scene ccx_scene = scene::Scene::parse(text, (p.dir / "scene.toml").string());
  p.ccx = std::make_unique<CalculixParticipant>(ccx_scene, contextIn(p.dir, "ccx"));
  p.cloud = cloudInBlock();
  p.ccx->receiveOverlapCloud(p.cloud);
  if (with_fe) {
    scene::Scene fe_scene = scene::Scene::parse(text, (p.dir / "scene.toml").string());
    p.fe = std::make_unique<fe::FeParticipant>(fe_scene, contextIn(p.dir, "fe"));
    p.fe->receiveOverlapCloud(p.cloud);
  }
  return p;
}

// Smooth controls on Γ_c (x = 2), of the size of the field the data make.
std::vector<double> smoothControls(const CalculixParticipant& participant, double scale = 1.0) {
  std::vector<double> nu(participant.problem().controlCount());
  const auto& nodes = participant.problem().controlNodes();
  for (size_t j = 0; j < nodes.size(); ++j) {
    const auto& x = participant.problem().mesh().nodes[nodes[j]];
    nu[3 * j] = scale * 1e-3 * (1 + x[1] * x[2]);
    nu[3 * j + 1] = scale * 2e-3 * x[2];
    nu[3 * j + 2] = scale * -1e-3 * x[1];
  }
  return nu;
}

double maxAbs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

double maxDifference(const std::vector<double>& a, const std::vector<double>& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

TEST(CalculixResults, ReadsFortranNumbers) {
  double v = 0;
  EXPECT_TRUE(parseFortranNumber("1.234567E-03", v));
  EXPECT_DOUBLE_EQ(v, 1.234567e-3);
  EXPECT_TRUE(parseFortranNumber("-1.234567-100", v));  // three-digit exponent, no E
  EXPECT_DOUBLE_EQ(v, -1.234567e-100);
  EXPECT_FALSE(parseFortranNumber("1.2x", v));
  EXPECT_FALSE(parseFortranNumber("NaN", v));
  EXPECT_FALSE(parseFortranNumber("", v));
}

TEST(CalculixDeck, C3D10NodesAreCalculixsEdgeMidpoints) {
  // CalculiX's C3D10 reference nodes (its manual): the vertices, then the
  // midpoints of the edges 1-2, 2-3, 3-1, 1-4, 2-4, 3-4.
  const double expected[10][3] = {{0, 0, 0},   {1, 0, 0},     {0, 1, 0},   {0, 0, 1},     {0.5, 0, 0},
                                  {0.5, 0.5, 0}, {0, 0.5, 0}, {0, 0, 0.5}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  const CcxElement element = ccxElementFor(fe::ElementType::kTet10);
  EXPECT_EQ(element.type, "C3D10");
  ASSERT_EQ(element.ccx_to_mesh.size(), 10u);
  for (int k = 0; k < 10; ++k)
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(fe::Tet10::kNodeCoordinates[element.ccx_to_mesh[k]][c], expected[k][c]) << "CalculiX node " << k + 1;
}

TEST(CalculixDeck, RefusesTheTwentySevenNodeHexahedronByName) {
  try {
    ccxElementFor(fe::ElementType::kHex27);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("C3D20"), std::string::npos) << e.what();
  }
}

TEST(CalculixDeck, AnOrderTwoHexahedralSceneIsRefusedAtSetUp) {
  const std::filesystem::path dir = tempDir("hex27");
  scene::Scene scene = scene::Scene::parse(blockScene("hex", 2), (dir / "scene.toml").string());
  sdk::RunContext context = contextIn(dir, "ccx");
  context.check_only = true;  // refused by check already, before any run
  try {
    CalculixParticipant participant(scene, context);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("Q2 hexahedron elements (27 nodes)"), std::string::npos) << e.what();
  }
}

// One forward's overlap values against fe_solver's on the same mesh, as
// ccx prints them (one run) or refined (three runs), with the loads or
// without. As printed: within 1e-6 of their largest (7 significant digits,
// 5e-7 of each value). Refined without loads: the residual is printed to 7
// digits of itself, so the correction leaves about 5e-7 × 5e-7 of the field,
// and the deck's 14 digits about 1e-14; 1e-10 leaves room for the
// conditioning of the correction. With loads the residual at a loaded dof is
// printed to 5e-7 of the load, and only the 1e-6 of the print holds.
void expectForwardMatchesFeSolver(const std::string& element, int order, bool refine, bool loads, double tolerance) {
  const std::string name = element + std::to_string(order) + (refine ? "_refined" : "_printed") + (loads ? "_loads" : "");
  Pair p = makePair(name, blockScene(element, order, std::string("\n[calculix]\nrefine = ") + (refine ? "true" : "false") + "\n", loads));
  const std::vector<double> nu = smoothControls(*p.ccx);
  const size_t runs = p.ccx->ccxRuns();
  const std::vector<double> d_ccx = p.ccx->forward(nu).overlap_values;
  EXPECT_EQ(p.ccx->ccxRuns(), runs + (refine ? 3 : 1));
  const std::vector<double> d_fe = p.fe->forward(nu).overlap_values;
  const double relative = maxDifference(d_ccx, d_fe) / maxAbs(d_fe);
  std::cout << name << ": " << p.ccx->problem().mesh().nodeCount()
            << " nodes, max |d_ccx - d_fe| / max |d_fe| = " << relative << "\n";
  EXPECT_LE(relative, tolerance);
  EXPECT_GT(maxAbs(d_fe), 0);
  // evaluate() samples the same field.
  const std::vector<double> e_ccx = p.ccx->evaluate(p.cloud.coordinates);
  EXPECT_LE(maxDifference(e_ccx, d_ccx), 1e-15 * maxAbs(d_ccx));
}

TEST(CalculixForward, P1TetrahedraAsPrintedMatchFeSolver) { expectForwardMatchesFeSolver("tet", 1, false, true, 1e-6); }
TEST(CalculixForward, Q1HexahedraAsPrintedMatchFeSolver) { expectForwardMatchesFeSolver("hex", 1, false, true, 1e-6); }
TEST(CalculixForward, P2TetrahedraAsPrintedMatchFeSolver) { expectForwardMatchesFeSolver("tet", 2, false, true, 1e-6); }
TEST(CalculixForward, P1TetrahedraRefinedMatchFeSolver) { expectForwardMatchesFeSolver("tet", 1, true, false, 1e-10); }
TEST(CalculixForward, Q1HexahedraRefinedMatchFeSolver) { expectForwardMatchesFeSolver("hex", 1, true, false, 1e-10); }
TEST(CalculixForward, P2TetrahedraRefinedMatchFeSolver) { expectForwardMatchesFeSolver("tet", 2, true, false, 1e-10); }
TEST(CalculixForward, RefinedWithLoadsMatchFeSolver) { expectForwardMatchesFeSolver("hex", 1, true, true, 1e-6); }

TEST(CalculixForward, ABatchIsOneRunWithOneStepPerVector) {
  Pair p = makePair("batch", blockScene("hex", 1), /*with_fe=*/false);
  const std::vector<std::vector<double>> batch = {smoothControls(*p.ccx, 1.0), smoothControls(*p.ccx, -2.0),
                                                  smoothControls(*p.ccx, 0.5)};
  const size_t runs = p.ccx->ccxRuns();
  const auto results = p.ccx->forwardBatch(batch);
  EXPECT_EQ(p.ccx->ccxRuns(), runs + 3);  // the forward run and the two that refine it
  ASSERT_EQ(results.size(), 3u);
  for (size_t v = 0; v < batch.size(); ++v) {
    const std::vector<double> alone = p.ccx->forward(batch[v]).overlap_values;
    EXPECT_LE(maxDifference(results[v].overlap_values, alone), 1e-12 * maxAbs(alone)) << "vector " << v;
  }
  // The field of evaluate() is the batch's last.
  p.ccx->forwardBatch(batch);
  EXPECT_LE(maxDifference(p.ccx->evaluate(p.cloud.coordinates), results[2].overlap_values),
            1e-15 * maxAbs(results[2].overlap_values));
}

// The adjoint from ccx's reaction forces against central differences of
// ccx's own forward. d is affine in ν, so a difference has no truncation
// error: its error is the print's, about 5e-7 of the values differenced, over
// the change they see. A step that changes the field by as much as the field
// itself (h × the controls' size) keeps that near 1e-6 of the directional
// derivative; the check allows 1e-5.
TEST(CalculixAdjoint, MatchesFiniteDifferencesOfTheForwardAndFeSolversAdjoint) {
  Pair p = makePair("adjoint", blockScene("hex", 1));
  const std::vector<double> nu0 = smoothControls(*p.ccx);
  std::mt19937 random(7);
  std::uniform_real_distribution<double> uniform(-1, 1);
  std::vector<double> seed(3 * p.cloud.size());
  for (double& s : seed) s = uniform(random);
  const size_t runs = p.ccx->ccxRuns();
  const std::vector<double> g = p.ccx->adjoint(seed);
  EXPECT_EQ(p.ccx->ccxRuns(), runs + 1);
  const std::vector<double> g_fe = p.fe->adjoint(seed);
  const double against_fe = maxDifference(g, g_fe) / maxAbs(g_fe);
  std::cout << "adjoint: max |g_ccx - g_fe| / max |g_fe| = " << against_fe << "\n";
  EXPECT_LE(against_fe, 1e-5);
  const double h = maxAbs(nu0);
  for (int direction = 0; direction < 3; ++direction) {
    std::vector<double> pdir(nu0.size()), plus = nu0, minus = nu0;
    for (size_t i = 0; i < pdir.size(); ++i) {
      pdir[i] = uniform(random);
      plus[i] += h * pdir[i];
      minus[i] -= h * pdir[i];
    }
    const auto both = p.ccx->forwardBatch({plus, minus});
    const double difference = (dot(seed, both[0].overlap_values) - dot(seed, both[1].overlap_values)) / (2 * h);
    const double derivative = dot(g, pdir);
    std::cout << "direction " << direction << ": adjoint " << derivative << ", central difference " << difference
              << ", relative difference " << std::abs(difference - derivative) / std::abs(derivative) << "\n";
    EXPECT_LE(std::abs(difference - derivative), 1e-5 * std::abs(derivative));
  }
}

TEST(CalculixAdjoint, ABatchIsOneRun) {
  Pair p = makePair("adjoint_batch", blockScene("tet", 1), /*with_fe=*/false);
  std::vector<double> a(3 * p.cloud.size(), 0.0), b(3 * p.cloud.size(), 0.0);
  a[0] = 1;
  b[4] = -2;
  const size_t runs = p.ccx->ccxRuns();
  const auto gradients = p.ccx->adjointBatch({a, b});
  EXPECT_EQ(p.ccx->ccxRuns(), runs + 1);
  const std::vector<double> alone = p.ccx->adjoint(b);
  EXPECT_LE(maxDifference(gradients[1], alone), 1e-6 * maxAbs(alone));
}

// ---- failures: a stand-in for ccx, a shell script beside the scene --------

std::string withExecutable(const std::filesystem::path& dir, const std::string& script, double timeout = 60) {
  const auto file = dir / "fake_ccx.sh";
  std::filesystem::create_directories(dir);
  std::ofstream(file) << "#!/bin/sh\n" << script << "\n";
  std::filesystem::permissions(file, std::filesystem::perms::owner_all);
  return "\n[calculix]\nexecutable = \"./fake_ccx.sh\"\ntimeout = " + std::to_string(timeout) + "\n";
}

// The message of the error a forward throws, of type E.
template <class E>
std::string forwardError(const std::string& name, const std::string& script, double timeout = 60) {
  const std::filesystem::path dir = tempDir(name);
  Pair p = makePair(name, blockScene("tet", 1, withExecutable(dir, script, timeout)), /*with_fe=*/false,
                    /*keep_folder=*/true);
  try {
    p.ccx->forward(smoothControls(*p.ccx));
  } catch (const E& e) {
    std::cout << name << ": " << e.what() << "\n";
    return e.what();
  }
  ADD_FAILURE() << "forward did not throw the expected error";
  return "";
}

TEST(CalculixFailure, ADeckCcxRejectsIsReportedWithItsMessage) {
  // The deck made unusable on its way to ccx: a material that does not exist.
  const std::string message = forwardError<CcxError>(
      "rejected", "sed -i 's/MATERIAL=MATERIAL$/MATERIAL=MISSING/' \"$2.inp\"\nexec ccx \"$@\"");
  EXPECT_NE(message.find("ccx rejected forward.inp"), std::string::npos) << message;
  EXPECT_NE(message.find("*ERROR reading *SOLID SECTION: nonexistent material"), std::string::npos) << message;
}

TEST(CalculixFailure, CcxKilledIsNamedWithTheSignal) {
  const std::string message = forwardError<CcxError>("killed", "kill -KILL $$");
  EXPECT_NE(message.find("was killed by signal 9"), std::string::npos) << message;
}

TEST(CalculixFailure, CcxHangingIsKilledAtTheTimeLimit) {
  const auto started = std::chrono::steady_clock::now();
  const std::string message = forwardError<TimeoutError>("hangs", "exec sleep 60", 1.0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_NE(message.find("still running after the time limit of 1 s ([calculix] timeout)"), std::string::npos)
      << message;
  EXPECT_LT(seconds, 20);  // the set-up and the limit, not the 60 s of the stand-in
}

TEST(CalculixFailure, AResultsFileThatCannotBeReadIsNamedWithItsLine) {
  const std::string message = forwardError<CcxError>(
      "unreadable", "ccx \"$@\" >/dev/null\n"
                    "printf ' displacements (vx,vy,vz) for set NALL and time  0.1E+01\\n\\n 1 0.1 x 0\\n' >\"$2.dat\"");
  EXPECT_NE(message.find("forward.dat:3: 'x' is not a finite number"), std::string::npos) << message;
}

TEST(CalculixFailure, AMissingStepIsNamed) {
  const std::string message = forwardError<CcxError>("no_step", "ccx \"$@\" >/dev/null\n: >\"$2.dat\"");
  EXPECT_NE(message.find("0 blocks of displacements for set NALL, expected 1"), std::string::npos) << message;
}

TEST(CalculixFailure, ANonZeroExitIsNamedWithTheLastOutput) {
  const std::string message = forwardError<CcxError>("exit", "echo 'out of memory in spooles'\nexit 3");
  EXPECT_NE(message.find("failed with exit status 3"), std::string::npos) << message;
  EXPECT_NE(message.find("out of memory in spooles"), std::string::npos) << message;
}

TEST(CalculixFailure, NoCcxIsAConfigErrorNamingTheKey) {
  const std::filesystem::path dir = tempDir("missing");
  std::ofstream(dir / "scene.toml") << "";
  const std::string text = blockScene("tet", 1, "\n[calculix]\nexecutable = \"no_such_ccx_program\"\n");
  scene::Scene scene = scene::Scene::parse(text, (dir / "scene.toml").string());
  try {
    CalculixParticipant participant(scene, contextIn(dir, "ccx"));
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("calculix.executable: 'no_such_ccx_program' not found on PATH"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace obm::calculix
