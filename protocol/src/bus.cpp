#include "bus.hpp"

#include <chrono>
#include <cctype>
#include <cmath>
#include <cstdlib>

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::protocol {

std::string defaultLcmUrl() {
  if (const char* url = std::getenv("OBM_LCM_URL"); url && *url) return url;
  return "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=16777216";
}

std::string refusedByTheBus(const Transport& bus) {
  std::string text;
  if (bus.unauthenticated() > 0)
    text += "; " + std::to_string(bus.unauthenticated()) +
            " messages failed authentication (sent under another bus key than this run's, or altered)";
  if (bus.replayed() > 0) text += "; " + std::to_string(bus.replayed()) + " replayed messages refused";
  return text;
}

TransportFactory lcmTransport(const TransportOptions& options) {
  const std::string url = options.lcm_url.empty() ? defaultLcmUrl() : options.lcm_url;
  const double drop_probability = options.drop_probability;
  // Read once, when the program starts: a missing key stops it before it joins the bus.
  const auto key = std::make_shared<const BusKey>(readBusKeyFromEnvironment());
  return [url, drop_probability, key](uint64_t seed) -> std::unique_ptr<Transport> {
    return std::make_unique<Bus>(url, drop_probability, seed, *key);
  };
}

namespace {

// The multicast ttl an LCM URL asks for; -1 when it names none.
int multicastTtl(const std::string& url) {
  const auto at = url.find("ttl=");
  if (at == std::string::npos || !std::isdigit(static_cast<unsigned char>(url[at + 4]))) return -1;
  return std::atoi(url.c_str() + at + 4);
}

// A bus across hosts on one link (docs/parallel.md) needs ttl=1, and
// must be asked for: OBM_MULTI_HOST=1 in every program's environment.
bool multiHostAllowed() {
  const char* value = std::getenv("OBM_MULTI_HOST");
  return value && std::string(value) == "1";
}

}  // namespace

Bus::Bus(const std::string& url, double drop_probability, uint64_t seed, const BusKey& key)
    : lcm_(url), drop_probability_(drop_probability), random_(seed), sealer_(key), opener_(key) {
  if (url.rfind("udpm", 0) == 0) {
    const int ttl = multicastTtl(url);
    if (ttl == 1 && !multiHostAllowed())
      throw ProtocolError("LCM URL '" + url + "' has ttl=1, which lets the bus leave this host: set OBM_MULTI_HOST=1 "
                          "for a bus across hosts on one link, or use ttl=0");
    if (ttl != 0 && ttl != 1)
      throw ProtocolError("LCM URL '" + url + "' lacks ttl=0: multicast must never leave this host "
                          "(ttl=1 with OBM_MULTI_HOST=1 for a bus across hosts on one link)");
  }
  if (!lcm_.good())
    throw ProtocolError("cannot start LCM on '" + url +
                        "' (is this process inside the private bus namespace, with a multicast "
                        "route on lo? use scripts/obm)");
}

Bus::~Bus() {
  stop_ = true;
  if (receiver_.joinable()) receiver_.join();
}

void Bus::onMessage(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
  const auto* data = static_cast<const uint8_t*>(buffer->data);
  const auto verdict = opener_.open(channel, data, buffer->data_size);
  if (verdict != Opener::Verdict::kAccepted) {
    // The first of each kind is logged; the rest are counted (a hostile
    // neighbour may send thousands).
    const bool replay = verdict == Opener::Verdict::kReplayed;
    if ((replay ? opener_.replayed() : opener_.unauthenticated()) == 1)
      obm::log::warning() << "dropped a message on " << channel
                          << (replay ? ": it replays an earlier one (its sequence number is not above the last "
                                       "accepted from its sender)"
                                     : ": it failed authentication (not sealed under this run's bus key, or "
                                       "altered on the way)")
                          << "; further ones are counted, not logged";
    return;
  }
  arrivals_.push(channel, std::vector<uint8_t>(data + envelope::kHeaderSize, data + buffer->data_size));
}

void Bus::receive() {
  while (!stop_) {
    if (lcm_.handleTimeout(50) < 0) {
      arrivals_.fail();
      return;
    }
  }
}

void Bus::subscribe(const std::string& channel, Handler handler) {
  if (receiver_.joinable()) throw ProtocolError("Bus::subscribe after the receiver started");
  handlers_[channel] = std::move(handler);
  // LCM takes a regex; our channel names hold only letters, digits and '_'.
  if (!lcm_.subscribe(channel, &Bus::onMessage, this))
    throw ProtocolError("cannot subscribe to LCM channel " + channel);
}

void Bus::publish(const std::string& channel, const std::vector<uint8_t>& bytes) {
  if (dropThisOne()) return;
  std::lock_guard lock(publish_mutex_);
  const std::vector<uint8_t> sealed = sealer_.seal(channel, bytes);
  if (lcm_.publish(channel, sealed.data(), static_cast<unsigned>(sealed.size())) != 0)
    throw ProtocolError("LCM failed to publish on " + channel);
}

bool Bus::poll(double seconds) {
  if (!receiver_.joinable() && !handlers_.empty()) receiver_ = std::thread([this] { receive(); });
  std::optional<Arrival> arrival = arrivals_.take(seconds);
  if (arrivals_.failed()) throw ProtocolError("LCM failed while receiving");
  if (!arrival) return false;
  current_arrival_ = arrival->arrived;
  dispatch(handlers_, *arrival);
  return true;
}

bool Bus::dropThisOne() {
  if (drop_probability_ <= 0) return false;
  std::lock_guard lock(mutex_);
  if (std::uniform_real_distribution<double>(0, 1)(random_) < drop_probability_) {
    ++dropped_;
    return true;
  }
  return false;
}

}  // namespace obm::protocol
