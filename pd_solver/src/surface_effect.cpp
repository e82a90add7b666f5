#include "obm/pd/surface_effect.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

namespace obm::pd {
namespace {

// c of σ(t) = σ_bulk (1 + c δ / t), from scripts/studies/study_surface.py: the mean
// of (σ(t)/σ_bulk − 1) t/δ over plates 2δ to 8δ thick (their spread: 0.01),
// at δ/h = 2.015 and 3.015, docs/surface_effects.md.
struct Coefficients {
  InfluenceKind influence;
  double full[2], partial[2];  // at δ/h = 2.015, 3.015
};
constexpr Coefficients kMeasured[] = {
    {InfluenceKind::kSmooth, {0.267, 0.206}, {0.261, 0.206}},
    {InfluenceKind::kConstant, {0.352, 0.253}, {0.301, 0.246}},
    {InfluenceKind::kInverseDistance, {0.338, 0.250}, {0.301, 0.241}},
};
constexpr double kMeasuredRatios[2] = {2.015, 3.015};
constexpr double kWarnAbove = 0.05;

const char* axisName(int axis) { return axis == 0 ? "x" : axis == 1 ? "y" : "z"; }

}  // namespace

SurfaceEffect surfaceEffect(const PointCloud& points, const Settings& settings) {
  SurfaceEffect effect;
  if (points.size() < 2 || !(settings.horizon > 0)) return effect;
  Vec3 low = Vec3::Constant(std::numeric_limits<double>::max()), high = -low;
  for (const Vec3& x : points.x) low = low.cwiseMin(x), high = high.cwiseMax(x);
  // A lattice's points are cell centres: the body reaches half a cell beyond them.
  const Vec3 extent = (high - low).array() + settings.spacing;
  extent.minCoeff(&effect.axis);
  effect.thickness = extent(effect.axis);

  const Coefficients* row = nullptr;
  for (const Coefficients& c : kMeasured)
    if (c.influence == settings.influence) row = &c;
  effect.measured = row != nullptr;
  if (!row) row = &kMeasured[0];
  const double* by_ratio = settings.quadrature == QuadratureKind::kFull ? row->full : row->partial;
  // Linear in δ/h between the two measured ratios, their values beyond.
  const double ratio = settings.spacing > 0 ? settings.horizon / settings.spacing : kMeasuredRatios[1];
  const double s = std::clamp((ratio - kMeasuredRatios[0]) / (kMeasuredRatios[1] - kMeasuredRatios[0]), 0.0, 1.0);
  effect.coefficient = (1 - s) * by_ratio[0] + s * by_ratio[1];
  effect.relative_excess = effect.coefficient * settings.horizon / effect.thickness;
  return effect;
}

std::string surfaceEffectWarning(const PointCloud& points, const Settings& settings) {
  const SurfaceEffect effect = surfaceEffect(points, settings);
  if (!(effect.thickness > 0) || effect.relative_excess <= kWarnAbove) return "";
  std::ostringstream text;
  text << std::setprecision(3) << "the PD body is " << effect.thickness << " thick along " << axisName(effect.axis)
       << " (" << effect.thickness / settings.horizon << " δ): a PD plate that thin carries about " << std::fixed
       << std::setprecision(1) << 100 * effect.relative_excess
       << " % more stress than a thick one under the same uniaxial field (the surface effect, measured "
       << (effect.measured ? "for this influence function" : "for influence = \"smooth\"")
       << "; docs/surface_effects.md), where FE carries what a thick body does: near its free faces the two "
          "models disagree by that much, whatever the coupling's J says; below 5 % it takes "
       << std::setprecision(1) << effect.coefficient / kWarnAbove << " δ";
  return text.str();
}

}  // namespace obm::pd
