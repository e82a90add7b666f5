#include "authentication.hpp"

#include <fcntl.h>
#include <openssl/core_names.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "obm/errors.hpp"

namespace obm::protocol {

namespace {

const std::string kWhoSetsIt =
    " (scripts/obm creates a fresh key for every run and names it in " + std::string(kBusKeyVariable) +
    "; start the programs of a run through it)";

// Closes a file descriptor on every way out.
struct FileDescriptor {
  int fd;
  ~FileDescriptor() {
    if (fd >= 0) ::close(fd);
  }
};

void putBigEndian64(uint8_t* at, uint64_t value) {
  for (int k = 0; k < 8; ++k) at[k] = uint8_t(value >> (56 - 8 * k));
}

uint64_t getBigEndian64(const uint8_t* at) {
  uint64_t value = 0;
  for (int k = 0; k < 8; ++k) value = (value << 8) | at[k];
  return value;
}

}  // namespace

BusKey readBusKeyFile(const std::string& path) {
  const std::string what = "bus key file '" + path + "'";
  FileDescriptor file{::open(path.c_str(), O_RDONLY | O_CLOEXEC)};
  if (file.fd < 0) throw ConfigError(what + ": " + std::strerror(errno) + kWhoSetsIt);
  struct stat status {};
  if (::fstat(file.fd, &status) != 0) throw ConfigError(what + ": " + std::strerror(errno));
  if (!S_ISREG(status.st_mode)) throw ConfigError(what + " is not a regular file" + kWhoSetsIt);
  // Anyone else who can read the key can sign as this run.
  if ((status.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", unsigned(status.st_mode & 07777));
    throw ConfigError(what + " has mode " + mode +
                      ": others than its owner may read or write it (it must be 0600 or stricter)");
  }
  if (status.st_size != static_cast<off_t>(kBusKeySize))
    throw ConfigError(what + " holds " + std::to_string(status.st_size) + " bytes, not the " +
                      std::to_string(kBusKeySize) + " of a key" + kWhoSetsIt);
  BusKey key{};
  size_t got = 0;
  while (got < key.size()) {
    const ssize_t n = ::read(file.fd, key.data() + got, key.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw ConfigError(what + ": " + std::strerror(errno));
    if (n == 0) throw ConfigError(what + " ended after " + std::to_string(got) + " bytes while being read");
    got += size_t(n);
  }
  return key;
}

BusKey readBusKeyFromEnvironment() {
  const char* path = std::getenv(kBusKeyVariable);
  if (!path || !*path)
    throw ConfigError(std::string("no bus key: ") + kBusKeyVariable + " is not set" + kWhoSetsIt);
  return readBusKeyFile(path);
}

// An HMAC-SHA256 context keyed once; each MAC works on a copy of it, so
// that several threads may compute MACs at the same time.
struct Mac::Keyed {
  EVP_MAC* mac = nullptr;
  EVP_MAC_CTX* context = nullptr;
  ~Keyed() {
    EVP_MAC_CTX_free(context);
    EVP_MAC_free(mac);
  }
};

Mac::Mac(const BusKey& key) : keyed_(std::make_unique<Keyed>()) {
  keyed_->mac = EVP_MAC_fetch(nullptr, "HMAC", nullptr);
  if (!keyed_->mac) throw Error("OpenSSL offers no HMAC");
  keyed_->context = EVP_MAC_CTX_new(keyed_->mac);
  char digest[] = "SHA256";
  const OSSL_PARAM parameters[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_DIGEST, digest, 0),
                                   OSSL_PARAM_construct_end()};
  if (!keyed_->context || EVP_MAC_init(keyed_->context, key.data(), key.size(), parameters) != 1)
    throw Error("OpenSSL cannot set up HMAC-SHA256");
}

Mac::~Mac() = default;

std::array<uint8_t, envelope::kMacSize> Mac::of(const std::string& channel, const uint8_t* head,
                                                const uint8_t* payload, size_t payload_size) const {
  std::unique_ptr<EVP_MAC_CTX, decltype(&EVP_MAC_CTX_free)> context(EVP_MAC_CTX_dup(keyed_->context),
                                                                     &EVP_MAC_CTX_free);
  uint8_t channel_length[4];
  const auto length = static_cast<uint32_t>(channel.size());
  for (int k = 0; k < 4; ++k) channel_length[k] = uint8_t(length >> (24 - 8 * k));
  std::array<uint8_t, envelope::kMacSize> mac{};
  size_t mac_size = 0;
  if (!context || EVP_MAC_update(context.get(), channel_length, sizeof channel_length) != 1 ||
      EVP_MAC_update(context.get(), reinterpret_cast<const uint8_t*>(channel.data()), channel.size()) != 1 ||
      EVP_MAC_update(context.get(), head, envelope::kMacAt) != 1 ||
      EVP_MAC_update(context.get(), payload, payload_size) != 1 ||
      EVP_MAC_final(context.get(), mac.data(), &mac_size, mac.size()) != 1 || mac_size != mac.size())
    throw Error("OpenSSL failed to compute an HMAC-SHA256");
  return mac;
}

Sealer::Sealer(const BusKey& key) : mac_(key) {
  if (RAND_bytes(sender_.data(), static_cast<int>(sender_.size())) != 1)
    throw Error("OpenSSL's random generator cannot give a sender identity");
}

std::vector<uint8_t> Sealer::seal(const std::string& channel, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> bytes(envelope::kHeaderSize + payload.size());
  std::memcpy(bytes.data(), envelope::kMagic.data(), envelope::kMagic.size());
  std::memcpy(bytes.data() + envelope::kMagic.size(), sender_.data(), sender_.size());
  {
    std::lock_guard lock(mutex_);
    putBigEndian64(bytes.data() + envelope::kSequenceAt, ++last_sequence_);
  }
  if (!payload.empty()) std::memcpy(bytes.data() + envelope::kHeaderSize, payload.data(), payload.size());
  const auto mac = mac_.of(channel, bytes.data(), bytes.data() + envelope::kHeaderSize, payload.size());
  std::memcpy(bytes.data() + envelope::kMacAt, mac.data(), mac.size());
  return bytes;
}

Opener::Opener(const BusKey& key) : mac_(key) {}

Opener::Verdict Opener::open(const std::string& channel, const uint8_t* data, size_t size) {
  if (size < envelope::kHeaderSize ||
      std::memcmp(data, envelope::kMagic.data(), envelope::kMagic.size()) != 0) {
    ++unauthenticated_;
    return Verdict::kUnauthenticated;
  }
  const auto mac = mac_.of(channel, data, data + envelope::kHeaderSize, size - envelope::kHeaderSize);
  if (CRYPTO_memcmp(mac.data(), data + envelope::kMacAt, mac.size()) != 0) {
    ++unauthenticated_;
    return Verdict::kUnauthenticated;
  }
  SenderId sender;
  std::memcpy(sender.data(), data + envelope::kMagic.size(), sender.size());
  const uint64_t sequence = getBigEndian64(data + envelope::kSequenceAt);
  std::lock_guard lock(mutex_);
  auto [last, first_from_sender] = last_accepted_.try_emplace(sender, sequence);
  if (!first_from_sender) {
    if (sequence <= last->second) {
      ++replayed_;
      return Verdict::kReplayed;
    }
    last->second = sequence;
  }
  return Verdict::kAccepted;
}

}  // namespace obm::protocol
