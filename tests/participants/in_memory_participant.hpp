#pragma once
// A participant "process" for unit tests on an in-memory bus (no network):
// the SDK's server and heartbeat for any sdk::Participant, run on a thread
// of its own, with transport settings fast enough for tests.
#include <future>
#include <memory>
#include <string>
#include <utility>

#include "obm/participant.hpp"
#include "heartbeat.hpp"
#include "memory_transport.hpp"
#include "participant_server.hpp"

namespace obm::testing {

inline protocol::TransportOptions fastTransportOptions(const std::string& run_id) {
  protocol::TransportOptions options;
  options.run_id = run_id;
  options.heartbeat_timeout = 3.0;
  options.retry_interval = 0.05;
  options.first_retry = 0.02;
  options.request_timeout = 5.0;
  options.setup_timeout = 5.0;
  options.setup_report_interval = 0.2;
  return options;
}

template <class P>
class InMemoryParticipant {
 public:
  // `program` and `pid` make its identity (two "processes" in one test
  // process); `args` construct the participant.
  template <class... Args>
  InMemoryParticipant(std::shared_ptr<protocol::MemoryBus> bus, const std::string& run_id, const std::string& program,
                      int64_t pid, Args&&... args)
      : participant_(std::forward<Args>(args)...), description_(participant_.describe()) {
    settings_.transport = fastTransportOptions(run_id);
    settings_.identity = sdk::Identity::ofThisProcess(program);
    settings_.identity.pid = pid;
    connection_ = bus->factory()(1);
    const std::string role_name = sdk::roleName(description_.role);
    heartbeat_ = std::make_unique<protocol::HeartbeatThread>(
        bus->factory(), protocol::Channels{run_id}.fromPeer(role_name), run_id, role_name, 0.1);
    server_ = std::make_unique<sdk::Server>(participant_, description_, settings_, *connection_, *heartbeat_);
    result_ = std::async(std::launch::async, [this] { return server_->run(); });
  }
  ~InMemoryParticipant() {
    if (result_.valid()) result_.wait();
  }
  // The server's exit code, or its exception rethrown.
  int finish() { return result_.get(); }
  const sdk::ServerStats& stats() const { return server_->stats(); }  // after finish()
  const sdk::Identity& identity() const { return settings_.identity; }
  P& participant() { return participant_; }

 private:
  P participant_;
  sdk::Description description_;
  sdk::ServeSettings settings_;
  std::unique_ptr<protocol::Transport> connection_;
  std::unique_ptr<protocol::HeartbeatThread> heartbeat_;
  std::unique_ptr<sdk::Server> server_;
  std::future<int> result_;
};

}  // namespace obm::testing
