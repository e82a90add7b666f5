// The bus's authenticated envelope (protocol/authentication.hpp): what is
// sealed under the run's key opens, what anyone changed, forged or replayed
// does not, and an unusable key file is refused with its cause named.
#include "authentication.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "obm/errors.hpp"

namespace obm::protocol {
namespace {

BusKey keyOf(uint8_t seed) {
  BusKey key;
  for (size_t i = 0; i < key.size(); ++i) key[i] = uint8_t(seed + 7 * i);
  return key;
}

std::vector<uint8_t> payloadOf(size_t size) {
  std::vector<uint8_t> payload(size);
  for (size_t i = 0; i < size; ++i) payload[i] = uint8_t(3 * i + 1);
  return payload;
}

const std::string kChannel = "OBM_run_TO_local";

TEST(Envelope, SealedMessageOpensToItsPayload) {
  Sealer sealer(keyOf(1));
  Opener opener(keyOf(1));
  for (size_t size : {size_t(0), size_t(1), size_t(1000)}) {
    const auto payload = payloadOf(size);
    const auto sealed = sealer.seal(kChannel, payload);
    ASSERT_EQ(sealed.size(), envelope::kHeaderSize + size);
    EXPECT_EQ(opener.open(kChannel, sealed.data(), sealed.size()), Opener::Verdict::kAccepted);
    EXPECT_EQ(std::vector<uint8_t>(sealed.begin() + envelope::kHeaderSize, sealed.end()), payload);
  }
  EXPECT_EQ(opener.unauthenticated(), 0);
  EXPECT_EQ(opener.replayed(), 0);
}

TEST(Envelope, EveryFlippedBitIsRejected) {
  Sealer sealer(keyOf(1));
  Opener opener(keyOf(1));
  const auto sealed = sealer.seal(kChannel, payloadOf(40));
  long flips = 0;
  for (size_t bit = 0; bit < 8 * sealed.size(); ++bit) {
    auto altered = sealed;
    altered[bit / 8] ^= uint8_t(1u << (bit % 8));
    ASSERT_EQ(opener.open(kChannel, altered.data(), altered.size()), Opener::Verdict::kUnauthenticated)
        << "bit " << bit << " of byte " << bit / 8 << " (the payload starts at byte " << envelope::kHeaderSize << ")";
    ++flips;
  }
  EXPECT_EQ(opener.unauthenticated(), flips);
  EXPECT_EQ(opener.replayed(), 0);
  // None of them spoiled the original's sequence: it still opens.
  EXPECT_EQ(opener.open(kChannel, sealed.data(), sealed.size()), Opener::Verdict::kAccepted);
}

TEST(Envelope, TruncatedExtendedOrBareMessagesAreRejected) {
  Sealer sealer(keyOf(1));
  Opener opener(keyOf(1));
  const auto payload = payloadOf(20);
  const auto sealed = sealer.seal(kChannel, payload);
  for (size_t size : {size_t(0), size_t(4), envelope::kHeaderSize - 1, envelope::kHeaderSize, sealed.size() - 1})
    EXPECT_EQ(opener.open(kChannel, sealed.data(), size), Opener::Verdict::kUnauthenticated) << size << " bytes";
  auto extended = sealed;
  extended.push_back(0);
  EXPECT_EQ(opener.open(kChannel, extended.data(), extended.size()), Opener::Verdict::kUnauthenticated);
  // The payload alone, as a sender without the envelope would send it.
  EXPECT_EQ(opener.open(kChannel, payload.data(), payload.size()), Opener::Verdict::kUnauthenticated);
  EXPECT_EQ(opener.unauthenticated(), 7);
}

TEST(Envelope, AnotherChannelIsRejected) {
  Sealer sealer(keyOf(1));
  Opener opener(keyOf(1));
  const auto sealed = sealer.seal(kChannel, payloadOf(20));
  EXPECT_EQ(opener.open("OBM_run_TO_nonlocal", sealed.data(), sealed.size()), Opener::Verdict::kUnauthenticated);
  EXPECT_EQ(opener.open(kChannel + "X", sealed.data(), sealed.size()), Opener::Verdict::kUnauthenticated);
  EXPECT_EQ(opener.open(kChannel, sealed.data(), sealed.size()), Opener::Verdict::kAccepted);
}

TEST(Envelope, WrongKeyIsRejected) {
  Sealer stranger(keyOf(2));
  Opener opener(keyOf(1));
  for (int i = 0; i < 3; ++i) {
    const auto forged = stranger.seal(kChannel, payloadOf(20));
    EXPECT_EQ(opener.open(kChannel, forged.data(), forged.size()), Opener::Verdict::kUnauthenticated);
  }
  EXPECT_EQ(opener.unauthenticated(), 3);
  // A key that differs in one bit is another key.
  BusKey near = keyOf(1);
  near[31] ^= 1;
  Sealer near_stranger(near);
  const auto forged = near_stranger.seal(kChannel, payloadOf(20));
  EXPECT_EQ(opener.open(kChannel, forged.data(), forged.size()), Opener::Verdict::kUnauthenticated);
}

TEST(Envelope, ReplayIsRejected) {
  Sealer sealer(keyOf(1));
  Opener opener(keyOf(1));
  const auto first = sealer.seal(kChannel, payloadOf(20));
  const auto second = sealer.seal(kChannel, payloadOf(20));
  EXPECT_EQ(opener.open(kChannel, first.data(), first.size()), Opener::Verdict::kAccepted);
  EXPECT_EQ(opener.open(kChannel, first.data(), first.size()), Opener::Verdict::kReplayed);
  EXPECT_EQ(opener.open(kChannel, second.data(), second.size()), Opener::Verdict::kAccepted);
  EXPECT_EQ(opener.open(kChannel, second.data(), second.size()), Opener::Verdict::kReplayed);
  // An older message after a newer one is a replay too.
  EXPECT_EQ(opener.open(kChannel, first.data(), first.size()), Opener::Verdict::kReplayed);
  EXPECT_EQ(opener.replayed(), 3);
  EXPECT_EQ(opener.unauthenticated(), 0);
}

TEST(Envelope, SequenceRunsAcrossChannels) {
  Sealer sealer(keyOf(1));
  Opener opener(keyOf(1));
  const auto on_a = sealer.seal("OBM_run_A", payloadOf(5));
  const auto on_b = sealer.seal("OBM_run_B", payloadOf(5));
  EXPECT_EQ(opener.open("OBM_run_B", on_b.data(), on_b.size()), Opener::Verdict::kAccepted);
  EXPECT_EQ(opener.open("OBM_run_A", on_a.data(), on_a.size()), Opener::Verdict::kReplayed);
}

TEST(Envelope, FirstMessageOfASenderOpensAtAnySequence) {
  // A receiver that joins late, or missed the first messages, hears a sender
  // first at some sequence well above 1.
  Sealer sealer(keyOf(1));
  std::vector<uint8_t> fifth;
  for (int i = 0; i < 5; ++i) fifth = sealer.seal(kChannel, payloadOf(8));
  Opener opener(keyOf(1));
  EXPECT_EQ(opener.open(kChannel, fifth.data(), fifth.size()), Opener::Verdict::kAccepted);
}

TEST(Envelope, RestartedSenderIsANewSender) {
  // A process started again (same program, same role) seals under a fresh
  // random identity, so its sequence may start over at 1.
  Opener opener(keyOf(1));
  {
    Sealer before(keyOf(1));
    for (int i = 0; i < 10; ++i) {
      const auto sealed = before.seal(kChannel, payloadOf(8));
      ASSERT_EQ(opener.open(kChannel, sealed.data(), sealed.size()), Opener::Verdict::kAccepted);
    }
  }
  Sealer after(keyOf(1));
  const auto sealed = after.seal(kChannel, payloadOf(8));
  EXPECT_EQ(opener.open(kChannel, sealed.data(), sealed.size()), Opener::Verdict::kAccepted);
  // Two senders interleaved: each is judged by its own last sequence.
  Sealer other(keyOf(1));
  EXPECT_NE(other.sender(), after.sender());
  const auto a = after.seal(kChannel, payloadOf(8));
  const auto b = other.seal(kChannel, payloadOf(8));
  EXPECT_EQ(opener.open(kChannel, b.data(), b.size()), Opener::Verdict::kAccepted);
  EXPECT_EQ(opener.open(kChannel, a.data(), a.size()), Opener::Verdict::kAccepted);
  EXPECT_EQ(opener.replayed(), 0);
}

// ---- the key file ---------------------------------------------------------

class KeyFile : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/obm-key-test-XXXXXX";
    ASSERT_NE(::mkdtemp(pattern), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }

  std::string write(const std::string& name, size_t size, mode_t mode) {
    const std::string path = folder_ + "/" + name;
    std::ofstream(path, std::ios::binary) << std::string(size, 'k');
    ::chmod(path.c_str(), mode);
    return path;
  }

  // The message of the ConfigError that reading `path` throws.
  static std::string errorReading(const std::string& path) {
    try {
      readBusKeyFile(path);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "(no error)";
  }

  std::string folder_;
};

TEST_F(KeyFile, GoodFileIsRead) {
  const std::string path = write("bus.key", kBusKeySize, 0600);
  const BusKey key = readBusKeyFile(path);
  for (uint8_t byte : key) EXPECT_EQ(byte, 'k');
  // The owner alone may read it (0400) as well.
  ::chmod(path.c_str(), 0400);
  EXPECT_NO_THROW(readBusKeyFile(path));
}

TEST_F(KeyFile, MissingFileIsNamed) {
  const std::string path = folder_ + "/absent.key";
  const std::string error = errorReading(path);
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find("No such file or directory"), std::string::npos) << error;
  EXPECT_NE(error.find("scripts/obm"), std::string::npos) << error;
}

TEST_F(KeyFile, FolderIsNotAKey) {
  const std::string error = errorReading(folder_);
  EXPECT_NE(error.find("is not a regular file"), std::string::npos) << error;
}

TEST_F(KeyFile, WrongSizeIsNamed) {
  for (size_t size : {size_t(0), kBusKeySize - 1, kBusKeySize + 1}) {
    const std::string path = write("size" + std::to_string(size) + ".key", size, 0600);
    const std::string error = errorReading(path);
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_NE(error.find("holds " + std::to_string(size) + " bytes, not the 32"), std::string::npos) << error;
  }
}

TEST_F(KeyFile, TooOpenPermissionsAreNamed) {
  for (mode_t mode : {mode_t(0644), mode_t(0640), mode_t(0604), mode_t(0602), mode_t(0666)}) {
    const std::string path = write("open.key", kBusKeySize, mode);
    const std::string error = errorReading(path);
    char octal[8];
    std::snprintf(octal, sizeof octal, "%04o", unsigned(mode));
    EXPECT_NE(error.find(std::string("has mode ") + octal), std::string::npos) << error;
    EXPECT_NE(error.find("0600"), std::string::npos) << error;
  }
}

TEST_F(KeyFile, UnreadableFileIsNamed) {
  if (::geteuid() == 0) GTEST_SKIP() << "root reads a file of mode 0200 all the same";
  const std::string path = write("unreadable.key", kBusKeySize, 0200);
  const std::string error = errorReading(path);
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find("Permission denied"), std::string::npos) << error;
}

TEST_F(KeyFile, UnsetVariableSaysWhatSetsIt) {
  const char* saved = std::getenv(kBusKeyVariable);
  const std::string restore = saved ? saved : "";
  ::unsetenv(kBusKeyVariable);
  std::string error = "(no error)";
  try {
    readBusKeyFromEnvironment();
  } catch (const ConfigError& e) {
    error = e.what();
  }
  if (saved) ::setenv(kBusKeyVariable, restore.c_str(), 1);
  EXPECT_NE(error.find("OBM_BUS_KEY_FILE is not set"), std::string::npos) << error;
  EXPECT_NE(error.find("scripts/obm"), std::string::npos) << error;
}

TEST_F(KeyFile, VariableNamesTheFile) {
  const std::string path = write("bus.key", kBusKeySize, 0600);
  ::setenv(kBusKeyVariable, path.c_str(), 1);
  EXPECT_NO_THROW(readBusKeyFromEnvironment());
  ::setenv(kBusKeyVariable, (folder_ + "/absent.key").c_str(), 1);
  EXPECT_THROW(readBusKeyFromEnvironment(), ConfigError);
  ::unsetenv(kBusKeyVariable);
}

}  // namespace
}  // namespace obm::protocol
