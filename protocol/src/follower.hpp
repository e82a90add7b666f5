#pragma once
// A participant spread over ranks (obm/ranks.hpp): how rank 0 tells the other
// ranks which Participant call to make. Before each call rank 0 broadcasts
// one message (the method and its arguments); the followers make the same
// call on their own participant and discard the result. The last message is
// "stop" with rank 0's exit code, whatever ended rank 0 (finalize done, an
// error, a timeout), so that no follower waits in a broadcast forever.
//
// The messages, in order:
//   build(context, log level)       the factory, with rank 0's RunContext
//   describe | receiveOverlapCloud | forward | adjoint | forwardBatch |
//   adjointBatch | evaluate | finalize   any number, as rank 0 makes them
//   stop(exit code)                 always last
#include <string>
#include <type_traits>

#include "obm/participant.hpp"
#include "obm/ranks.hpp"

namespace obm::sdk::ranks_protocol {

// Rank 0's side: wraps the factory so that the participant it builds
// broadcasts every call before making it.
class Leader {
 public:
  explicit Leader(Ranks& ranks) : ranks_(ranks) {}
  Leader(const Leader&) = delete;
  Leader& operator=(const Leader&) = delete;

  ParticipantFactory leading(const ParticipantFactory& factory);
  // The last broadcast.
  void stop(int exit_code);
  // The call that threw on rank 0 ("" when none did): the followers may still
  // be inside it, in a collective operation rank 0 will never join.
  const std::string& interruptedCall() const { return interrupted_call_; }

  // Used by the participant that leading() builds.
  void announce(const std::vector<unsigned char>& message);
  template <class Call>
  auto make(const char* method, Call&& call) {
    interrupted_call_ = method;
    if constexpr (std::is_void_v<decltype(call())>) {
      call();
      interrupted_call_.clear();
    } else {
      auto result = call();
      interrupted_call_.clear();
      return result;
    }
  }

 private:
  Ranks& ranks_;
  std::string interrupted_call_;
};

// A follower's whole life: every call rank 0 announces, until stop; returns
// stop's exit code. A call that throws ends the job (Ranks::abort) with this
// rank and the cause logged: rank 0 and the others may be waiting for it in
// a collective operation.
int follow(const std::string& program_name, const ParticipantFactory& factory, Ranks& ranks);

}  // namespace obm::sdk::ranks_protocol
