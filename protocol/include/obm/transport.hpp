#pragma once
// Settings of the transport shared by the coordinator and the participants.
#include <string>

namespace obm::protocol {

struct TransportOptions {
  std::string lcm_url;          // empty: the private-bus default (ttl=0)
  std::string run_id = "run";   // channels are namespaced by it
  double heartbeat_timeout = 5.0;   // s of silence after which a peer is dead
  double retry_interval = 0.25;     // s, the longest wait before a request is sent again (same seq)
  double first_retry = 0.02;        // s before an unacknowledged request is first sent again; doubles per retry
  double request_timeout = 600.0;   // s a single request may take, retries included
  double setup_timeout = 600.0;     // s the coordinator waits for every hello
  double setup_report_interval = 10.0;  // s between its "still waiting for ..." lines
  double drop_probability = 0.0;    // fault injection: fraction of published messages lost
};

// Counters a run reports at its end.
struct TransportStats {
  long requests = 0;
  long retries = 0;
  long duplicate_replies = 0;
  long rejected = 0;
  long dropped = 0;
  long unauthenticated = 0;  // refused by the bus: failed authentication
  long replayed = 0;         // refused by the bus: a replay of an earlier message
  long acknowledged = 0;
  // Seconds of the exchanges not spent computing (each exchange's wall time
  // minus the longest compute time a participant reported for it), and the
  // part of them spent waiting before a resend that was then answered.
  double messaging_seconds = 0;
  double retry_wait_seconds = 0;
  double exchange_seconds = 0;  // wall time of all exchanges
  // Compute time the participants reported, summed over their replies: where
  // a run's time went (the nonlocal role, the local role).
  double nonlocal_compute_seconds = 0;
  double local_compute_seconds = 0;
};

}  // namespace obm::protocol

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace obm::protocol {

// What the protocol needs from a message bus: byte strings published on named
// channels, delivered to every subscriber of that channel. The coupled
// programs use LCM (a private multicast bus); the unit tests of the protocol
// use an in-memory bus with the same semantics, so that the participant's
// server and the coordinator's link run against each other without a network.
class Transport {
 public:
  using Handler = std::function<void(const std::string& channel, const uint8_t* data, size_t size)>;
  virtual ~Transport() = default;
  // Subscribe before the first poll(). `channel` is an exact channel name.
  virtual void subscribe(const std::string& channel, Handler handler) = 0;
  virtual void publish(const std::string& channel, const std::vector<uint8_t>& bytes) = 0;
  // Handles at most one message, waiting up to `seconds`. Returns whether one came.
  virtual bool poll(double seconds) = 0;
  // Messages lost to fault injection (drop_probability).
  virtual long dropped() const = 0;
  // Messages an authenticating bus refused before any handler saw them: a
  // MAC that does not verify under the run's key (forged, altered), and a
  // sequence number not above the last accepted from its sender (replayed).
  virtual long unauthenticated() const { return 0; }
  virtual long replayed() const { return 0; }
  // When the message being handled reached this process, not when poll() got
  // to it: a peer heard long ago must not look fresh because its message
  // waited in the queue.
  virtual std::chrono::steady_clock::time_point arrivalOfCurrentMessage() const = 0;
};

// Opens one more connection to the same bus (the heartbeat thread has its
// own, so that a long computation does not delay it). `seed` seeds the fault
// injection of that connection.
using TransportFactory = std::function<std::unique_ptr<Transport>(uint64_t seed)>;

// The LCM bus at options.lcm_url (the private-bus default when empty), with
// options.drop_probability of fault injection, every message authenticated
// under the run's key (the file OBM_BUS_KEY_FILE names, read here, once).
// Throws ConfigError when that key is missing or unusable; each connection
// throws ProtocolError when LCM cannot start there or the URL could leave this host.
TransportFactory lcmTransport(const TransportOptions& options);

}  // namespace obm::protocol
