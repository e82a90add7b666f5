#include "obm/pd/control_width.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <vector>

#include "obm/errors.hpp"
#include "point_tree.hpp"

namespace obm::pd {

ControlWidth measureControlWidth(const PointCloud& points, double horizon) {
  std::vector<Vec3> other_x, control_x;  // other: free and Dirichlet points
  std::vector<char> other_free;
  bool any_free = false;
  for (size_t i = 0; i < points.size(); ++i) {
    if (points.region[i] == Region::kControl) {
      control_x.push_back(points.x[i]);
    } else {
      other_x.push_back(points.x[i]);
      other_free.push_back(points.region[i] == Region::kFree);
      any_free = any_free || points.region[i] == Region::kFree;
    }
  }
  ControlWidth result;
  if (!any_free || control_x.empty()) return result;

  // A control point's depth: its distance to ω, when ω is what lies nearest
  // to it. Where η_c runs on beside η_D (the linear patch's η_c covers the
  // Dirichlet layer's faces too), its points lie behind η_D, not behind ω:
  // their distance to ω is no width of the layer ω reads through.
  PointsAdaptor other_adaptor{other_x};
  PointTree other_tree(3, other_adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  other_tree.buildIndex();
  std::vector<double> depth(control_x.size(), -1);
  for (size_t c = 0; c < control_x.size(); ++c) {
    size_t nearest = 0;
    double d2 = 0;
    other_tree.knnSearch(control_x[c].data(), 1, &nearest, &d2);
    if (other_free[nearest]) depth[c] = std::sqrt(d2);
  }

  // Parts: control points joined when within δ of each other (union-find).
  std::vector<size_t> parent(control_x.size());
  std::iota(parent.begin(), parent.end(), size_t(0));
  auto find = [&](size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  PointsAdaptor control_adaptor{control_x};
  PointTree control_tree(3, control_adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  control_tree.buildIndex();
  std::vector<std::pair<size_t, double>> matches;
  const double radius2 = horizon * horizon * (1 + 1e-12);
  for (size_t c = 0; c < control_x.size(); ++c) {
    matches.clear();
    control_tree.radiusSearch(control_x[c].data(), radius2, matches, nanoflann::SearchParams(32, 0, false));
    for (const auto& [other, d2] : matches) parent[find(other)] = find(c);
  }
  // A part is as wide as its deepest point lies from ω (k layers: k h), and
  // η_c as its narrowest part (the bar's two ends are two parts).
  std::vector<double> deepest(control_x.size(), -1);  // per part; -1: not measured
  std::vector<size_t> deepest_at(control_x.size(), 0);
  for (size_t c = 0; c < control_x.size(); ++c) {
    const size_t root = find(c);
    if (depth[c] > deepest[root]) deepest[root] = depth[c], deepest_at[root] = c;
  }
  result.width = -1;
  for (size_t c = 0; c < control_x.size(); ++c) {
    if (deepest[c] < 0) continue;
    ++result.parts;
    if (result.width < 0 || deepest[c] < result.width) {
      result.width = deepest[c];
      result.where = control_x[deepest_at[c]];
    }
  }
  return result;
}

std::string checkControlWidth(const PointCloud& points, const Settings& settings) {
  const ControlWidth measured = measureControlWidth(points, settings.horizon);
  if (measured.parts == 0) return "";
  const double delta = settings.horizon;
  // Round-off in lattice coordinates must not decide: k layers measure k h.
  const double slack = 1e-9 * delta;
  if (measured.width + slack >= 2 * delta) return "";
  std::ostringstream text;
  text << "pd.regions: the control region η_c is " << measured.width << " wide, " << measured.width / delta
       << " δ (δ = " << delta << "): the deepest point of its narrowest part"
       << (measured.parts > 1 ? " (of " + std::to_string(measured.parts) + ")" : std::string()) << ", at ("
       << measured.where.x() << ", " << measured.where.y() << ", " << measured.where.z() << "), lies "
       << measured.width << " from the nearest free point";
  std::ostringstream widen;
  widen << "; widen it to 2δ = " << 2 * delta;
  if (measured.width + slack < delta)
    throw ConfigError(text.str() + "; narrower than δ, the families of the free points next to it reach "
                                   "past it, out of the body" + widen.str());
  return text.str() + "; narrower than 2δ, the free points next to it read displacements (through their "
                      "neighbours' dilatations) from beyond it, where the body ends" + widen.str() +
         " for LPS's full reach";
}

}  // namespace obm::pd
