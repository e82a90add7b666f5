// Built only while obm_protocol (which defines the SDK's out-of-line members)
// does not exist yet, so that fe_core and its tests link on their own.
#include "obm/errors.hpp"
#include "obm/participant.hpp"

namespace obm::sdk {

std::vector<double> Participant::adjoint(const std::vector<double>& /*seed*/) {
  throw ProtocolError("this participant does not implement adjoint()");
}

}  // namespace obm::sdk
