#include "growth_settings.hpp"

#include <cmath>
#include <memory>
#include <sstream>

#include "obm/pd/bond_failure.hpp"
#include "obm/pd/solver_path.hpp"

namespace obm::pd {
namespace {

// A positive, finite number (TOML has inf and nan; positiveNumber refuses nan).
double positiveFinite(scene::Table& t, std::string_view key) {
  const double value = t.positiveNumber(key);
  if (!std::isfinite(value)) t.fail(key, "must be finite");
  return value;
}

Vec3 vec3(scene::Table& t, std::string_view key, const std::vector<double>& fallback) {
  const auto v = t.numbers(key, fallback, 3);
  return Vec3(v[0], v[1], v[2]);
}

// The threshold, given (critical_stretch) or from G_c (fracture_energy):
// exactly one of them.
void readThreshold(scene::Table& t, const Settings& s, FailureSettings& f) {
  const bool stretch = t.has("critical_stretch"), energy = t.has("fracture_energy");
  if (stretch == energy)
    t.fail(stretch ? "fracture_energy" : "critical_stretch",
           stretch ? "give either critical_stretch or fracture_energy (G_c), not both"
                   : "bond failure needs critical_stretch = s_c or fracture_energy = G_c");
  if (stretch) {
    t.declare("fracture_energy", "number > 0 (G_c, instead of critical_stretch)");
    f.critical_stretch = positiveFinite(t, "critical_stretch");
    return;
  }
  t.declare("critical_stretch", "number > 0 (instead of fracture_energy)");
  f.fracture_energy = positiveFinite(t, "fracture_energy");
  f.critical_stretch = calibratedCriticalStretch(f.fracture_energy, s, t.location("fracture_energy"));
}

FailureSettings readFailure(scene::Table& t, const Settings& s) {
  FailureSettings f;
  readThreshold(t, s, f);
  f.tie_tolerance = t.nonNegativeNumber("tie_tolerance", 1e-6);
  if (f.tie_tolerance >= 0.01)
    t.fail("tie_tolerance", "is a relative band for round-off (default 1e-6); at 0.01 or more it would break "
                            "bonds that are clearly below the threshold");
  f.max_resolves = t.positiveInteger("max_resolves", 100);
  if (t.has("crack_tip")) {
    const auto tip = t.numbers("crack_tip", 3);
    f.crack_tip = Vec3(tip[0], tip[1], tip[2]);
  } else {
    t.declare("crack_tip", "3 numbers (without it no crack length)");
  }
  const Vec3 direction = vec3(t, "crack_direction", {1, 0, 0});
  if (!(direction.norm() > 0)) t.fail("crack_direction", "must be a non-zero vector");
  f.crack_direction = direction.normalized();
  f.crack_damage = t.positiveNumber("crack_damage", 0.3);
  if (f.crack_damage > 1) t.fail("crack_damage", "is a fraction of a point's bonds: at most 1");
  return f;
}

// steps (λ_k = max_factor · k / steps) or an explicit list of factors.
LoadPath readLoadPath(scene::Table& t, const Settings& s) {
  LoadPath path;
  const bool steps = t.has("steps"), factors = t.has("factors");
  if (steps == factors)
    t.fail(steps ? "factors" : "steps",
           steps ? "give either steps (with max_factor) or factors, not both"
                 : "a load path needs steps = N (factors max_factor·k/N) or factors = [...]");
  if (factors) {
    t.declare("steps", "integer > 0 (instead of factors)");
    t.declare("max_factor", "number (with steps; default 1)");
    if (t.has("max_factor")) t.fail("max_factor", "goes with steps, not with factors");
    path.factors = t.numbers("factors");  // non-empty, finite
  } else {
    t.declare("factors", "array of numbers (instead of steps)");
    const long long n = t.integer("steps");
    if (n <= 0) t.fail("steps", "must be a positive integer (the number of load steps), found " + std::to_string(n));
    const double last = t.number("max_factor", 1.0);
    if (!std::isfinite(last) || last == 0) t.fail("max_factor", "must be finite and not zero");
    path.factors.clear();
    for (long long k = 1; k <= n; ++k) path.factors.push_back(last * double(k) / double(n));
  }
  path.loaded_where = t.text("loaded_where", "");
  if (!path.loaded_where.empty()) t.checkExpressions("loaded_where", s.constants);
  return path;
}

}  // namespace

void readGrowthTables(scene::Table& pd, Settings& s, RunMode mode) {
  std::optional<scene::Table> failure = pd.subtable("failure");
  std::optional<scene::Table> load_path = pd.subtable("load_path");
  if (!failure) {
    if (load_path)
      pd.fail("load_path", "a load path needs [pd.failure]: without bond failure the problem is linear and every "
                           "step a multiple of the first");
    return;
  }
  if (mode == RunMode::kCoupled)
    pd.fail("failure", "bond failure runs in pd_solver standalone only (a scene of mode \"nonlocal\"); coupled "
                       "crack growth is not built");
  if (s.surface_correction != SurfaceCorrection::kNone)
    pd.fail("failure", "bond failure is not built for surface_correction = \"position_aware\": its influence "
                       "functions are solved for each point's intact family, and after a bond breaks they would have "
                       "to be solved again, which changes every other bond's energy at that point and the G_c "
                       "relation with it");
  if (s.solver)
    if (const std::string why = s.solver->bondFailureRefusal(); !why.empty()) {
      std::ostringstream msg;
      msg << '"' << s.solver->name() << "\" cannot carry [pd.failure]: " << why;
      pd.fail("solver", msg.str());
    }
  auto growth = std::make_shared<GrowthSettings>();
  growth->failure = readFailure(*failure, s);
  failure->finish();
  if (load_path) {
    growth->load_path = readLoadPath(*load_path, s);
    load_path->finish();
  }
  s.growth = std::move(growth);
}

}  // namespace obm::pd
