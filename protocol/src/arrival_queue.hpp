#pragma once
// The messages a transport has received and its owner has not taken yet:
// filled by whoever receives (the LCM bus's receiver thread, the in-process
// bus of the unit tests), emptied by the owner's poll(). Thread-safe.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "obm/transport.hpp"

namespace obm::protocol {

struct Arrival {
  std::string channel;
  std::vector<uint8_t> bytes;
  std::chrono::steady_clock::time_point arrived;
};

class ArrivalQueue {
 public:
  void push(std::string channel, std::vector<uint8_t> bytes) {
    {
      std::lock_guard lock(mutex_);
      queue_.push_back({std::move(channel), std::move(bytes), std::chrono::steady_clock::now()});
    }
    arrived_.notify_one();
  }

  // The receiver has stopped for good: take() returns at once from now on.
  void fail() {
    {
      // Under the lock, so that a take() between its check and its wait
      // cannot miss the notification and sleep to its timeout.
      std::lock_guard lock(mutex_);
      failed_ = true;
    }
    arrived_.notify_one();
  }
  bool failed() const { return failed_; }

  // The oldest arrival, waiting up to `seconds` for one; none when the time
  // passed or the receiver failed.
  std::optional<Arrival> take(double seconds) {
    std::unique_lock lock(mutex_);
    arrived_.wait_for(lock, std::chrono::duration<double>(std::max(0.0, seconds)),
                      [this] { return !queue_.empty() || failed_; });
    if (failed_ || queue_.empty()) return std::nullopt;
    Arrival arrival = std::move(queue_.front());
    queue_.pop_front();
    return arrival;
  }

 private:
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<Arrival> queue_;
  std::atomic<bool> failed_{false};
};

// Hands `arrival` to the handler subscribed to its channel, if there is one.
inline void dispatch(const std::map<std::string, Transport::Handler>& handlers, const Arrival& arrival) {
  auto it = handlers.find(arrival.channel);
  if (it != handlers.end()) it->second(arrival.channel, arrival.bytes.data(), arrival.bytes.size());
}

}  // namespace obm::protocol
