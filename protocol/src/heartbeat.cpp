#include "heartbeat.hpp"

#include <chrono>

#include "obm/log.hpp"
#include "wire.hpp"

namespace obm::protocol {

HeartbeatThread::HeartbeatThread(TransportFactory transport, std::string channel, std::string run_id,
                                 std::string sender, double interval)
    : transport_(std::move(transport)),
      channel_(std::move(channel)),
      run_id_(std::move(run_id)),
      sender_(std::move(sender)),
      interval_(interval),
      thread_([this] { run(); }) {}

HeartbeatThread::~HeartbeatThread() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void HeartbeatThread::setState(const std::string& state) {
  {
    std::lock_guard lock(mutex_);
    state_ = state;
  }
  wake_.notify_all();  // announce a change at once
}

void HeartbeatThread::run() {
  try {
    std::unique_ptr<Transport> bus = transport_(std::hash<std::string>{}(sender_ + run_id_) ^ 0x5eed);
    int64_t seq = 0;
    std::unique_lock lock(mutex_);
    while (!stop_) {
      obm_lcm::heartbeat_t beat;
      beat.header = makeHeader(run_id_, ++seq, sender_);
      beat.state = state_;
      lock.unlock();
      bus->publish(channel_, encode(beat));
      lock.lock();
      wake_.wait_for(lock, std::chrono::duration<double>(interval_));
    }
  } catch (const std::exception& e) {
    // Without heartbeats the peers will time out and name this process.
    obm::log::error() << "the " << sender_ << " heartbeat stopped: " << e.what();
  }
}

}  // namespace obm::protocol
