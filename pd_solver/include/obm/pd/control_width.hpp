#pragma once
// The width of the control region η_c, measured on the points. LPS reads
// displacements up to 2δ away from a free point (its bonds, and the
// dilatations of its neighbours, docs/design.md §2): an η_c narrower than 2δ
// lets the free points next to it see the body's edge behind it, and one
// narrower than δ leaves their own families cut short. The paper's bar uses
// 1.5δ, so below 2δ is a warning; below δ a refusal.
#include <cstddef>
#include <string>

#include "obm/pd/discretization.hpp"

namespace obm::pd {

struct ControlWidth {
  // Of the narrowest part of η_c: the largest distance from one of its points
  // to the nearest free point (k layers of a lattice of spacing h: k h),
  // over the points that lie nearer to ω than to η_D.
  double width = 0;
  Vec3 where = Vec3::Zero();  // a point of that part, for messages
  size_t parts = 0;  // connected parts of η_c (points within δ of each other)
};

// Parts of η_c with no point nearer to ω than to η_D are not measured (they
// border η_D, not ω). parts = 0 when there is no control point or no free point.
ControlWidth measureControlWidth(const PointCloud& points, double horizon);

// Refuses (ConfigError) an η_c narrower than δ; returns the warning for one
// narrower than 2δ, empty when it is at least 2δ wide.
std::string checkControlWidth(const PointCloud& points, const Settings& settings);

}  // namespace obm::pd
