// solver = "auto" (the default): a serial path picked from the scene's shape
// by the rule the PD benchmark measured (docs/pd_benchmark.md, "solver = auto").
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "obm/numbers.hpp"
#include "obm/pd/solver_path.hpp"

namespace obm::pd {
namespace {

// The keys of any path that the scene gives: each keeps "auto" to the paths
// that read it.
std::vector<std::string> givenPathKeys(const scene::Table& pd) {
  std::vector<std::string> given;
  for (const SolverPathEntry& path : solverPaths())
    for (const PathKey& k : path.keys)
      if (pd.has(k.key) && std::find(given.begin(), given.end(), k.key) == given.end()) given.push_back(k.key);
  return given;
}

bool readsAll(const SolverPathEntry& path, const std::vector<std::string>& keys) {
  return std::all_of(keys.begin(), keys.end(), [&](const std::string& key) {
    return std::any_of(path.keys.begin(), path.keys.end(), [&](const PathKey& k) { return k.key == key; });
  });
}

// Why a path cannot take the scene (its memory estimate, its lattice limit),
// empty if it can. The free points are not known yet: all points count.
std::string refusal(const SolverOptions& path, const Settings& settings, const SceneShape& shape) {
  if (path.needsLattice() && !shape.lattice) return "it needs a lattice, not pd.mesh";
  if (shape.lattice)
    if (std::string why = path.latticeRefusal(settings, shape.lattice_dims); !why.empty()) return why;
  const double bytes = path.memoryBytes(settings, {shape.points, size_t(shape.points), shape.lattice_dims});
  if (bytes <= settings.memory_limit_gib * kBytesPerGiB) return "";
  std::ostringstream msg;
  msg.precision(3);
  msg << "about " << bytes / kBytesPerGiB << " GiB, above memory_limit_gib = " << settings.memory_limit_gib;
  return msg.str();
}

// A candidate's options to weigh it by. Read from [pd] only when the scene
// gives keys (then every candidate reads them): reading records the path's
// defaults in the resolved scene, which must hold the chosen path's only.
std::shared_ptr<const SolverOptions> optionsToWeigh(const SolverPathEntry& entry, scene::Table& pd,
                                                    const std::vector<std::string>& given_keys) {
  if (!given_keys.empty()) return entry.read(pd);
  const toml::table none;
  scene::Table defaults("", pd.path(), &none, nullptr);
  return entry.read(defaults);
}

std::string describe(const Settings& settings, const SceneShape& shape, double bonds) {
  std::ostringstream what;
  what.precision(3);
  what << (shape.coupled ? "coupled, " : "standalone, ") << std::llround(shape.points)
       << (shape.lattice ? " lattice points" : " mesh points") << " with delta/h = " << settings.horizon / settings.spacing
       << " (about " << bonds << " directed bonds)";
  return what.str();
}

// One step of the rule: a path, and the log's words for why it is taken.
struct Rule {
  std::string path, why;
};

// The rule's paths in order of preference for this scene.
std::vector<Rule> autoRules(scene::Table& pd, const Settings& settings, const SceneShape& shape,
                            const std::vector<std::string>& keys) {
  const SolverPathEntry& direct = solverPath("direct");
  const bool direct_allowed = readsAll(direct, keys);
  // The factor's estimate with every point free, the measure of its cost.
  const double factor_gib =
      direct_allowed ? optionsToWeigh(direct, pd, keys)
                               ->memoryBytes(settings, {shape.points, size_t(shape.points), shape.lattice_dims}) /
                           kBytesPerGiB
                     : 0;
  std::ostringstream factor;
  factor.precision(3);
  factor << ", the direct path's estimate " << factor_gib << " GiB " << (factor_gib <= kAutoDirectFactorGiB ? "at most" : "above")
         << " the limit of auto (" << kAutoDirectFactorGiB << " GiB)";
  const bool factor_pays = shape.coupled && direct_allowed && factor_gib <= kAutoDirectFactorGiB;
  const std::string cg_why = !shape.coupled    ? ": one solve, where CG costs less than a factorization"
                             : !direct_allowed ? ": pd." + keys.front() + " is not a key of the direct path"
                             : !factor_pays    ? factor.str() + ": factorizing costs more than the warm-started CG "
                                                                "solves it saves"
                                               : "";
  std::vector<Rule> rules;
  // A coupled run asks for tens to hundreds of forward and adjoint solves:
  // while the factor is small, paid once, it makes every one of them two
  // triangular solves.
  if (factor_pays) rules.push_back({"direct", factor.str() + ": factorized once, each of the run's solves is two triangular solves"});
  // The FFT's one kernel cannot carry point-by-point influence functions.
  const bool fft_allowed = settings.surface_correction == SurfaceCorrection::kNone;
  if (shape.lattice && fft_allowed) rules.push_back({"lattice_fft", cg_why + "; CG on the lattice FFT operator"});
  rules.push_back({"matrix_free", cg_why + "; CG with the bond loop" +
                                      (shape.lattice && !fft_allowed
                                           ? " (lattice_fft cannot carry pd.surface_correction)"
                                           : "")});
  // A key of one path (condition_estimate, preconditioner) asks for that
  // path where the rule would not take it.
  for (const char* path : {"direct", "lattice_fft"})
    if (!keys.empty() && (fft_allowed || std::string(path) != "lattice_fft") && std::none_of(rules.begin(), rules.end(), [&](const Rule& r) { return r.path == path; }))
      rules.push_back({path, "; the path that reads pd." + keys.front()});
  return rules;
}

}  // namespace

SolverChoice chooseSolver(scene::Table& pd, const Settings& settings, const SceneShape& shape) {
  const std::vector<std::string> keys = givenPathKeys(pd);
  const std::string what = describe(settings, shape, shape.points * bondsPerPoint(settings));
  std::string passed_over;  // the paths the rule preferred but the scene's limits refuse
  std::optional<Rule> last_allowed;
  for (const Rule& rule : autoRules(pd, settings, shape, keys)) {
    const SolverPathEntry& entry = solverPath(rule.path);
    if (!readsAll(entry, keys)) continue;
    if (shape.bond_failure)
      if (const std::string why = optionsToWeigh(entry, pd, keys)->bondFailureRefusal(); !why.empty()) {
        passed_over += "; not " + rule.path + ": it cannot carry [pd.failure]";
        continue;
      }
    last_allowed = rule;
    if (const std::string no = refusal(*optionsToWeigh(entry, pd, keys), settings, shape); !no.empty()) {
      passed_over += "; not " + rule.path + ": " + no;
      continue;
    }
    return {entry.read(pd), what + rule.why + passed_over};
  }
  if (!last_allowed)
    pd.fail(keys.front(), "no serial path reads all of the given path keys; name the path with pd.solver");
  // Every allowed path over a limit: the last one reports its own refusal.
  return {solverPath(last_allowed->path).read(pd), what + last_allowed->why + passed_over};
}

}  // namespace obm::pd
