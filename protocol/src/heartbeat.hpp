#pragma once
// A thread that publishes "I am alive" on a connection of its own, so that a
// long factorization or solve does not make its process look dead.
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

#include "obm/transport.hpp"

namespace obm::protocol {

class HeartbeatThread {
 public:
  HeartbeatThread(TransportFactory transport, std::string channel, std::string run_id, std::string sender,
                  double interval);
  ~HeartbeatThread();
  void setState(const std::string& state);

 private:
  void run();
  TransportFactory transport_;
  std::string channel_, run_id_, sender_;
  double interval_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::string state_ = "setup";
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace obm::protocol
