#pragma once
// Helpers shared by the FE tests: scenes from text, solved problems, errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "obm/fe/problem.hpp"
#include "obm/scene.hpp"

namespace obm::fe::testing {

inline std::filesystem::path tempDir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("obm_fe_test_" + name);
  std::filesystem::create_directories(dir);
  return dir;
}

// The material of the unit-cube tests, and [exact] data on its whole boundary.
inline constexpr const char* kLame = R"(
[material]
lambda = 109.62
mu = 73.08
)";
inline constexpr const char* kWholeBoundaryExact = R"(
[[fe.dirichlet]]
where = { condition = "min(x, y, z) < 1e-9 || max(x, y, z) > 1 - 1e-9" }
exact = true
)";

inline scene::Scene sceneFrom(const std::string& text) { return scene::Scene::parse(text, "test.toml"); }

struct Solved {
  std::unique_ptr<ElasticProblem> problem;
  Eigen::VectorXd u;
  // max over nodes and components of |u − u_exact|, and of |u_exact|
  double max_error = 0, max_exact = 0;
};

inline Solved solveScene(const std::string& text, const std::filesystem::path& dir = ".") {
  scene::Scene scene = sceneFrom(text);
  Solved s;
  s.problem = std::make_unique<ElasticProblem>(scene, dir);
  s.problem->assemble();
  s.problem->factorize();
  s.u = s.problem->solve(s.problem->sceneControls());
  if (s.problem->hasExact()) {
    Eigen::VectorXd exact = s.problem->exactNodal();
    s.max_error = (s.u - exact).cwiseAbs().maxCoeff();
    s.max_exact = exact.cwiseAbs().maxCoeff();
  }
  return s;
}

}  // namespace obm::fe::testing
