#include "wire.hpp"

#include <cmath>
#include <algorithm>
#include <cstring>
#include <map>
#include <stdexcept>

#include "obm/errors.hpp"

namespace obm::protocol {
namespace {

// Field kinds of the schemas in protocol/lcm/obm_messages.lcm, in order.
enum class Field { kInt32, kInt64, kDouble, kBool, kString, kHeader, kDoubles, kStrings };
struct FieldSpec {
  Field kind;
  int count_field = -1;  // index of the int32 field that holds the array count
};

// The table's declarations ("int32_t n; double x[n];") as field specs.
std::vector<FieldSpec> parseFields(MessageKind kind, const std::string& declarations) {
  std::vector<FieldSpec> fields;
  std::vector<std::string> names;
  size_t pos = 0;
  auto bad = [&](const std::string& why) {
    return std::logic_error(std::string("wire table, ") + kindName(kind) + ": " + why);
  };
  while (true) {
    const size_t semicolon = declarations.find(';', pos);
    if (semicolon == std::string::npos) break;
    std::string declaration = declarations.substr(pos, semicolon - pos);
    pos = semicolon + 1;
    const size_t first = declaration.find_first_not_of(' ');
    declaration = declaration.substr(first);
    const size_t space = declaration.find(' ');
    const std::string type = declaration.substr(0, space);
    std::string name = declaration.substr(space + 1);
    std::string count;
    if (const size_t open = name.find('['); open != std::string::npos) {
      count = name.substr(open + 1, name.find(']') - open - 1);
      name = name.substr(0, open);
    }
    FieldSpec spec{Field::kInt32};
    if (!count.empty()) {
      auto it = std::find(names.begin(), names.end(), count);
      if (it == names.end()) throw bad("array count '" + count + "' is not an earlier field");
      spec.count_field = static_cast<int>(it - names.begin());
      if (type == "double") spec.kind = Field::kDoubles;
      else if (type == "string") spec.kind = Field::kStrings;
      else throw bad("arrays of " + type + " are not supported");
    } else if (type == "int32_t") spec.kind = Field::kInt32;
    else if (type == "int64_t") spec.kind = Field::kInt64;
    else if (type == "double") spec.kind = Field::kDouble;
    else if (type == "boolean") spec.kind = Field::kBool;
    else if (type == "string") spec.kind = Field::kString;
    else if (type == "header_t") spec.kind = Field::kHeader;
    else throw bad("unknown type " + type);
    fields.push_back(spec);
    names.push_back(name);
  }
  return fields;
}

constexpr MessageKind kAllKinds[] = {
#define OBM_KIND(kind, type, name, fields) MessageKind::kind,
    OBM_MESSAGE_TYPES(OBM_KIND)
#undef OBM_KIND
};

const std::vector<FieldSpec>& layoutOf(MessageKind kind) {
  static const auto layouts = [] {
    std::map<MessageKind, std::vector<FieldSpec>> all;
    for (MessageKind k : kAllKinds) all[k] = parseFields(k, fieldsOf(k));
    return all;
  }();
  return layouts.at(kind);
}

int64_t fingerprintOf(MessageKind kind) {
  switch (kind) {
#define OBM_HASH(kind, type, name, fields) \
  case MessageKind::kind: return obm_lcm::type::getHash();
    OBM_MESSAGE_TYPES(OBM_HASH)
#undef OBM_HASH
  }
  return 0;
}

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
#define OBM_NAME(kind, type, name, fields) \
  case MessageKind::kind: return name;
    OBM_MESSAGE_TYPES(OBM_NAME)
#undef OBM_NAME
  }
  return "unknown";
}

const char* fieldsOf(MessageKind kind) {
  switch (kind) {
#define OBM_FIELDS(kind, type, name, fields) \
  case MessageKind::kind: return fields;
    OBM_MESSAGE_TYPES(OBM_FIELDS)
#undef OBM_FIELDS
  }
  return "";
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
Message decode(const void* data, size_t size) {
  constexpr MessageKind kind = KindOf<Message>::value;
  if (std::string reason = checkLayout(kind, data, size); !reason.empty())
    throw MalformedMessage(std::string("malformed ") + kindName(kind) + ": " + reason);
  Message message;
  if (message.decode(data, 0, static_cast<int>(size)) < 0)
    throw MalformedMessage(std::string("malformed ") + kindName(kind) + ": LCM decoding failed");
  return message;
}

#define OBM_DECODE(kind, type, name, fields) template obm_lcm::type decode<obm_lcm::type>(const void*, size_t);
OBM_MESSAGE_TYPES(OBM_DECODE)
#undef OBM_DECODE

ReplyHead decodeReplyHead(MessageKind kind, const uint8_t* data, size_t size) {
  if (std::string reason = checkLayout(kind, data, size); !reason.empty())
    throw MalformedMessage(std::string("malformed ") + kindName(kind) + ": " + reason);
  const auto& fields = layoutOf(kind);
  if (fields.size() < 2 || fields[0].kind != Field::kHeader || fields[1].kind != Field::kInt64)
    throw ProtocolError(std::string("a ") + kindName(kind) + " is not a reply (no request_seq after its header)");
  ReplyHead head;
  // The header sits right after the fingerprint; its length is what it decoded.
  const int header_size = head.header._decodeNoHash(data, 8, static_cast<int>(size) - 8);
  if (header_size < 0) throw MalformedMessage(std::string("malformed ") + kindName(kind) + ": undecodable header");
  head.request_seq = static_cast<int64_t>(readBigEndian(data + 8 + header_size, 8));
  return head;
}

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
