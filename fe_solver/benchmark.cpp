// fe_benchmark: cost of the FE side against mesh size, for P1 and P2 tetrahedra
// and Q1 and Q2 hexahedra on the unit cube (clamped at x = 0, traction at x = 1):
// meshing, assembly, CHOLMOD factorization, one solve, and peak resident
// memory (VmHWM, reset before each case through /proc/self/clear_refs).
//   fe_benchmark [--max-seconds S] [--factorization supernodal|simplicial]
//                [--only tet|hex|tet2|hex2] [--output FILE]
// Not part of the test suite; it prints a Markdown table of measured numbers.
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "obm/cli.hpp"
#include "obm/log.hpp"
#include "obm/fe/problem.hpp"
#include "obm/timing.hpp"

namespace {

std::string firstLine(const std::string& file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return line.substr(line.find(':') + 1);
  return "unknown";
}

std::string factorization = "supernodal";

std::string scene(const std::string& element, int order, double size) {
  std::ostringstream s;
  s << "[material]\nbulk_modulus = 140e3\npoisson_ratio = 0.3\n"
    << "[fe]\nfactorization = \"" << factorization << "\"\n"
    << "[fe.mesh]\nelement = \"" << element << "\"\norder = " << order << "\nsize = " << size << "\n"
    << "[[fe.mesh.box]]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n"
    << "[[fe.dirichlet]]\nwhere = { x = 0.0 }\nvalue = [\"0\", \"0\", \"0\"]\n"
    << "[[fe.traction]]\nwhere = { x = 1.0 }\nvalue = [\"0\", \"-1\", \"0\"]\n";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  obm::cli::Parser parser("fe_benchmark",
                          "fe_benchmark [--max-seconds S] [--factorization supernodal|simplicial] "
                          "[--only tet|hex|tet2|hex2] [--output FILE]");
  parser.number("--max-seconds", "S", 60.0, "stop a series once one case takes longer than this").range(0, std::nullopt);
  parser.choice("--factorization", {"supernodal", "simplicial"}, "supernodal");
  parser.choice("--only", {"tet", "hex", "tet2", "hex2", "all"}, "all");
  parser.text("--output", "FILE", "", "also write the table there");
  double max_seconds = 0;
  std::string output, only;
  try {
    const obm::cli::Parsed options = parser.parse(argc, argv);
    if (obm::cli::printedUsage(parser, options)) return 0;
    max_seconds = options.number("--max-seconds");
    factorization = options.text("--factorization");
    only = options.text("--only") == "all" ? "" : options.text("--only");
    output = options.text("--output");
  } catch (const std::exception& e) {
    std::cerr << "fe_benchmark: " << e.what() << "\n";
    return 2;
  }
  obm::log::setLevel(obm::log::Level::kWarning);  // the table, not the solver's progress
  std::ostringstream table;
  table << "| element | nodes | elements | free dofs | mesh s | assembly s | factorization s | solve s | peak RSS MiB |\n"
        << "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  struct Series {
    const char* name;  // for --only
    const char* label;
    const char* element;
    int order;
    std::vector<double> sizes;
  };
  // The quadratic series at sizes whose dof counts meet the linear ones'.
  std::vector<Series> series = {
      {"tet", "P1 tet", "tet", 1, {0.2, 0.1, 0.07, 0.05, 0.04, 0.032, 0.026}},
      {"hex", "Q1 hex", "hex", 1, {1.0 / 8, 1.0 / 16, 1.0 / 24, 1.0 / 32, 1.0 / 40, 1.0 / 48, 1.0 / 56}},
      {"tet2", "P2 tet", "tet", 2, {0.4, 0.2, 0.14, 0.1, 0.08, 0.064, 0.052}},
      {"hex2", "Q2 hex", "hex", 2, {1.0 / 4, 1.0 / 8, 1.0 / 12, 1.0 / 16, 1.0 / 20, 1.0 / 24, 1.0 / 28}},
  };
  for (const Series& s : series) {
    if (!only.empty() && only != s.name) continue;
    for (double size : s.sizes) {
      obm::resetPeakMemory();
      const obm::Stopwatch clock;
      const double t0 = clock.seconds();
      obm::scene::Scene sc = obm::scene::Scene::parse(scene(s.element, s.order, size), "benchmark.toml");
      obm::fe::ElasticProblem problem(sc, ".");
      const double t1 = clock.seconds();
      problem.assemble();
      const double t2 = clock.seconds();
      problem.factorize();
      const double t3 = clock.seconds();
      Eigen::VectorXd u = problem.solve(problem.sceneControls());
      const double t4 = clock.seconds();
      long peak = long(obm::peakMemoryBytes() / 1024);
      std::ostringstream row;
      row.precision(3);
      row << "| " << s.label << " | "
          << problem.mesh().nodeCount() << " | " << problem.mesh().elementCount() << " | "
          << problem.freeDofCount() << " | " << std::fixed
          << (t1 - t0) << " | " << (t2 - t1) << " | " << (t3 - t2) << " | " << (t4 - t3) << " | "
          << peak / 1024 << " |\n";
      std::cout << row.str() << std::flush;
      table << row.str();
      if (t4 - t0 > max_seconds) break;
    }
  }
  if (!output.empty()) {
    std::ofstream out(output);
    out << "# FE solver benchmark\n\n"
        << "Measured by `fe_benchmark --output docs/fe_benchmark.md` (Release build). Unit cube,\n"
        << "clamped at x = 0, traction at x = 1; gmsh meshing (tetrahedra: unstructured with the\n"
        << "target size; hexahedra: structured; order 2 by gmsh's setOrder), Eigen triplet assembly\n"
        << "of K_FF (lower triangle),\n"
        << "CHOLMOD supernodal Cholesky, one forward/back solve. Peak RSS is VmHWM, reset before\n"
        << "each case, so it is the peak of that case (including the gmsh model).\n\n"
        << "Machine: " << firstLine("/proc/cpuinfo", "model name") << ", "
        << std::thread::hardware_concurrency() << " cores visible, MemTotal"
        << firstLine("/proc/meminfo", "MemTotal") << "; shared with other jobs while measured.\n\n"
        << table.str();
  }
  return 0;
}
