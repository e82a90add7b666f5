#pragma once
// A bus inside one process, for the protocol's unit tests: every connection
// made from one MemoryBus sees what any of them publishes on the channels it
// subscribed to (the sender's own included, as with LCM). Thread-safe: the
// participant's server, its heartbeat thread and the coordinator's link may
// each run on a thread of their own. Tests can watch every message
// (published()) and inject their own (inject()).
#include <algorithm>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "obm/transport.hpp"
#include "arrival_queue.hpp"

namespace obm::protocol {

class MemoryBus : public std::enable_shared_from_this<MemoryBus> {
 public:
  struct Message {
    std::string channel;
    std::vector<uint8_t> bytes;
  };

  static std::shared_ptr<MemoryBus> create() { return std::shared_ptr<MemoryBus>(new MemoryBus); }

  // A factory of connections to this bus, for the server and the link.
  TransportFactory factory() {
    auto self = shared_from_this();
    return [self](uint64_t) -> std::unique_ptr<Transport> { return std::make_unique<Connection>(self); };
  }

  // Delivers `bytes` on `channel` as if some process had published them.
  void inject(const std::string& channel, const std::vector<uint8_t>& bytes) { deliver(channel, bytes); }

  // Every message published so far, in order.
  std::vector<Message> published() const {
    std::lock_guard lock(mutex_);
    return log_;
  }

 private:
  MemoryBus() = default;

  class Connection : public Transport {
   public:
    explicit Connection(std::shared_ptr<MemoryBus> bus) : bus_(std::move(bus)) {}
    ~Connection() override { bus_->detach(this); }

    void subscribe(const std::string& channel, Handler handler) override {
      handlers_[channel] = std::move(handler);
      bus_->attach(channel, this);
    }
    void publish(const std::string& channel, const std::vector<uint8_t>& bytes) override {
      bus_->deliver(channel, bytes);
    }
    bool poll(double seconds) override {
      std::optional<Arrival> arrival = arrivals_.take(seconds);
      if (!arrival) return false;
      current_arrival_ = arrival->arrived;
      dispatch(handlers_, *arrival);
      return true;
    }
    long dropped() const override { return 0; }
    std::chrono::steady_clock::time_point arrivalOfCurrentMessage() const override { return current_arrival_; }

    void enqueue(const std::string& channel, const std::vector<uint8_t>& bytes) { arrivals_.push(channel, bytes); }

   private:
    std::shared_ptr<MemoryBus> bus_;
    std::map<std::string, Handler> handlers_;
    ArrivalQueue arrivals_;
    std::chrono::steady_clock::time_point current_arrival_;
  };

  void attach(const std::string& channel, Connection* connection) {
    std::lock_guard lock(mutex_);
    subscribers_[channel].push_back(connection);
  }
  void detach(Connection* connection) {
    std::lock_guard lock(mutex_);
    for (auto& [channel, list] : subscribers_) list.erase(std::remove(list.begin(), list.end(), connection), list.end());
  }
  void deliver(const std::string& channel, const std::vector<uint8_t>& bytes) {
    std::lock_guard lock(mutex_);
    log_.push_back({channel, bytes});
    for (Connection* connection : subscribers_[channel]) connection->enqueue(channel, bytes);
  }

  mutable std::mutex mutex_;
  std::map<std::string, std::vector<Connection*>> subscribers_;
  std::vector<Message> log_;
};

}  // namespace obm::protocol
