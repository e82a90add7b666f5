#pragma once
// The PD model's surface effect, as measured (docs/surface_effects.md,
// scripts/studies/study_surface.py): near a free face a PD body is stiffer than the
// local model it is calibrated to, and a thin body is stiffer as a whole.
// Under the exact uniaxial field an intact PD plate of thickness t carries
// (1 + c δ / t) times the stress of a thick one, with c set by the influence
// function, the quadrature and δ/h; a coupled run does not see it (OBM
// matches displacements), so set-up names it.
#include <string>

#include "obm/pd/discretization.hpp"

namespace obm::pd {

struct SurfaceEffect {
  double thickness = 0;       // the body's thinnest chord along a lattice axis (mesh points: its bounding box's)
  int axis = 0;               // along which (0 x, 1 y, 2 z)
  Vec3 where = Vec3::Zero();  // a point of that chord (mesh points: the bounding box's centre)
  double relative_excess = 0;  // c δ / t: how much more stress than a thick body carries
  double coefficient = 0;      // c
  bool measured = true;        // c measured for this influence function (else the smooth one's)
};

// The body's thinnest part and the surface effect there; thickness 0 when
// the points do not say (fewer than two points).
SurfaceEffect surfaceEffect(const PointCloud& points, const Settings& settings);

// The warning set-up gives when that excess is above 5 %, empty otherwise.
std::string surfaceEffectWarning(const PointCloud& points, const Settings& settings);

}  // namespace obm::pd
