#pragma once
// One exception hierarchy for the whole product. Only main() turns these into
// exit codes and a one-line message for the user.
#include <stdexcept>
#include <string>

namespace obm {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A scene file, a mesh file or a command line that cannot be used.
class ConfigError : public Error {
 public:
  using Error::Error;
};

// A message that breaks the protocol contract (version, run id, sizes, values).
class ProtocolError : public Error {
 public:
  using Error::Error;
};

// A peer that did not answer within the stated time.
class TimeoutError : public Error {
 public:
  using Error::Error;
};

// A numerical failure: a matrix that is not positive definite, a NaN, a
// solver that did not converge.
class NumericalError : public Error {
 public:
  using Error::Error;
};

// This process stopped because a peer failed and told it so: not a cause of
// its own. The launcher names the peer, not this process.
class StoppedByPeer : public Error {
 public:
  using Error::Error;
};

// Exit codes shared by all programs.
enum class ExitCode : int {
  kSuccess = 0,
  kConfig = 2,
  kProtocol = 3,
  kTimeout = 4,
  kNumerical = 5,
  kStoppedByPeer = 6,
  kNotConverged = 7,  // the coordinator ran out of budget: outputs written, stopping rule not met
  kOther = 1,
};

int exitCodeFor(const std::exception& e);

}  // namespace obm
