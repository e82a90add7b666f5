#pragma once
// The participant's side of the protocol, below participantMain(): it says
// hello until the coordinator accepts it, then answers requests until
// finalize. Exposed (inside protocol/) so that unit tests can run it against
// the coordinator's link on an in-memory bus.
#include <chrono>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "obm/participant.hpp"
#include "obm/transport.hpp"
#include "calls.hpp"
#include "heartbeat.hpp"
#include "wire.hpp"

namespace obm::sdk {

// Who this process is, as its hello tells the coordinator.
struct Identity {
  std::string program;       // e.g. "fe_solver"
  int64_t instance_id = 0;   // random, chosen at start
  std::string host;
  int64_t pid = 0;
  static Identity ofThisProcess(const std::string& program);
};

struct ServeSettings {
  protocol::TransportOptions transport;
  std::filesystem::path run_dir = ".";
  Identity identity;
  // Fault injection for tests, off by default: send a wrong protocol version
  // or a foreign run id in every header.
  int fault_protocol_version = 0;
  std::string fault_run_id;
};

struct ServerStats {
  long rejected = 0;         // messages dropped with a logged reason (malformed, foreign, invalid)
  long replayed = 0;         // requests answered again from the reply cache
  long computed = 0;         // requests the participant computed
};

const char* roleName(Role role);

class Server {
 public:
  // `heartbeat` already runs (it started before the participant's set-up).
  Server(Participant& participant, const Description& description, const ServeSettings& settings,
         protocol::Transport& bus, protocol::HeartbeatThread& heartbeat);

  // Until the coordinator said it is done after finalize; throws on a fatal
  // error (the coordinator silent, stopped the run, a participant failure).
  int run();
  const ServerStats& stats() const { return stats_; }

 private:
  using Clock = std::chrono::steady_clock;
  obm_lcm::header_t header();
  void log(const std::string& text);
  void sendHello();
  bool acceptHeader(const obm_lcm::header_t& header, const char* what);
  void onCoordinator(const uint8_t* data, size_t size);
  void onRequest(const uint8_t* data, size_t size);
  std::vector<uint8_t> answer(protocol::MessageKind kind, const uint8_t* data, size_t size);
  template <class Request>
  std::vector<uint8_t> answerCall(const uint8_t* data, size_t size);
  void reject(const std::string& reason);
  bool replayed(int64_t request_seq);
  void remember(int64_t request_seq, const std::vector<uint8_t>& reply);

  const Description& description_;
  const ServeSettings& settings_;
  protocol::Transport& bus_;
  protocol::HeartbeatThread& heartbeat_;
  protocol::Channels channels_;
  std::string role_;
  std::deque<std::pair<int64_t, std::vector<uint8_t>>> cache_;
  ServerStats stats_;
  int64_t seq_ = 0;
  int64_t seq_of_last_request_ = 0;
  protocol::calls::Answering state_;  // what the calls' answers use and change
  bool done_ = false;
  Clock::time_point last_coordinator_;
  const bool trace_;  // log every request received (OBM_TRACE)
};

}  // namespace obm::sdk
