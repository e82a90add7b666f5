#pragma once
// A thread that publishes "I am alive" on its own LCM instance, so that a
// long factorization or solve does not make its process look dead.
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace obm::protocol {

class HeartbeatThread {
 public:
  HeartbeatThread(std::string url, std::string channel, std::string run_id, std::string sender,
                  double interval, double drop_probability);
  ~HeartbeatThread();
  void setState(const std::string& state);

 private:
  void run();
  std::string url_, channel_, run_id_, sender_;
  double interval_;
  double drop_probability_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::string state_ = "setup";
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace obm::protocol
