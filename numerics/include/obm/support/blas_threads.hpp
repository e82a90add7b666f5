#pragma once
// The BLAS behind CHOLMOD (Debian's OpenBLAS, when installed) runs its own
// threads, and they wait for work by spinning. In a coupled run both
// participants compute at once on the same cores: measured on the long bar
// (configs/long_bar_q2.toml, h = 1/6, 2 cores), fe_solver's threaded
// triangular solves took 39.5 s of compute where one thread takes 1.6 s,
// and their spinning slowed the PD side from 37.6 s to 53.5 s
// (docs/coupled_solve.md). A participant that serves a coupled run
// therefore keeps the BLAS to one thread, unless OPENBLAS_NUM_THREADS says otherwise.
#include <string>

namespace obm::support {

// One BLAS thread, through openblas_set_num_threads() when the loaded BLAS
// has it (looked up at run time: the reference BLAS has no threads to stop)
// and OPENBLAS_NUM_THREADS is not set. Returns what it did, for the log.
std::string useOneBlasThreadWhenServing();

}  // namespace obm::support
