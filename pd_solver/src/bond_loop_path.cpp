#include "bond_loop_path.hpp"

#include "floating_piece.hpp"
#include "obm/pd/lattice.hpp"

namespace obm::pd {

void BondLoopPath::build() {
  const PointCloud& p = context().points;
  const Settings& s = context().settings;
  // On a lattice the stencil is known: no kd-tree.
  family_ = p.lattice.empty() ? buildFamilies(p, s)
                              : buildLatticeFamilies(p, s, buildStencil(s), LatticeSites(p), /*compact=*/false).family;
  checkLoadCarrying(p, family_);
  operator_ = std::make_unique<LpsOperator>(p, family_, s.material);
}

void BondLoopPath::removeBonds(const BondList& broken) {
  // The operator refers to family_: released before the family changes.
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
