#pragma once
// The reader of [pd.failure] and [pd.load_path] (crack growth, docs/design.md
// §2.13), apart from the rest of [pd] (private to pd_core).
#include "obm/pd/discretization.hpp"
#include "obm/scene.hpp"

namespace obm::pd {

// Sets s.growth when the scene has [pd.failure]; a [pd.load_path] without
// it is refused, as is failure in a coupled run or with a named path that
// cannot remove broken bonds. Called after the solver is read (s.solver null
// for "auto") and before "auto" chooses.
void readGrowthTables(scene::Table& pd, Settings& s, RunMode mode);

}  // namespace obm::pd
