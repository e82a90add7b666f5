#include "protocol/wire.hpp"

#include <cmath>
#include <cstring>

#include "obm/errors.hpp"

namespace obm::protocol {
namespace {

// Field kinds of the schemas in protocol/lcm/obm_messages.lcm, in order.
enum class Field { kInt32, kInt64, kDouble, kBool, kString, kHeader, kDoubles, kStrings };
struct FieldSpec {
  Field kind;
  int count_field = -1;  // index of the int32 field that holds the array count
};

std::vector<FieldSpec> layoutOf(MessageKind kind) {
  using F = Field;
  switch (kind) {
    case MessageKind::kHello:
      return {{F::kHeader}, {F::kString}, {F::kString}, {F::kString},      {F::kInt32},
              {F::kBool},   {F::kInt32},  {F::kInt32},  {F::kDoubles, 7},  {F::kDoubles, 6},
              {F::kInt32},  {F::kInt32},  {F::kDoubles, 11}, {F::kDoubles, 10}, {F::kBool}};
    case MessageKind::kSetupRequest:
      return {{F::kHeader}, {F::kInt32}, {F::kInt32}, {F::kDoubles, 2}, {F::kDoubles, 1}};
    case MessageKind::kSetupReply:
      return {{F::kHeader}, {F::kInt64}, {F::kDouble}};
    case MessageKind::kAck:
      return {{F::kHeader}, {F::kInt64}};
    case MessageKind::kForwardRequest:
    case MessageKind::kAdjointRequest:
      return {{F::kHeader}, {F::kInt32}, {F::kInt32}, {F::kDoubles, 2}};
    case MessageKind::kFinalizeRequest:
      return {{F::kHeader}, {F::kInt32}, {F::kDoubles, 1}};
    case MessageKind::kEvaluateRequest:
      return {{F::kHeader}, {F::kInt32}, {F::kInt32}, {F::kDoubles, 2}};
    case MessageKind::kForwardReply:
      return {{F::kHeader}, {F::kInt64},      {F::kInt32},      {F::kInt32}, {F::kDoubles, 3},
              {F::kInt32},  {F::kStrings, 5}, {F::kDoubles, 5}, {F::kDouble}};
    case MessageKind::kAdjointReply:
      return {{F::kHeader}, {F::kInt64}, {F::kInt32}, {F::kInt32}, {F::kDoubles, 3}, {F::kDouble}};
    case MessageKind::kEvaluateReply:
      return {{F::kHeader}, {F::kInt64}, {F::kInt32}, {F::kDoubles, 2}, {F::kDouble}};
    case MessageKind::kFinalizeReply:
      return {{F::kHeader}, {F::kInt64}, {F::kString}, {F::kDouble}};
    case MessageKind::kError:
      return {{F::kHeader}, {F::kString}, {F::kString}};
    case MessageKind::kHeartbeat:
      return {{F::kHeader}, {F::kString}};
  }
  return {};
}

int64_t fingerprintOf(MessageKind kind) {
  switch (kind) {
#define OBM_HASH(kind, type, name) \
  case MessageKind::kind: return obm_lcm::type::getHash();
    OBM_MESSAGE_TYPES(OBM_HASH)
#undef OBM_HASH
  }
  return 0;
}

constexpr MessageKind kAllKinds[] = {
#define OBM_KIND(kind, type, name) MessageKind::kind,
    OBM_MESSAGE_TYPES(OBM_KIND)
#undef OBM_KIND
};

// Big-endian reads, as LCM encodes.
uint64_t readBigEndian(const uint8_t* p, int bytes) {
  uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | p[i];
  return value;
}

class LayoutWalker {
 public:
  LayoutWalker(const uint8_t* data, size_t size) : data_(data), size_(size), pos_(8) {}

  std::string walk(const std::vector<FieldSpec>& fields) {
    std::vector<int64_t> values(fields.size(), 0);
    for (size_t i = 0; i < fields.size(); ++i) {
      const FieldSpec& f = fields[i];
      std::string error;
      switch (f.kind) {
        case Field::kInt32: error = readInt(4, values[i]); break;
        case Field::kInt64: error = readInt(8, values[i]); break;
        case Field::kDouble: error = need(8) ? (pos_ += 8, "") : "truncated double"; break;
        case Field::kBool: error = need(1) ? (pos_ += 1, "") : "truncated boolean"; break;
        case Field::kString: error = readString(); break;
        case Field::kHeader: error = walkHeader(); break;
        case Field::kDoubles: error = skipArray(values[f.count_field], 8); break;
        case Field::kStrings: {
          int64_t count = values[f.count_field];
          if (count < 0) error = "negative array count " + std::to_string(count);
          for (int64_t k = 0; error.empty() && k < count; ++k) error = readString();
          break;
        }
      }
      if (!error.empty()) return "field " + std::to_string(i) + ": " + error;
    }
    if (pos_ != size_) return std::to_string(size_ - pos_) + " trailing bytes";
    return "";
  }

 private:
  bool need(size_t bytes) const { return size_ - pos_ >= bytes; }

  std::string readInt(int bytes, int64_t& value) {
    if (!need(static_cast<size_t>(bytes))) return "truncated integer";
    uint64_t raw = readBigEndian(data_ + pos_, bytes);
    value = bytes == 4 ? static_cast<int64_t>(static_cast<int32_t>(raw)) : static_cast<int64_t>(raw);
    pos_ += static_cast<size_t>(bytes);
    return "";
  }

  std::string readString() {
    int64_t length = 0;
    if (auto e = readInt(4, length); !e.empty()) return "string length: " + e;
    if (length < 1) return "string length " + std::to_string(length) + " < 1";
    if (!need(static_cast<size_t>(length))) return "truncated string";
    if (data_[pos_ + static_cast<size_t>(length) - 1] != 0) return "string not terminated";
    pos_ += static_cast<size_t>(length);
    return "";
  }

  std::string skipArray(int64_t count, size_t element_size) {
    if (count < 0) return "negative array count " + std::to_string(count);
    if (static_cast<uint64_t>(count) > (size_ - pos_) / element_size)
      return "array count " + std::to_string(count) + " exceeds the message";
    pos_ += static_cast<size_t>(count) * element_size;
    return "";
  }

  std::string walkHeader() {
    int64_t ignored = 0;
    for (auto step : {0, 1, 2, 3}) {
      std::string error = (step == 0)   ? readInt(4, ignored)
                          : (step == 2) ? readInt(8, ignored)
                                        : readString();
      if (!error.empty()) return "header: " + error;
    }
    return "";
  }

  const uint8_t* data_;
  size_t size_;
  size_t pos_;
};

}  // namespace

const char* kindName(MessageKind kind) {
  switch (kind) {
#define OBM_NAME(kind, type, name) \
  case MessageKind::kind: return name;
    OBM_MESSAGE_TYPES(OBM_NAME)
#undef OBM_NAME
  }
  return "unknown";
}

std::optional<MessageKind> kindOf(const void* data, size_t size) {
  if (size < 8) return std::nullopt;
  int64_t fingerprint = static_cast<int64_t>(readBigEndian(static_cast<const uint8_t*>(data), 8));
  for (MessageKind kind : kAllKinds)
    if (fingerprintOf(kind) == fingerprint) return kind;
  return std::nullopt;
}

std::string checkLayout(MessageKind kind, const void* data, size_t size) {
  if (size < 8) return "shorter than a fingerprint";
  if (size > (1u << 30)) return "larger than 1 GiB";
  if (kindOf(data, size) != kind) return "fingerprint is not that of a " + std::string(kindName(kind));
  return LayoutWalker(static_cast<const uint8_t*>(data), size).walk(layoutOf(kind));
}

template <class Message>
Message decode(MessageKind kind, const void* data, size_t size) {
  if (std::string reason = checkLayout(kind, data, size); !reason.empty())
    throw ProtocolError(std::string("malformed ") + kindName(kind) + ": " + reason);
  Message message;
  if (message.decode(data, 0, static_cast<int>(size)) < 0)
    throw ProtocolError(std::string("malformed ") + kindName(kind) + ": LCM decoding failed");
  return message;
}

#define OBM_DECODE(kind, type, name) template obm_lcm::type decode(MessageKind, const void*, size_t);
OBM_MESSAGE_TYPES(OBM_DECODE)
#undef OBM_DECODE

double trailingDouble(const uint8_t* data, size_t size) {
  if (size < 16) return std::nan("");
  const uint64_t bits = readBigEndian(data + size - 8, 8);
  double value = 0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

std::string checkFinite(const std::vector<double>& values, const std::string& what) {
  for (size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i])) return what + "[" + std::to_string(i) + "] is not finite";
  return "";
}

obm_lcm::header_t makeHeader(const std::string& run_id, int64_t seq, const std::string& sender) {
  obm_lcm::header_t header;
  header.protocol_version = kProtocolVersion;
  header.run_id = run_id;
  header.seq = seq;
  header.sender = sender;
  return header;
}

}  // namespace obm::protocol
