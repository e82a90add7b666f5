#pragma once
// A thin wrapper over one LCM instance: publish/subscribe of byte strings,
// polling with a timeout, and an optional fault-injection switch that drops
// a fraction of all published messages (off by default). Every byte string
// travels in an authenticated envelope (protocol/authentication.hpp): sealed
// here on publish, opened here on receipt, so nothing above the bus sees it;
// what does not verify, or replays an earlier message, is dropped and counted.
//
// A receiver thread drains LCM continuously into a queue of our own, and the
// owner's thread takes messages from that queue in poll(). LCM 1.3's UDP
// receiver keeps every undelivered packet in a fixed ring of ~15 slots and
// aborts when the ring overflows while messages wait (seen here: an
// assertion in lcm_ringbuf_dealloc); a solver that computes for seconds must
// not leave packets waiting inside LCM.
#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "obm/transport.hpp"
#include "arrival_queue.hpp"
#include "authentication.hpp"

namespace obm::protocol {

class Bus : public Transport {
 public:
  // Throws ProtocolError when LCM cannot start on `url`.
  Bus(const std::string& url, double drop_probability, uint64_t seed, const BusKey& key);
  ~Bus() override;
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;

  void subscribe(const std::string& channel, Handler handler) override;
  void publish(const std::string& channel, const std::vector<uint8_t>& bytes) override;
  bool poll(double seconds) override;
  long dropped() const override { return dropped_; }
  long unauthenticated() const override { return opener_.unauthenticated(); }
  long replayed() const override { return opener_.replayed(); }
  // The time its receiver thread took the message from LCM.
  std::chrono::steady_clock::time_point arrivalOfCurrentMessage() const override { return current_arrival_; }

 private:
  void onMessage(const lcm::ReceiveBuffer* buffer, const std::string& channel);
  void receive();
  bool dropThisOne();

  lcm::LCM lcm_;
  std::map<std::string, Handler> handlers_;
  double drop_probability_;
  std::mt19937_64 random_;
  long dropped_ = 0;
  Sealer sealer_;
  Opener opener_;
  std::mutex publish_mutex_;  // sequence numbers leave in the order they were given
  std::chrono::steady_clock::time_point current_arrival_;

  std::mutex mutex_;  // guards the drop decision and its count
  ArrivalQueue arrivals_;
  std::atomic<bool> stop_{false};
  std::thread receiver_;
};

// What `bus` refused so far, as "; N messages failed authentication (...)"
// and "; N replayed messages refused", or empty: said when a peer stays
// silent, since a peer with another run's key is heard only as messages
// that fail authentication.
std::string refusedByTheBus(const Transport& bus);

// Default URL: multicast on the private bus only (ttl=0 keeps packets on the
// host; the launcher runs every process in a network namespace of its own).
std::string defaultLcmUrl();

}  // namespace obm::protocol
