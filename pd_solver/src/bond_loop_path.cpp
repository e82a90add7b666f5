#include "bond_loop_path.hpp"

#include "floating_piece.hpp"
#include "obm/pd/lattice.hpp"
#include "obm/pd/position_aware.hpp"

#include <sstream>

namespace obm::pd {

void BondLoopPath::build() {
  const PointCloud& p = context().points;
  const Settings& s = context().settings;
  // On a lattice the stencil is known: no kd-tree.
  family_ = p.lattice.empty() ? buildFamilies(p, s)
                              : buildLatticeFamilies(p, s, buildStencil(s), LatticeSites(p), /*compact=*/false).family;
  checkLoadCarrying(p, family_);
  if (s.surface_correction == SurfaceCorrection::kPositionAware) {
    PositionAwareSummary summary;
    const LpsBondWeights weights = positionAwareWeights(p, family_, s.horizon, &summary);
    operator_ = std::make_unique<LpsOperator>(p, family_, s.material, &weights);
    std::ostringstream line;
    line << "position-aware LPS: influence functions corrected by up to " << 100 * summary.largest_dilatation_change
         << " % (dilatation) and " << 100 * summary.largest_deviatoric_change << " % (deviatoric)";
    if (summary.negative_deviatoric_bonds > 0)
      line << "; " << summary.negative_deviatoric_bonds
           << " bonds have a negative deviatoric weight (the energy may not be convex there)";
    log(line.str());
  } else {
    operator_ = std::make_unique<LpsOperator>(p, family_, s.material);
  }
}

void BondLoopPath::removeBonds(const BondList& broken) {
  // Plain LPS: [pd.failure] is refused with pd.surface_correction. The
  // operator refers to family_: released before the family changes.
  operator_.reset();
  family_ = withoutBonds(family_, broken);
  operator_ = std::make_unique<LpsOperator>(context().points, family_, context().settings.material);
}

void BondLoopPath::checkConnected() const {
  checkNoFloatingPiece(context().points, [this](size_t i, auto&& visit) {
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) visit(size_t(family_.neighbours[b]));
  });
}

}  // namespace obm::pd
