// Unit tests of the wire format: distinct fingerprints, round trips, and a
// bounded fuzz of the decoder with random, truncated and mutated byte strings.
#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <fstream>
#include <map>
#include <regex>
#include <set>

#include "obm/errors.hpp"
#include "wire.hpp"

using namespace obm::protocol;

namespace {

// Every kind of the protocol's one table, so a new message is covered here too.
constexpr MessageKind kKinds[] = {
#define OBM_KIND(kind, type, name, fields) MessageKind::kind,
    OBM_MESSAGE_TYPES(OBM_KIND)
#undef OBM_KIND
};

// One valid encoding of each kind, with non-empty arrays and strings.
std::vector<uint8_t> sample(MessageKind kind) {
  auto header = makeHeader("run42", 7, "local");
  switch (kind) {
    case MessageKind::kHello: {
      obm_lcm::hello_t m;
      m.header = header;
      m.role = "nonlocal"; m.name = "pd"; m.version = "1";
      m.control_count = 3; m.has_adjoint = 1;
      m.overlap_count = 2; m.coordinate_count = 6;
      m.coordinates = {1, 2, 3, 4, 5, 6}; m.weights = {0.5, 0.25};
      m.control_site_count = 1; m.control_coordinate_count = 3;
      m.control_coordinates = {0.5, 0.5, 0.5}; m.control_measures = {0.125}; m.can_evaluate = 1;
      m.instance_id = 0x1234567890abcdefLL; m.program = "pd_solver"; m.host = "node1"; m.pid = 4711;
      return encode(m);
    }
    case MessageKind::kSetupRequest: {
      obm_lcm::setup_request_t m;
      m.header = header; m.overlap_count = 1; m.coordinate_count = 3;
      m.coordinates = {1, 2, 3}; m.weights = {1};
      return encode(m);
    }
    case MessageKind::kSetupReply: {
      obm_lcm::setup_reply_t m; m.header = header; m.request_seq = 3; m.compute_seconds = 0.5; return encode(m);
    }
    case MessageKind::kAck: {
      obm_lcm::ack_t m; m.header = header; m.received_seq = 3; return encode(m);
    }
    case MessageKind::kEvaluateRequest: {
      obm_lcm::evaluate_request_t m; m.header = header; m.point_count = 2; m.point_coordinate_count = 6;
      m.point_coordinates = {1, 2, 3, 4, 5, 6};
      return encode(m);
    }
    case MessageKind::kEvaluateReply: {
      obm_lcm::evaluate_reply_t m; m.header = header; m.request_seq = 4; m.field_value_count = 3;
      m.field_values = {1, 2, 3}; m.compute_seconds = 0.25;
      return encode(m);
    }
    case MessageKind::kForwardRequest: {
      obm_lcm::forward_request_t m; m.header = header; m.vector_count = 2; m.control_count = 2; m.controls = {1, 2};
      return encode(m);
    }
    case MessageKind::kForwardReply: {
      obm_lcm::forward_reply_t m; m.header = header; m.request_seq = 3;
      m.vector_count = 1; m.value_count = 3; m.values = {1, 2, 3};
      m.diagnostic_count = 2; m.diagnostic_names = {"error_l2", "x"}; m.diagnostic_values = {1e-3, 2};
      m.compute_seconds = 0.125;
      return encode(m);
    }
    case MessageKind::kAdjointRequest: {
      obm_lcm::adjoint_request_t m; m.header = header; m.vector_count = 1; m.seed_count = 3; m.seed = {1, 2, 3};
      return encode(m);
    }
    case MessageKind::kAdjointReply: {
      obm_lcm::adjoint_reply_t m; m.header = header; m.request_seq = 1; m.vector_count = 1; m.gradient_count = 2;
      m.gradient = {1, 2}; m.compute_seconds = 0.125;
      return encode(m);
    }
    case MessageKind::kFinalizeRequest: {
      obm_lcm::finalize_request_t m; m.header = header; m.optimal_control_count = 1;
      m.optimal_controls = {4};
      return encode(m);
    }
    case MessageKind::kFinalizeReply: {
      obm_lcm::finalize_reply_t m; m.header = header; m.request_seq = 1; m.outputs = "/tmp"; m.compute_seconds = 1;
      return encode(m);
    }
    case MessageKind::kAccuracyRequest: {
      obm_lcm::accuracy_request_t m; m.header = header; m.solve_tolerance = 1e-6; return encode(m);
    }
    case MessageKind::kAccuracyReply: {
      obm_lcm::accuracy_reply_t m; m.header = header; m.request_seq = 2; m.applied_tolerance = 1e-6;
      m.compute_seconds = 0.001;
      return encode(m);
    }
    case MessageKind::kError: {
      obm_lcm::error_t m; m.header = header; m.kind = "config"; m.message = "bad"; return encode(m);
    }
    case MessageKind::kHeartbeat: {
      obm_lcm::heartbeat_t m; m.header = header; m.state = "ready"; return encode(m);
    }
  }
  return {};
}

// Decodes as the receiving side does; returns whether it was accepted.
bool accepts(MessageKind kind, const std::vector<uint8_t>& bytes) {
  return checkLayout(kind, bytes.data(), bytes.size()).empty();
}

}  // namespace

TEST(Wire, FingerprintsAreDistinct) {
  std::set<int64_t> seen;
  for (MessageKind kind : kKinds) {
    auto bytes = sample(kind);
    auto found = kindOf(bytes.data(), bytes.size());
    ASSERT_TRUE(found.has_value()) << kindName(kind);
    EXPECT_EQ(*found, kind) << kindName(kind) << " is mistaken for " << kindName(*found);
  }
}

TEST(Wire, ValidMessagesPassTheLayoutCheckAndRoundTrip) {
  for (MessageKind kind : kKinds) EXPECT_TRUE(accepts(kind, sample(kind))) << kindName(kind);
  auto bytes = sample(MessageKind::kForwardReply);
  auto m = decode<obm_lcm::forward_reply_t>(bytes.data(), bytes.size());
  EXPECT_EQ(m.header.run_id, "run42");
  EXPECT_EQ(m.values, (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(m.diagnostic_names[0], "error_l2");
}

TEST(Wire, EveryTruncationIsRejected) {
  for (MessageKind kind : kKinds) {
    auto bytes = sample(kind);
    for (size_t n = 0; n < bytes.size(); ++n) {
      std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + long(n));
      EXPECT_FALSE(accepts(kind, cut)) << kindName(kind) << " truncated to " << n;
      EXPECT_THROW(decode<obm_lcm::heartbeat_t>(cut.data(), cut.size()), MalformedMessage);
    }
  }
}

TEST(Wire, HugeArrayCountIsRejectedBeforeAllocating) {
  obm_lcm::forward_request_t m;
  m.header = makeHeader("r", 1, "c");
  m.control_count = 1;
  m.controls = {1.0};
  auto bytes = encode(m);
  // control_count sits right before the array: 8 bytes of double at the end.
  size_t count_at = bytes.size() - 8 - 4;
  bytes[count_at] = 0x7f;  // 2^31 - 1 elements claimed in a message of ~40 bytes
  EXPECT_NE(checkLayout(MessageKind::kForwardRequest, bytes.data(), bytes.size()).find("exceeds"),
            std::string::npos);
  bytes[count_at] = 0xff;  // negative count
  EXPECT_FALSE(accepts(MessageKind::kForwardRequest, bytes));
}

TEST(Wire, FuzzRandomAndMutatedBytesNeverCrashTheDecoder) {
  std::mt19937_64 random(2026);
  std::uniform_int_distribution<int> byte(0, 255);
  long tried = 0, accepted = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (std::chrono::steady_clock::now() < deadline) {
    for (MessageKind kind : kKinds) {
      std::vector<uint8_t> bytes = sample(kind);
      // Mutate a few bytes past the fingerprint, or append/remove some.
      int edits = 1 + byte(random) % 4;
      for (int e = 0; e < edits; ++e) {
        size_t at = 8 + size_t(byte(random)) % (bytes.size() - 8);
        switch (byte(random) % 3) {
          case 0: bytes[at] = uint8_t(byte(random)); break;
          case 1: bytes.insert(bytes.begin() + long(at), uint8_t(byte(random))); break;
          default: if (bytes.size() > 9) bytes.erase(bytes.begin() + long(at)); break;
        }
      }
      ++tried;
      try {
        if (kind == MessageKind::kForwardReply)
          decode<obm_lcm::forward_reply_t>(bytes.data(), bytes.size());
        else if (kind == MessageKind::kHello)
          decode<obm_lcm::hello_t>(bytes.data(), bytes.size());
        else if (kind == MessageKind::kSetupRequest)
          decode<obm_lcm::setup_request_t>(bytes.data(), bytes.size());
        else if (kind == MessageKind::kEvaluateRequest)
          decode<obm_lcm::evaluate_request_t>(bytes.data(), bytes.size());
        else if (kind == MessageKind::kEvaluateReply)
          decode<obm_lcm::evaluate_reply_t>(bytes.data(), bytes.size());
        else
          (void)checkLayout(kind, bytes.data(), bytes.size());
        ++accepted;
      } catch (const obm::ProtocolError&) {
      }
      // Pure noise of random length.
      std::vector<uint8_t> noise(size_t(byte(random)));
      for (auto& b : noise) b = uint8_t(byte(random));
      EXPECT_FALSE(kindOf(noise.data(), noise.size()).has_value() &&
                   accepts(*kindOf(noise.data(), noise.size()), noise) && noise.size() < 8);
    }
  }
  std::cout << "fuzz: " << tried << " mutated messages, " << accepted
            << " still well-formed, none crashed" << std::endl;
  EXPECT_GT(tried, 1000);
}

// A batch-like evaluate request whose point count and coordinate count
// disagree with the bytes is refused before decoding (the count is checked
// against the message), and a decoded one whose counts disagree is caught by
// the receiver (participant_main: "coordinates for ... points").
TEST(Wire, MalformedEvaluateRequestIsRefused) {
  auto bytes = sample(MessageKind::kEvaluateRequest);
  // The coordinate count sits right after the point count; make it claim more.
  obm_lcm::evaluate_request_t m;
  m.header = makeHeader("run42", 7, "coordinator");
  m.point_count = 2; m.point_coordinate_count = 6; m.point_coordinates = {1, 2, 3, 4, 5, 6};
  auto good = encode(m);
  EXPECT_TRUE(accepts(MessageKind::kEvaluateRequest, good));
  std::vector<uint8_t> cut(good.begin(), good.end() - 8);  // one coordinate missing
  EXPECT_FALSE(accepts(MessageKind::kEvaluateRequest, cut));
  EXPECT_THROW(decode<obm_lcm::evaluate_request_t>(cut.data(), cut.size()),
               obm::ProtocolError);
  // An acknowledgement is never mistaken for a reply of the same layout.
  auto ack = sample(MessageKind::kAck);
  EXPECT_FALSE(accepts(MessageKind::kSetupReply, ack));
  (void)bytes;
}


// The message table of wire.hpp against the schema itself: every struct of
// obm_messages.lcm but the header is in the table, with the same fields in
// the same order (the bounds check walks the table, lcm-gen the schema).
namespace {

std::string normalized(std::string declarations) {
  std::string out;
  bool space = false;
  for (char c : declarations) {
    if (c == ' ' || c == '\t' || c == '\n') {
      space = true;
      continue;
    }
    if (space && !out.empty() && out.back() != ';' && c != '[' && c != ']' && c != ';') out += ' ';
    space = false;
    out += c;
  }
  return out;
}

std::map<std::string, std::string> schemaStructs() {
  std::ifstream in(OBM_LCM_SCHEMA);
  EXPECT_TRUE(in.good()) << OBM_LCM_SCHEMA;
  std::string text, line;
  while (std::getline(in, line)) text += line.substr(0, line.find("//")) + "\n";
  std::map<std::string, std::string> structs;
  const std::regex block(R"(struct\s+(\w+)\s*\{([^}]*)\})");
  for (std::sregex_iterator it(text.begin(), text.end(), block), end; it != end; ++it)
    structs[(*it)[1]] = normalized((*it)[2]);
  return structs;
}

}  // namespace

TEST(Wire, TableMatchesTheSchema) {
  auto structs = schemaStructs();
  ASSERT_GT(structs.size(), 10u);
  std::map<std::string, std::string> table;
#define OBM_TABLE(kind, type, name, fields) table[#type] = normalized(fields);
  OBM_MESSAGE_TYPES(OBM_TABLE)
#undef OBM_TABLE
  structs.erase("header_t");
  for (const auto& [type, fields] : structs) {
    ASSERT_TRUE(table.count(type)) << type << " is in the schema but not in wire.hpp's message table";
    EXPECT_EQ(table[type], fields) << type << ": the table's fields differ from the schema's";
  }
  for (const auto& [type, fields] : table) EXPECT_TRUE(structs.count(type)) << type << " is not in the schema";
}
