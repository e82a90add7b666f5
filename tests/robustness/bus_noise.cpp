// bus_noise: a hostile neighbour on a live run's bus, for the robustness
// tests. It listens to every channel of the run, and publishes on every one
// of them random byte strings, truncated copies of the real messages, and
// copies with random bytes changed, and requests whose leading count (the
// vector count of a batched forward or adjoint request) disagrees with their
// arrays, under a sequence number not yet used, until SIGTERM. A correct run
// survives it and reaches the same optimum (tests/robustness/robustness_cases.sh).
// It holds the run's bus key and seals what it sends: a buggy process of the
// run, whose messages pass the bus's authentication and reach the decoders.
// (An outsider without the key is bus_attacker.)
//
//   bus_noise [--rate MESSAGES_PER_S] [--seed N]     (inside scripts/obm --with)
//
// Run id, LCM URL and bus key come from OBM_RUN_ID, OBM_LCM_URL and
// OBM_BUS_KEY_FILE (set by obm --with).
#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <string_view>
#include <unordered_set>
#include <thread>
#include <vector>

#include "authentication.hpp"

namespace {

std::atomic<bool> stop{false};
void onSignal(int) { stop = true; }

uint32_t readBigEndian32(const std::vector<uint8_t>& b, size_t at) {
  return (uint32_t(b[at]) << 24) | (uint32_t(b[at + 1]) << 16) | (uint32_t(b[at + 2]) << 8) | uint32_t(b[at + 3]);
}

// A request with its first count after the header raised by one and its
// sequence number moved far ahead (so that no reply cache answers it): well
// formed, but its counts disagree. False when `b` is too short to parse.
bool recount(std::vector<uint8_t>& b) {
  size_t at = 8 + 4;  // fingerprint, protocol version
  for (int part = 0; part < 3; ++part) {
    if (part == 1) {  // the sequence number, big-endian int64
      if (at + 8 > b.size()) return false;
      b[at + 4] ^= 0x40;  // + or − 2^30 in the low word: a sequence number never used
      at += 8;
      continue;
    }
    if (at + 4 > b.size()) return false;
    at += 4 + readBigEndian32(b, at);  // a string: length, then bytes
  }
  if (at + 4 > b.size()) return false;
  const uint32_t count = readBigEndian32(b, at) + 1;
  for (int k = 0; k < 4; ++k) b[at + size_t(k)] = uint8_t(count >> (24 - 8 * k));
  return true;
}

struct Captured {
  std::mutex mutex;
  std::vector<std::pair<std::string, std::vector<uint8_t>>> messages;  // a ring of recent real ones
  size_t next = 0;
  long seen = 0;
  std::unordered_set<size_t> ours;  // hashes of what we published ourselves

};

}  // namespace

int main(int argc, char** argv) {
  double rate = 200;
  unsigned seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--rate") == 0) rate = std::atof(argv[i + 1]);
    else if (std::strcmp(argv[i], "--seed") == 0) seed = unsigned(std::atoi(argv[i + 1]));
    else { std::cerr << "usage: bus_noise [--rate R] [--seed N]\n"; return 2; }
  }
  const char* run_id = std::getenv("OBM_RUN_ID");
  const char* url = std::getenv("OBM_LCM_URL");
  if (!run_id || !url) { std::cerr << "bus_noise: OBM_RUN_ID and OBM_LCM_URL must be set (obm --with)\n"; return 2; }
  std::signal(SIGTERM, onSignal);
  std::signal(SIGINT, onSignal);
  std::unique_ptr<obm::protocol::Sealer> sealer;
  try {
    sealer = std::make_unique<obm::protocol::Sealer>(obm::protocol::readBusKeyFromEnvironment());
  } catch (const std::exception& e) {
    std::cerr << "bus_noise: " << e.what() << "\n";
    return 2;
  }

  lcm::LCM lcm(url);
  if (!lcm.good()) { std::cerr << "bus_noise: LCM cannot start on " << url << "\n"; return 2; }
  const std::string prefix = std::string("OBM_") + run_id + "_";
  const std::vector<std::string> channels = {prefix + "HELLO", prefix + "COORDINATOR", prefix + "TO_nonlocal",
                                             prefix + "TO_local", prefix + "FROM_nonlocal", prefix + "FROM_local"};
  Captured captured;
  captured.messages.resize(64);
  struct Sink {
    Captured* c;
    void onMessage(const lcm::ReceiveBuffer* b, const std::string& channel) {
      std::lock_guard<std::mutex> lock(c->mutex);
      auto* p = static_cast<const uint8_t*>(b->data);
      if (c->ours.count(std::hash<std::string_view>{}(std::string_view((const char*)p, b->data_size)))) return;
      // The payload, without the envelope: what the noise is made from.
      if (b->data_size <= obm::protocol::envelope::kHeaderSize) return;
      c->messages[c->next] = {channel, std::vector<uint8_t>(p + obm::protocol::envelope::kHeaderSize, p + b->data_size)};
      c->next = (c->next + 1) % c->messages.size();
      ++c->seen;
    }
  } sink{&captured};
  // Our own publications come back too: the sink skips them by hash.
  lcm.subscribe(prefix + ".*", &Sink::onMessage, &sink);
  std::thread receiver([&] {
    while (!stop) lcm.handleTimeout(50);
  });

  std::mt19937_64 random(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  long published[4] = {0, 0, 0, 0};  // random, truncated, mutated, recounted
  const auto period = std::chrono::duration<double>(1.0 / rate);
  while (!stop) {
    std::string channel = channels[random() % channels.size()];
    std::vector<uint8_t> real;
    std::string real_channel;
    {
      std::lock_guard<std::mutex> lock(captured.mutex);
      const auto& m = captured.messages[random() % captured.messages.size()];
      real_channel = m.first;
      real = m.second;
    }
    std::vector<uint8_t> bytes;
    int kind = real.empty() ? 0 : int(random() % 4);
    if (kind == 3 && real_channel.find("_TO_") == std::string::npos) kind = 2;
    if (kind == 0) {
      bytes.resize(random() % 512);
      // Half of them start with a real fingerprint, so that they reach the decoders.
      if (!real.empty() && bytes.size() >= 8 && random() % 2) std::memcpy(bytes.data(), real.data(), 8);
      for (size_t i = (bytes.size() >= 8 && !real.empty() ? 8 : 0); i < bytes.size(); ++i) bytes[i] = uint8_t(byte(random));
    } else if (kind == 1) {
      bytes.assign(real.begin(), real.begin() + long(random() % real.size()));
    } else {
      // On its own channel: a copy with a few bytes changed. (A message
      // moved to another channel fails the bus's authentication: bus_attacker.)
      channel = real_channel;
      bytes = real;
      int changes = 1 + int(random() % 4);
      for (int k = 0; k < changes; ++k) bytes[random() % bytes.size()] = uint8_t(byte(random));
      if (kind == 3) {
        bytes = real;
        if (!recount(bytes)) continue;
      }
    }
    bytes = sealer->seal(channel, bytes);
    {
      std::lock_guard<std::mutex> lock(captured.mutex);
      if (captured.ours.size() > 100000) captured.ours.clear();
      captured.ours.insert(std::hash<std::string_view>{}(std::string_view((const char*)bytes.data(), bytes.size())));
    }
    lcm.publish(channel, bytes.data(), unsigned(bytes.size()));
    ++published[kind];
    std::this_thread::sleep_for(period);
  }
  receiver.join();
  std::cout << "bus_noise: published " << published[0] << " random, " << published[1] << " truncated, "
            << published[2] << " mutated, " << published[3] << " recounted messages on " << channels.size()
            << " channels; saw "
            << captured.seen << " messages" << std::endl;
  return 0;
}
