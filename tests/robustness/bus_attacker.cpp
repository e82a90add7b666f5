// bus_attacker: an outsider on a live run's bus, for the robustness tests.
// It does not hold the run's key. It listens to every channel of the run and
// sends back the latest message of each channel, channel after channel, in
// turn as:
//   replayed  a message verbatim, on its own channel
//   altered   a copy with one bit flipped anywhere (envelope header, MAC or payload)
//   forged    the payload in a new envelope sealed under a key of its own
//   moved     a message verbatim on another channel of the run
// until SIGTERM. A correct run drops all of them (the first as a replay, the
// others as failing authentication) and reaches the optimum of a clean run
// (tests/robustness/robustness_cases.sh bus_attacker).
//
//   bus_attacker [--rate MESSAGES_PER_S] [--seed N]     (inside scripts/obm --with)
//
// Run id and LCM URL come from OBM_RUN_ID and OBM_LCM_URL (set by obm --with).
#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <iterator>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_set>
#include <vector>

#include "authentication.hpp"

namespace {

std::atomic<bool> stop{false};
void onSignal(int) { stop = true; }

size_t hashOf(const std::vector<uint8_t>& bytes) {
  return std::hash<std::string_view>{}(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

struct Seen {
  std::mutex mutex;
  std::map<std::string, std::vector<uint8_t>> latest;  // per channel
  long count = 0;
  std::unordered_set<size_t> ours;  // hashes of what we sent ourselves, which comes back

  void onMessage(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    const auto* p = static_cast<const uint8_t*>(buffer->data);
    std::vector<uint8_t> bytes(p, p + buffer->data_size);
    std::lock_guard lock(mutex);
    if (ours.count(hashOf(bytes))) return;
    latest[channel] = std::move(bytes);
    ++count;
  }
};

}  // namespace

int main(int argc, char** argv) {
  double rate = 200;
  unsigned seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--rate") == 0) rate = std::atof(argv[i + 1]);
    else if (std::strcmp(argv[i], "--seed") == 0) seed = unsigned(std::atoi(argv[i + 1]));
    else { std::cerr << "usage: bus_attacker [--rate R] [--seed N]\n"; return 2; }
  }
  const char* run_id = std::getenv("OBM_RUN_ID");
  const char* url = std::getenv("OBM_LCM_URL");
  if (!run_id || !url) { std::cerr << "bus_attacker: OBM_RUN_ID and OBM_LCM_URL must be set (obm --with)\n"; return 2; }
  std::signal(SIGTERM, onSignal);
  std::signal(SIGINT, onSignal);

  std::mt19937_64 random(seed);
  obm::protocol::BusKey own_key;
  for (auto& byte : own_key) byte = uint8_t(random());
  obm::protocol::Sealer forger(own_key);

  lcm::LCM lcm(url);
  if (!lcm.good()) { std::cerr << "bus_attacker: LCM cannot start on " << url << "\n"; return 2; }
  const std::string prefix = std::string("OBM_") + run_id + "_";
  const std::vector<std::string> channels = {prefix + "HELLO", prefix + "COORDINATOR", prefix + "TO_nonlocal",
                                             prefix + "TO_local", prefix + "FROM_nonlocal", prefix + "FROM_local"};
  Seen seen;
  lcm.subscribe(prefix + ".*", &Seen::onMessage, &seen);
  std::thread receiver([&] {
    while (!stop) lcm.handleTimeout(50);
  });

  enum Kind { kReplayed, kAltered, kForged, kMoved, kKinds };
  const char* names[kKinds] = {"replayed", "altered", "forged", "moved"};
  long sent[kKinds] = {};
  const auto period = std::chrono::duration<double>(1.0 / rate);
  for (long turn = 0; !stop; ++turn) {
    std::string channel;
    std::vector<uint8_t> bytes;
    {
      // Every kind on every channel: the receivers have accepted the original.
      std::lock_guard lock(seen.mutex);
      if (!seen.latest.empty()) {
        auto it = std::next(seen.latest.begin(), long((turn / kKinds) % long(seen.latest.size())));
        channel = it->first;
        bytes = it->second;
      }
    }
    if (bytes.size() <= obm::protocol::envelope::kHeaderSize) {
      std::this_thread::sleep_for(period);
      continue;
    }
    const Kind kind = Kind(turn % kKinds);
    if (kind == kAltered) {
      const size_t bit = random() % (8 * bytes.size());
      bytes[bit / 8] ^= uint8_t(1u << (bit % 8));
    } else if (kind == kForged) {
      bytes = forger.seal(channel, std::vector<uint8_t>(bytes.begin() + obm::protocol::envelope::kHeaderSize, bytes.end()));
    } else if (kind == kMoved) {
      std::string other;
      do other = channels[random() % channels.size()]; while (other == channel);
      channel = other;
    }
    if (kind != kReplayed) {
      std::lock_guard lock(seen.mutex);
      if (seen.ours.size() > 100000) seen.ours.clear();
      seen.ours.insert(hashOf(bytes));
    }
    lcm.publish(channel, bytes.data(), unsigned(bytes.size()));
    ++sent[kind];
    std::this_thread::sleep_for(period);
  }
  receiver.join();
  std::cout << "bus_attacker:";
  for (int k = 0; k < kKinds; ++k) std::cout << " " << sent[k] << " " << names[k] << (k + 1 < kKinds ? "," : "");
  std::cout << " messages sent; saw " << seen.count << " messages of the run" << std::endl;
  return 0;
}
