#include "obm/support/blas_threads.hpp"

#include <dlfcn.h>

#include <cstdlib>

namespace obm::support {

std::string useOneBlasThreadWhenServing() {
  if (const char* given = std::getenv("OPENBLAS_NUM_THREADS"); given && *given)
    return std::string("BLAS threads as OPENBLAS_NUM_THREADS = ") + given + " says";
  using SetThreads = void (*)(int);
  const auto set_threads = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (!set_threads) return "the BLAS has no thread control (one thread)";
  set_threads(1);
  return "OpenBLAS kept to one thread (the other participant computes at the same time)";
}

}  // namespace obm::support
