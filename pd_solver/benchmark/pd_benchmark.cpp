// pd_benchmark: cost of the PD solver paths on growing lattices (not a test).
// A block [0,n]³ (h = 1, δ = 3.015h) clamped on the slab x < 2δ, loaded by a
// uniform body force; times to build families, assemble (direct) or set up the
// preconditioner (matrix-free), factorize, solve, and peak memory (VmHWM).
//
// Usage: pd_benchmark [series]             run the default series, one process per case
//        pd_benchmark case N direct|matrix_free|lattice_fft   run one case, print one row
//                                          (200 lattice_fft: 8 M points, ≈ 8 GiB)
//        pd_benchmark products N           time y = K u by the bond loop and by the
//                                          lattice FFT (and the circulant preconditioner)
//                                          on 1 and 2 threads, side by side
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <omp.h>

#include "obm/numbers.hpp"
#include "obm/cli.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"

#include <random>

#include "obm/pd/lattice.hpp"
#include "obm/pd/lattice_operator.hpp"
#include "obm/pd/nonlocal_problem.hpp"

namespace {

std::string blockScene(int n, const std::string& solver) {
  const std::string e = std::to_string(n);
  return
      "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n"
      "[pd]\nspacing = 1.0\nhorizon = 3.015\nsolver = \"" + solver + "\"\nmemory_limit_gib = 20\n"
      "body_force = [\"0\", \"0\", \"-1\"]\n[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [" + e + ", " + e +
      ", " + e + "]\n[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 2*delta\"\n"
      "u = [\"0\", \"0\", \"0\"]\n";
}

// Median seconds of `repeats` calls of f.
template <class F>
double medianSeconds(int repeats, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const obm::Stopwatch clock;
    f();
    t.push_back(clock.seconds());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

int runProducts(int n) {
  auto scene = obm::scene::Scene::parse(blockScene(n, "matrix_free"), "benchmark.toml");
  const obm::pd::Discretization d = obm::pd::readDiscretization(scene, obm::pd::RunMode::kStandalone);
  // The bond loop's per-bond data take ≈ 76 bytes per directed bond: above
  // 70³ it is left out of the comparison (its time grows like the bonds).
  const bool with_loop = n <= 70;
  const obm::pd::Family family =
      with_loop ? obm::pd::buildLatticeFamilies(d.points, d.settings, obm::pd::buildStencil(d.settings),
                                                   obm::pd::LatticeSites(d.points), false).family
                : obm::pd::Family{};
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> uniform(-1, 1);
  Eigen::VectorXd u(3 * Eigen::Index(d.points.size()));
  for (auto& v : u) v = uniform(rng);
  std::vector<size_t> all(d.points.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  Eigen::VectorXd y, z;
  const int repeats = 7;
  std::printf("| lattice | points | threads | bond loop K u ms | lattice FFT K u ms | reflected preconditioner ms | "
              "circulant preconditioner ms | bond loop / FFT |\n|---|---|---|---|---|---|---|---|\n");
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    obm::pd::LatticeLpsOperator fft(d.points, d.settings);  // FFTW plans for this thread count
    fft.buildReflectedPreconditioner(all);
    fft.buildCirculantPreconditioner();
    double t_loop = std::nan("");
    if (with_loop) {
      const obm::pd::LpsOperator loop(d.points, family, d.settings.material);
      t_loop = medianSeconds(repeats, [&] { loop.applyInto(u, y); });
    }
    const double t_fft = medianSeconds(repeats, [&] { fft.applyInto(u, y); });
    const double t_reflected = medianSeconds(repeats, [&] { fft.reflectedInverse(u, all, z); });
    const double t_circulant = medianSeconds(repeats, [&] { fft.circulantInverse(u, all, z); });
    std::printf("| %d^3 | %zu | %d | %.1f | %.1f | %.1f | %.1f | %.2f |\n", n, d.points.size(), threads, 1e3 * t_loop,
                1e3 * t_fft, 1e3 * t_reflected, 1e3 * t_circulant, t_loop / t_fft);
    std::fflush(stdout);
  }
  return 0;
}

int runCase(int n, const std::string& solver) {
  auto scene = obm::scene::Scene::parse(blockScene(n, solver), "benchmark.toml");
  obm::pd::NonlocalProblem problem(obm::pd::readDiscretization(scene, obm::pd::RunMode::kStandalone),
                                   nullptr);
  obm::Stopwatch clock;
  problem.setup();
  const double t_families = clock.seconds();
  clock.restart();
  problem.assemble();
  const double t_assemble = clock.seconds();
  clock.restart();
  problem.factorize();
  const double t_factorize = clock.seconds();
  clock.restart();
  const Eigen::VectorXd u = problem.solve({});
  const double t_solve = clock.seconds();
  const double peak = obm::peakMemoryBytes();
  const double points = double(problem.points().size());
  const double bonds = double(problem.bondTotal());
  const size_t free_points = problem.points().count(obm::pd::Region::kFree);
  // |u| to 15 digits: the answer itself, to compare builds and paths by.
  std::printf("| %s | %d^3 | %.0f | %zu | %.0f | %.3f | %.3f | %.3f | %.3f | %zu | %.1f | %.0f | %.0f | %.15e |\n",
              solver.c_str(), n, points, 3 * free_points, bonds, t_families, t_assemble, t_factorize,
              t_solve, problem.lastIterations(), peak / obm::kBytesPerMiB, peak / points, peak / bonds, u.norm());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  obm::cli::Parser parser("pd_benchmark",
                          "pd_benchmark [series]\n       pd_benchmark case N direct|matrix_free|lattice_fft\n"
                          "       pd_benchmark products N");
  parser.command("series", {}).command("case", {"N", "PATH"}).command("products", {"N"});
  try {
    const std::vector<std::string> words(argv + 1, argv + argc);
    const obm::cli::Parsed options = parser.parse(words.empty() ? std::vector<std::string>{"series"} : words);
    if (obm::cli::printedUsage(parser, options)) return 0;
    auto lattice = [&] {
      const long n = std::strtol(options.positional(0).c_str(), nullptr, 10);
      if (n < 1) throw obm::ConfigError("N must be a positive lattice size, not '" + options.positional(0) + "'");
      return int(n);
    };
    if (options.command() == "products") return runProducts(lattice());
    if (options.command() == "case") {
      const std::string path = options.positional(1);
      if (path != "direct" && path != "matrix_free" && path != "lattice_fft")
        throw obm::ConfigError("PATH must be direct, matrix_free or lattice_fft, not '" + path + "'");
      return runCase(lattice(), path);
    }
    std::printf("| path | lattice | points | free dofs | directed bonds | families s | assemble s | "
                "factorize s | solve s | CG its | peak MiB | peak B/point | peak B/bond | |u| |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::fflush(stdout);
    // Each case in its own process (its own peak memory); a case that fails
    // is named and fails the series, its row is missing from the table.
    const std::string self = argv[0];
    int failed = 0;
    const auto run_case = [&](int n, const char* solver) {
      const std::string command = self + " case " + std::to_string(n) + " " + solver;
      if (std::system(command.c_str()) != 0) {
        obm::log::error() << "pd_benchmark: case " << n << "^3 " << solver << " failed (" << command << ")";
        ++failed;
      }
    };
    for (int n : {10, 12, 14, 16, 18}) run_case(n, "direct");
    for (int n : {10, 14, 18, 22, 26, 30}) run_case(n, "matrix_free");
    for (int n : {10, 20, 30, 50, 70, 100}) run_case(n, "lattice_fft");
    return failed == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "pd_benchmark: " << e.what() << std::endl;
    return 1;
  }
}
