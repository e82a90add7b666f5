#include "obm/pd/surface_effect.hpp"

#include <algorithm>
#include <array>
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

// The thinnest part of a lattice body: the shortest run of occupied cells
// along a lattice axis, over every line of cells (an L-shaped body's arm, a
// ligament beside a hole, where the bounding box sees only the whole).
// A cell's run is the body's chord through it along that axis.
void thinnestLatticeChord(const PointCloud& points, double spacing, SurfaceEffect& effect) {
  const LatticeGrid& grid = points.lattice;
  long long shortest = std::numeric_limits<long long>::max();
  for (int axis = 0; axis < 3; ++axis) {
    // Cell index with `axis` varying fastest: neighbours along it are consecutive keys.
    const int a = axis, b = (axis + 1) % 3, c = (axis + 2) % 3;
    std::vector<long long> keys(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      const auto cell = grid.cell(grid.site[i]);
      keys[i] = cell[size_t(a)] + grid.dims[size_t(a)] * (cell[size_t(b)] + grid.dims[size_t(b)] * cell[size_t(c)]);
    }
    std::sort(keys.begin(), keys.end());
    size_t start = 0;
    for (size_t k = 1; k <= keys.size(); ++k) {
      // A run ends at a gap, or where the line of cells ends (the next key starts another line).
      const bool continues = k < keys.size() && keys[k] == keys[k - 1] + 1 && keys[k] % grid.dims[size_t(a)] != 0;
      if (continues) continue;
      const long long run = (long long)(k - start);
      if (run < shortest) {
        shortest = run;
        effect.axis = axis;
        const long long middle = keys[start + (k - start) / 2];
        const long long along = middle % grid.dims[size_t(a)], rest = middle / grid.dims[size_t(a)];
        std::array<long long, 3> cell{};
        cell[size_t(a)] = along;
        cell[size_t(b)] = rest % grid.dims[size_t(b)];
        cell[size_t(c)] = rest / grid.dims[size_t(b)];
        effect.where = grid.origin + spacing * Vec3(double(cell[0]) + 0.5, double(cell[1]) + 0.5, double(cell[2]) + 0.5);
      }
      start = k;
    }
  }
  effect.thickness = double(shortest) * spacing;
}

}  // namespace

SurfaceEffect surfaceEffect(const PointCloud& points, const Settings& settings) {
  SurfaceEffect effect;
  if (points.size() < 2 || !(settings.horizon > 0)) return effect;
  if (!points.lattice.empty()) {
    thinnestLatticeChord(points, settings.spacing, effect);
  } else {
    // Element centroids have no lines of cells: the bounding box, which a
    // curved or L-shaped mesh body's thinnest part can be thinner than.
    Vec3 low = Vec3::Constant(std::numeric_limits<double>::max()), high = -low;
    for (const Vec3& x : points.x) low = low.cwiseMin(x), high = high.cwiseMax(x);
    const Vec3 extent = (high - low).array() + settings.spacing;
    extent.minCoeff(&effect.axis);
    effect.thickness = extent(effect.axis);
    effect.where = (low + high) / 2;
  }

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
  // The position-aware correction removes the effect: its plates carry the
  // thick body's stress to 0.8 % at every thickness from 1δ on (docs/surface_effects.md).
  if (settings.surface_correction != SurfaceCorrection::kNone) return "";
  const SurfaceEffect effect = surfaceEffect(points, settings);
  if (!(effect.thickness > 0) || effect.relative_excess <= kWarnAbove) return "";
  std::ostringstream text;
  text << std::setprecision(3) << "the PD body is " << effect.thickness << " thick along " << axisName(effect.axis)
       << " (" << effect.thickness / settings.horizon << " δ";
  if (!points.lattice.empty())
    text << ", through (" << effect.where.x() << ", " << effect.where.y() << ", " << effect.where.z() << ")";
  text << "): a PD plate that thin carries about " << std::fixed
       << std::setprecision(1) << 100 * effect.relative_excess
       << " % more stress than a thick one under the same uniaxial field (the surface effect, measured "
       << (effect.measured ? "for this influence function" : "for influence = \"smooth\"")
       << "; docs/surface_effects.md), where FE carries what a thick body does: near its free faces the two "
          "models disagree by that much, whatever the coupling's J says; below 5 % it takes "
       << std::setprecision(1) << effect.coefficient / kWarnAbove
       << " δ; pd.surface_correction = \"position_aware\" removes the effect (docs/surface_effects.md)";
  return text.str();
}

}  // namespace obm::pd
