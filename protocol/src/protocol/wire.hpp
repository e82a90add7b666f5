#pragma once
// The wire format: safe decoding of the lcm-gen types and their validation.
// Private to protocol/: nothing outside this folder sees an obm_lcm type.
//
// lcm-gen's decoders trust the array counts in a message and resize before
// checking that the bytes exist, so a corrupted count could allocate
// gigabytes or throw. checkLayout() walks the byte string against the schema
// first and only then lets the generated decoder run.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "obm_lcm/adjoint_reply_t.hpp"
#include "obm_lcm/adjoint_request_t.hpp"
#include "obm_lcm/error_t.hpp"
#include "obm_lcm/finalize_reply_t.hpp"
#include "obm_lcm/finalize_request_t.hpp"
#include "obm_lcm/forward_reply_t.hpp"
#include "obm_lcm/forward_request_t.hpp"
#include "obm_lcm/header_t.hpp"
#include "obm_lcm/heartbeat_t.hpp"
#include "obm_lcm/hello_t.hpp"
#include "obm_lcm/setup_reply_t.hpp"
#include "obm_lcm/setup_request_t.hpp"

namespace obm::protocol {

inline constexpr int32_t kProtocolVersion = 1;

enum class MessageKind {
  kHello,
  kSetupRequest,
  kSetupReply,
  kForwardRequest,
  kForwardReply,
  kAdjointRequest,
  kAdjointReply,
  kFinalizeRequest,
  kFinalizeReply,
  kError,
  kHeartbeat,
};

const char* kindName(MessageKind kind);

// The kind of an encoded message from its fingerprint, or nullopt.
std::optional<MessageKind> kindOf(const void* data, size_t size);

// Empty when `data` is a well-formed encoding of `kind`, else the reason.
std::string checkLayout(MessageKind kind, const void* data, size_t size);

// Decodes after checkLayout(); throws ProtocolError with the reason.
template <class Message>
Message decode(MessageKind kind, const void* data, size_t size);

template <class Message>
std::vector<uint8_t> encode(const Message& message) {
  std::vector<uint8_t> bytes(static_cast<size_t>(message.getEncodedSize()));
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// Empty when every value is finite, else "<what>[i] is not finite".
std::string checkFinite(const std::vector<double>& values, const std::string& what);

// Channel names: namespaced by run id, so two runs on one bus never mix.
struct Channels {
  std::string run_id;
  std::string hello() const { return "OBM_" + run_id + "_HELLO"; }
  std::string coordinator() const { return "OBM_" + run_id + "_COORDINATOR"; }
  std::string toPeer(const std::string& role) const { return "OBM_" + run_id + "_TO_" + role; }
  std::string fromPeer(const std::string& role) const { return "OBM_" + run_id + "_FROM_" + role; }
};

obm_lcm::header_t makeHeader(const std::string& run_id, int64_t seq, const std::string& sender);

}  // namespace obm::protocol
