// calculix_compare SCENE CLOUD: ccx_participant against fe_solver on a
// scene's own mesh, at the overlap points pd_solver announces for it
// (CLOUD, from `pd_solver check SCENE --role nonlocal --write-overlap-cloud`).
// Prints "key = value" lines: one forward's overlap values (relative
// difference, max-norm and 2-norm), one adjoint's gradient against
// fe_solver's and against central differences of ccx's forward, and the
// wall time of each. Exits 1 when the forward differs by more than 1e-6 of
// its largest value (7 printed digits: 5e-7 of each) or the adjoint misses
// the finite differences by more than 1e-5 (see the unit test's note).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <random>

#include <unistd.h>

#include "obm/fe/participant.hpp"
#include "obm/log.hpp"
#include "obm/scene.hpp"
#include "src/participant.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double maxAbs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}
double norm(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s);
}
std::vector<double> minus(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  return d;
}
double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  obm::log::setProgram("calculix_compare");
  if (argc != 3) {
    std::cerr << "usage: calculix_compare SCENE CLOUD\n";
    return 2;
  }
  try {
    const std::filesystem::path scene_file = argv[1];
    const obm::sdk::OverlapCloud cloud = obm::sdk::readOverlapCloud(argv[2]);
    // One folder per process: CTest runs the comparisons of two scenes at once,
    // and a shared folder let one's clean-up delete the other's ccx files.
    const std::filesystem::path dir =
        std::filesystem::temp_directory_path() / ("obm_calculix_compare-" + std::to_string(getpid()));
    std::filesystem::remove_all(dir);
    auto context = [&](const std::string& name) {
      obm::sdk::RunContext c;
      c.scene_file = scene_file;
      c.run_dir = dir / name;
      c.role = obm::sdk::Role::kLocal;
      return c;
    };
    obm::scene::Scene ccx_scene = obm::scene::Scene::load(scene_file);
    obm::calculix::CalculixParticipant ccx(ccx_scene, context("ccx"));
    auto t = Clock::now();
    obm::scene::Scene fe_scene = obm::scene::Scene::load(scene_file);
    obm::fe::FeParticipant fe(fe_scene, context("fe"));
    std::cout << "fe_solver_setup_seconds = " << since(t) << "\n";
    ccx.receiveOverlapCloud(cloud);
    fe.receiveOverlapCloud(cloud);

    // Controls of the size of the Dirichlet data, smooth along Γ_c.
    const auto& problem = ccx.problem();
    const double scale = std::max(problem.dataValues().size() ? problem.dataValues().cwiseAbs().maxCoeff() : 0.0, 1e-3);
    std::vector<double> nu(problem.controlCount());
    for (size_t j = 0; j < problem.controlNodes().size(); ++j) {
      const auto& x = problem.mesh().nodes[problem.controlNodes()[j]];
      for (int k = 0; k < 3; ++k) nu[3 * j + k] = 0.5 * scale * std::sin(0.3 * x[0] + 0.7 * x[1] + 1.1 * x[2] + k);
    }
    std::cout << "nodes = " << problem.mesh().nodeCount() << "\ncontrols = " << nu.size()
              << "\noverlap_points = " << cloud.size() << "\n";
    t = Clock::now();
    const std::vector<double> d_ccx = ccx.forward(nu).overlap_values;
    std::cout << "ccx_forward_seconds = " << since(t) << "\n";
    t = Clock::now();
    const std::vector<double> d_fe = fe.forward(nu).overlap_values;
    std::cout << "fe_solver_forward_seconds = " << since(t) << "\n";
    const double forward_max = maxAbs(minus(d_ccx, d_fe)) / maxAbs(d_fe);
    std::cout << "forward_relative_difference_max = " << forward_max << "\n";
    std::cout << "forward_relative_difference_l2 = " << norm(minus(d_ccx, d_fe)) / norm(d_fe) << "\n";

    std::mt19937 random(11);
    std::uniform_real_distribution<double> uniform(-1, 1);
    std::vector<double> seed(3 * cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i)
      for (int k = 0; k < 3; ++k) seed[3 * i + k] = cloud.weights[i] * uniform(random);
    t = Clock::now();
    const std::vector<double> g = ccx.adjoint(seed);
    std::cout << "ccx_adjoint_seconds = " << since(t) << "\n";
    t = Clock::now();
    const std::vector<double> g_fe = fe.adjoint(seed);
    std::cout << "fe_solver_adjoint_seconds = " << since(t) << "\n";
    std::cout << "adjoint_relative_difference_max = " << maxAbs(minus(g, g_fe)) / maxAbs(g_fe) << "\n";
    std::cout << "adjoint_relative_difference_l2 = " << norm(minus(g, g_fe)) / norm(g_fe) << "\n";
    // Central differences of ccx's own forward, the step as large as the controls.
    double worst_fd = 0;
    const double h = maxAbs(nu);
    for (int direction = 0; direction < 3; ++direction) {
      std::vector<double> p(nu.size()), plus = nu, less = nu;
      for (size_t i = 0; i < p.size(); ++i) {
        p[i] = uniform(random);
        plus[i] += h * p[i];
        less[i] -= h * p[i];
      }
      const auto both = ccx.forwardBatch({plus, less});
      const double difference = (dot(seed, both[0].overlap_values) - dot(seed, both[1].overlap_values)) / (2 * h);
      const double derivative = dot(g, p);
      const double relative = std::abs(difference - derivative) / std::abs(derivative);
      std::cout << "fd_direction_" << direction << " = adjoint " << derivative << ", central difference " << difference
                << ", relative " << relative << "\n";
      worst_fd = std::max(worst_fd, relative);
    }
    std::cout << "fd_relative_difference_worst = " << worst_fd << "\n";
    std::cout << "ccx_runs = " << ccx.ccxRuns() << "\nccx_seconds = " << ccx.ccxSeconds() << "\n";
    const bool ok = forward_max <= 1e-6 && worst_fd <= 1e-5;
    std::cout << (ok ? "PASS" : "FAIL") << ": forward within 1e-6 (" << forward_max
              << "), adjoint within 1e-5 of central differences (" << worst_fd << ")\n";
    if (ok) std::filesystem::remove_all(dir);  // a failure keeps its decks and logs
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    obm::log::error() << e.what();
    return 1;
  }
}
