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

#include "obm/errors.hpp"
#include "obm_message_table.hpp"  // OBM_MESSAGE_TYPES and every lcm-gen type

namespace obm::protocol {

inline constexpr int32_t kProtocolVersion = 4;

// Every message type, once, from the schema: OBM_MESSAGE_TYPES(X) lists
// X(kind, lcm-gen type, name in messages, fields as obm_messages.lcm declares
// them), generated at build time (protocol/cmake/message_table.cmake). The
// decoder's bounds check walks the fields. A new message is its struct in
// the schema and the code that sends and answers it.

enum class MessageKind {
#define OBM_KIND(kind, type, name, fields) kind,
  OBM_MESSAGE_TYPES(OBM_KIND)
#undef OBM_KIND
};

// The kind of an lcm-gen type: KindOf<obm_lcm::ack_t>::value == MessageKind::kAck
// (a type outside the table does not compile).
template <class Message>
struct KindOf;
#define OBM_KIND_OF(kind_, type, name, fields)                   \
  template <>                                                    \
  struct KindOf<obm_lcm::type> {                                 \
    static constexpr MessageKind value = MessageKind::kind_;     \
  };
OBM_MESSAGE_TYPES(OBM_KIND_OF)
#undef OBM_KIND_OF

const char* kindName(MessageKind kind);

// The table's field declarations of `kind` ("header_t header; string role; ...").
const char* fieldsOf(MessageKind kind);

// A message that is not a well-formed encoding of what it claims to be
// (truncated, a count beyond its bytes, an unknown fingerprint): dropped with
// its reason and counted, never fatal, since the bus may carry noise.
class MalformedMessage : public ProtocolError {
 public:
  using ProtocolError::ProtocolError;
};

// The kind of an encoded message from its fingerprint, or nullopt.
std::optional<MessageKind> kindOf(const void* data, size_t size);

// Empty when `data` is a well-formed encoding of `kind`, else the reason.
std::string checkLayout(MessageKind kind, const void* data, size_t size);

// Decodes after checkLayout(); throws MalformedMessage with the reason.
template <class Message>
Message decode(const void* data, size_t size);

template <class Message>
std::vector<uint8_t> encode(const Message& message) {
  std::vector<uint8_t> bytes(static_cast<size_t>(message.getEncodedSize()));
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// The header and the sequence number a reply answers: every reply starts
// with them (header_t header; int64_t request_seq;). Throws MalformedMessage.
struct ReplyHead {
  obm_lcm::header_t header;
  int64_t request_seq = 0;
};
ReplyHead decodeReplyHead(MessageKind kind, const uint8_t* data, size_t size);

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
