#include "obm/pd/solver_path.hpp"

#include <algorithm>
#include <cmath>

#include "builtin_solver_paths.hpp"
#include "obm/errors.hpp"

namespace obm::pd {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Explicit, not self-registering: pd_core is a static library, and the
// linker would drop a path's object file that nothing refers to.
std::vector<SolverPathEntry> builtinPaths() {
  return {directSolverPath(), matrixFreeSolverPath(), latticeFftSolverPath(), petscMatrixFreeSolverPath(),
          mumpsSolverPath()};
}

std::vector<SolverPathEntry>& registry() {
  static std::vector<SolverPathEntry> paths = builtinPaths();
  return paths;
}

bool reads(const SolverPathEntry& path, const std::string& key) {
  return std::any_of(path.keys.begin(), path.keys.end(), [&](const PathKey& k) { return k.key == key; });
}

// `"a"`, `"a" or "b"`, `"a", "b" or "c"`: the paths that read `key`.
std::string readersOf(const std::string& key) {
  std::vector<std::string> names;
  for (const SolverPathEntry& path : registry())
    if (reads(path, key)) names.push_back("\"" + path.name + "\"");
  std::string text;
  for (size_t n = 0; n < names.size(); ++n)
    text += (n == 0 ? "" : n + 1 == names.size() ? " or " : ", ") + names[n];
  return text;
}

// A key of another path would be silently ignored by this one.
void refuseOtherPathsKeys(scene::Table& pd, const SolverPathEntry& chosen) {
  for (const SolverPathEntry& other : registry())
    for (const PathKey& k : other.keys) {
      if (pd.has(k.key) && !reads(chosen, k.key))
        pd.fail(k.key, "applies to solver = " + readersOf(k.key) + " only" + (k.why.empty() ? "" : " (" + k.why + ")"));
      if (!reads(chosen, k.key)) pd.declare(k.key, "(with solver = " + readersOf(k.key) + ")");
    }
}

}  // namespace

void SolverPath::removeBonds(const BondList&) {
  throw Error("SolverPath::removeBonds: this path cannot remove broken bonds (its options refuse [pd.failure])");
}

Eigen::MatrixXd SolverPath::solveBlock(const Eigen::MatrixXd&) {
  throw Error("SolverPath::solveBlock: this path solves one right-hand side at a time (solvesBlocks() is false)");
}

const std::vector<SolverPathEntry>& solverPaths() { return registry(); }

void registerSolverPath(SolverPathEntry entry) {
  for (const SolverPathEntry& path : registry())
    if (path.name == entry.name) throw Error("registerSolverPath: a solver path \"" + entry.name + "\" exists already");
  registry().push_back(std::move(entry));
}

const SolverPathEntry& solverPath(const std::string& name) {
  for (const SolverPathEntry& path : registry())
    if (path.name == name) return path;
  throw Error("solverPath: no solver path \"" + name + "\"");
}

std::shared_ptr<const SolverOptions> readSolver(scene::Table& pd) {
  std::vector<std::string> names{"auto"};
  for (const SolverPathEntry& path : registry()) names.push_back(path.name);
  const std::string name = pd.choice("solver", names, "auto");
  if (name == "auto") return nullptr;
  const SolverPathEntry& chosen = solverPath(name);
  refuseOtherPathsKeys(pd, chosen);
  return chosen.read(pd);
}

double bondsPerPoint(const Settings& settings) {
  const double reach =
      settings.horizon / settings.spacing + (settings.quadrature == QuadratureKind::kPartial ? 0.5 : 0.0);
  return 4.0 / 3.0 * kPi * reach * reach * reach;
}

double bondFamilyBytes(double points, const Settings& settings) {
  // Families: neighbour index + weight per directed bond, plus the D rows of
  // the dilatation (3 coefficients + index per bond).
  // The position-aware weights add φ's row (3 coefficients) and the two
  // weights, held by the path and by the operator.
  const double corrected = settings.surface_correction == SurfaceCorrection::kNone ? 0 : 3 * 8 + 2 * 2 * 8;
  return points * bondsPerPoint(settings) * (4 + 8 + 3 * 8 + 8 + corrected);
}

double assembledFactorBytes(size_t free_count, const Settings& settings) {
  // Rows of K hold ≈ (4/3)π(2δ/h)³ blocks (docs/design.md §2); 9 values +
  // indices per block, twice for the assembly temporaries, and a Cholesky
  // factor assumed three times the matrix.
  const double reach =
      settings.horizon / settings.spacing + (settings.quadrature == QuadratureKind::kPartial ? 0.5 : 0.0);
  const double blocks = 4.0 / 3.0 * kPi * std::pow(2 * reach, 3);
  const double matrix = double(free_count) * 3.0 * blocks * 3.0 * 12.0;
  return matrix * (2 + 3);
}

}  // namespace obm::pd
