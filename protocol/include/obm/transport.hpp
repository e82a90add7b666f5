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
  double drop_probability = 0.0;    // fault injection: fraction of published messages lost
};

// Counters a run reports at its end.
struct TransportStats {
  long requests = 0;
  long retries = 0;
  long duplicate_replies = 0;
  long rejected = 0;
  long dropped = 0;
  long acknowledged = 0;
  // Seconds of the exchanges not spent computing (each exchange's wall time
  // minus the longest compute time a participant reported for it), and the
  // part of them spent waiting before a resend that was then answered.
  double messaging_seconds = 0;
  double retry_wait_seconds = 0;
  double exchange_seconds = 0;  // wall time of all exchanges
};

}  // namespace obm::protocol
