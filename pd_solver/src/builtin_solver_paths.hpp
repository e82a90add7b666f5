#pragma once
// The solver paths built into pd_core, one file each (private to pd_core).
// A new path: its file, its entry function here, and its line in
// solver_path.cpp's builtinPaths().
#include "obm/pd/solver_path.hpp"

namespace obm::pd {

SolverPathEntry directSolverPath();           // path_direct.cpp
SolverPathEntry matrixFreeSolverPath();       // path_matrix_free.cpp
SolverPathEntry latticeFftSolverPath();       // path_lattice_fft.cpp
SolverPathEntry petscMatrixFreeSolverPath();  // path_distributed.cpp
SolverPathEntry mumpsSolverPath();            // path_distributed.cpp

}  // namespace obm::pd
