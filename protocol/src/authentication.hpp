#pragma once
// The authenticated envelope of every message on the LCM bus.
//
// Once the bus crosses hosts, the private network namespace no longer keeps
// strangers off it, so every message carries proof that it was sent by a
// process of this run, and once only:
//
//   offset  size  field
//   0       4     magic "OBM1"
//   4       16    sender: a random identity of the sending connection
//   20      8     sequence, big-endian, strictly increasing per sender
//   28      32    HMAC-SHA256 under the run's key of: the channel's length
//                 (4 bytes, big-endian) and name, then bytes 0..27, then the payload
//   60      ...   payload (the lcm-gen encoding the protocol already sends)
//
// A receiver drops, and counts, a message whose MAC does not verify (forged,
// altered, sent on another channel, or too short to be an envelope) and one
// whose sequence is not above the last it accepted from that sender (a
// replay). The first message from a sender is accepted at any sequence: a
// restarted process has fresh sender identities, so it is a new sender.
//
// The key: 32 random bytes in a file of mode 0600 that the launcher
// (scripts/obm) creates for one run and names in OBM_BUS_KEY_FILE.
#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace obm::protocol {

inline constexpr size_t kBusKeySize = 32;
inline constexpr const char* kBusKeyVariable = "OBM_BUS_KEY_FILE";

using BusKey = std::array<uint8_t, kBusKeySize>;

// The key in `path`. Throws ConfigError naming the file and the cause: it
// does not exist or cannot be read, is not a regular file, is readable or
// writable by others than its owner, or does not hold exactly kBusKeySize bytes.
BusKey readBusKeyFile(const std::string& path);

// The key in the file OBM_BUS_KEY_FILE names; ConfigError when it is unset
// (the error says that scripts/obm sets it) or the file is not usable.
BusKey readBusKeyFromEnvironment();

namespace envelope {
inline constexpr std::array<uint8_t, 4> kMagic = {'O', 'B', 'M', '1'};
inline constexpr size_t kSenderSize = 16;
inline constexpr size_t kSequenceAt = kMagic.size() + kSenderSize;
inline constexpr size_t kMacAt = kSequenceAt + 8;
inline constexpr size_t kMacSize = 32;
inline constexpr size_t kHeaderSize = kMacAt + kMacSize;  // where the payload starts
}  // namespace envelope

using SenderId = std::array<uint8_t, envelope::kSenderSize>;

// HMAC-SHA256 of an envelope's covered bytes, the building block of Sealer
// and Opener (and of a test that forges under another key).
class Mac {
 public:
  explicit Mac(const BusKey& key);
  ~Mac();
  Mac(const Mac&) = delete;
  Mac& operator=(const Mac&) = delete;
  // The MAC of `channel`, the envelope's first kMacAt bytes in `head`, and the payload.
  std::array<uint8_t, envelope::kMacSize> of(const std::string& channel, const uint8_t* head, const uint8_t* payload,
                                             size_t payload_size) const;

 private:
  struct Keyed;
  std::unique_ptr<Keyed> keyed_;
};

// Wraps payloads in envelopes as one sender: a random identity and a
// sequence that grows by one per message, over all channels. Thread-safe.
class Sealer {
 public:
  explicit Sealer(const BusKey& key);
  std::vector<uint8_t> seal(const std::string& channel, const std::vector<uint8_t>& payload);
  const SenderId& sender() const { return sender_; }

 private:
  Mac mac_;
  SenderId sender_;
  std::mutex mutex_;
  uint64_t last_sequence_ = 0;
};

// Checks envelopes and remembers, per sender, the last sequence it accepted.
// Thread-safe; the counts may be read from any thread.
class Opener {
 public:
  enum class Verdict { kAccepted, kUnauthenticated, kReplayed };
  explicit Opener(const BusKey& key);
  // kAccepted: the payload is bytes [envelope::kHeaderSize, size) of `data`.
  Verdict open(const std::string& channel, const uint8_t* data, size_t size);
  long unauthenticated() const { return unauthenticated_; }
  long replayed() const { return replayed_; }

 private:
  Mac mac_;
  std::mutex mutex_;
  std::map<SenderId, uint64_t> last_accepted_;
  std::atomic<long> unauthenticated_{0};
  std::atomic<long> replayed_{0};
};

}  // namespace obm::protocol
