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

#include "obm_lcm/ack_t.hpp"
#include "obm_lcm/adjoint_reply_t.hpp"
#include "obm_lcm/adjoint_request_t.hpp"
#include "obm_lcm/error_t.hpp"
#include "obm_lcm/evaluate_reply_t.hpp"
#include "obm_lcm/evaluate_request_t.hpp"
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

inline constexpr int32_t kProtocolVersion = 2;

// Every message type, once: kind, lcm-gen type, name in messages. A new
// message is this line, its schema in obm_messages.lcm and its layout in
// wire.cpp (layoutOf), besides the code that sends and answers it.
#define OBM_MESSAGE_TYPES(X)                                 \
  X(kHello, hello_t, "hello")                               \
  X(kSetupRequest, setup_request_t, "setup request")        \
  X(kSetupReply, setup_reply_t, "setup reply")              \
  X(kAck, ack_t, "acknowledgement")                         \
  X(kForwardRequest, forward_request_t, "forward request")  \
  X(kForwardReply, forward_reply_t, "forward reply")        \
  X(kAdjointRequest, adjoint_request_t, "adjoint request")  \
  X(kAdjointReply, adjoint_reply_t, "adjoint reply")        \
  X(kEvaluateRequest, evaluate_request_t, "evaluate request") \
  X(kEvaluateReply, evaluate_reply_t, "evaluate reply")     \
  X(kFinalizeRequest, finalize_request_t, "finalize request") \
  X(kFinalizeReply, finalize_reply_t, "finalize reply")     \
  X(kError, error_t, "error")                               \
  X(kHeartbeat, heartbeat_t, "heartbeat")

enum class MessageKind {
#define OBM_KIND(kind, type, name) kind,
  OBM_MESSAGE_TYPES(OBM_KIND)
#undef OBM_KIND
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

// The big-endian double in the last 8 bytes (every reply ends with the
// participant's compute time). Not through lcm's __double_decode_array: it
// writes a double through an int64_t pointer, which -O2 may drop (seen: the
// value never arrived).
double trailingDouble(const uint8_t* data, size_t size);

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
