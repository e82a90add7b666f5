#include "obm/errors.hpp"

namespace obm {

int exitCodeFor(const std::exception& e) {
  if (dynamic_cast<const ConfigError*>(&e)) return static_cast<int>(ExitCode::kConfig);
  if (dynamic_cast<const ProtocolError*>(&e)) return static_cast<int>(ExitCode::kProtocol);
  if (dynamic_cast<const TimeoutError*>(&e)) return static_cast<int>(ExitCode::kTimeout);
  if (dynamic_cast<const NumericalError*>(&e)) return static_cast<int>(ExitCode::kNumerical);
  if (dynamic_cast<const StoppedByPeer*>(&e)) return static_cast<int>(ExitCode::kStoppedByPeer);
  return static_cast<int>(ExitCode::kOther);
}

}  // namespace obm
