#pragma once
// The reflected (cosine/sine transform) preconditioner's data (private to pd_core).
#include <fftw3.h>

#include "obm/pd/lattice_operator.hpp"

namespace obm::pd {

struct LatticeLpsOperator::Reflected {
  std::array<long long, 3> n{};
  double* grid = nullptr;
  fftw_plan forward = nullptr, backward = nullptr;
  std::array<std::vector<double>, 3> inverse_symbol;  // per component and mode, normalization included
  std::array<std::array<bool, 2>, 3> constrained{};   // per axis, low and high face
  ~Reflected() {
    if (forward) fftw_destroy_plan(forward);
    if (backward) fftw_destroy_plan(backward);
    fftw_free(grid);
  }
};

}  // namespace obm::pd
