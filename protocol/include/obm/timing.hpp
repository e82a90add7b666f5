#pragma once
// Wall time and memory, measured the same way in every program.
#include <chrono>

namespace obm {

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

// Peak resident memory of this process in bytes (Linux VmHWM), 0 when unknown.
double peakMemoryBytes();
// Starts a new peak (Linux clear_refs "5"); false when the kernel refuses.
bool resetPeakMemory();

}  // namespace obm
