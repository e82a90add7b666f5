#pragma once
// The participant calls: the requests the coordinator sends and both
// participants answer. OBM_PARTICIPANT_CALLS is their one table; the
// messaging every call shares is written once at each end (the participant's
// Server, the coordinator's CoordinatorLink, the follower protocol of MPI
// ranks), and what is particular to a call is its three functions below,
// defined together in calls.cpp.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "obm/coordinator_link.hpp"
#include "obm/participant.hpp"
#include "wire.hpp"

// X(stem, method, result, parameters, arguments): the call whose messages are
// obm_lcm::<stem>_request_t and <stem>_reply_t (its name in messages is the
// message table's, "forward request"), answered by the Participant virtual
// `method` of that signature. Its one parameter is also what the coordinator's
// caller gives for each participant. The follower protocol relays `method` to
// the other ranks from this signature.
#define OBM_PARTICIPANT_CALLS(X)                                                                        \
  X(setup, receiveOverlapCloud, void, (const sdk::OverlapCloud& cloud), (cloud))                        \
  X(forward, forwardBatch, std::vector<sdk::ForwardResult>,                                             \
    (const std::vector<std::vector<double>>& controls), (controls))                                     \
  X(adjoint, adjointBatch, std::vector<std::vector<double>>, (const std::vector<std::vector<double>>& seeds), \
    (seeds))                                                                                            \
  X(evaluate, evaluate, std::vector<double>, (const std::vector<double>& points), (points))              \
  X(finalize, finalize, void, (const std::vector<double>& optimal_controls), (optimal_controls))          \
  X(accuracy, setSolveTolerance, double, (double solve_tolerance), (solve_tolerance))

// A row's parenthesized parameters without their parentheses.
#define OBM_CALL_PARAMETERS(...) __VA_ARGS__

namespace obm::protocol::calls {

// The reply type of a call's request: ReplyTo<obm_lcm::forward_request_t>::type.
template <class Request>
struct ReplyTo;
#define OBM_REPLY_TO(stem, ...)                       \
  template <>                                         \
  struct ReplyTo<obm_lcm::stem##_request_t> {         \
    using type = obm_lcm::stem##_reply_t;             \
  };
OBM_PARTICIPANT_CALLS(OBM_REPLY_TO)
#undef OBM_REPLY_TO

// ---- the participant's end --------------------------------------------------

// A request that fails validation (sizes, finite values): fatal during the
// handshake, rejected with a logged reason after it.
struct InvalidRequest : ProtocolError {
  using ProtocolError::ProtocolError;
};

// What the answers use and change of the participant's state.
struct Answering {
  sdk::Participant& participant;
  const sdk::Description& description;
  std::filesystem::path run_dir;  // where finalize's outputs go
  size_t overlap_values = 0;      // 3 N, settled by the setup request
  bool accepted = false;          // the setup request came: the handshake is over
  bool finalized = false;
  bool has_field = false;         // a forward() ran: evaluate() has a field to sample
};

// answer(state, request): checks what is particular to the request, makes
// the participant's call and returns the reply's own fields. The Server
// wraps it (header check, acknowledgement and replay cache, the reply's
// header, request_seq and compute_seconds, statistics).
#define OBM_DECLARE_ANSWER(stem, ...) \
  obm_lcm::stem##_reply_t answer(Answering& state, const obm_lcm::stem##_request_t& request);
OBM_PARTICIPANT_CALLS(OBM_DECLARE_ANSWER)
#undef OBM_DECLARE_ANSWER

// ---- the coordinator's end ----------------------------------------------------

// The participant a request goes to, as the coordinator knows it.
struct Addressee {
  const PeerInfo& peer;
  std::string who;            // "the local participant 'fe_solver'", for messages
  size_t overlap_values = 0;  // 3 N of the nonlocal side's cloud
};

// fill(request, to, argument): the request's own fields from the caller's
// argument for that participant, checked against what it announced (the
// CoordinatorLink sets the header and sends it).
// check(reply, from, argument): throws ProtocolError naming the participant
// when its reply does not fit the request (sizes, finite values).
#define OBM_DECLARE_ENDS(stem, method, result, parameters, arguments)                                       \
  void fill(obm_lcm::stem##_request_t& request, const Addressee& to, OBM_CALL_PARAMETERS parameters);     \
  void check(const obm_lcm::stem##_reply_t& reply, const Addressee& from, OBM_CALL_PARAMETERS parameters);
OBM_PARTICIPANT_CALLS(OBM_DECLARE_ENDS)
#undef OBM_DECLARE_ENDS

}  // namespace obm::protocol::calls
