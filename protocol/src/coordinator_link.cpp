#include "obm/coordinator_link.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <tuple>
#include <iomanip>
#include <sstream>
#include <string_view>

#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"
#include "bus.hpp"
#include "calls.hpp"
#include "heartbeat.hpp"
#include "wire.hpp"

namespace obm::protocol {
namespace {

using Clock = std::chrono::steady_clock;
using sdk::Role;

// Deadlines and retry intervals are measured from these.
double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::optional<Role> roleFromName(const std::string& name) {
  if (name == "nonlocal") return Role::kNonlocal;
  if (name == "local") return Role::kLocal;
  return std::nullopt;
}

// A request is what the schema names one ("..._request_t"): the coordinator
// sends those and expects their replies.
bool isRequest(MessageKind kind) { return std::string_view(kindName(kind)).ends_with(" request"); }

// A peer's error message becomes the same kind of exception here.
[[noreturn]] void rethrowPeerError(const std::string& who, const obm_lcm::error_t& error) {
  std::string text = who + " failed: " + error.message;
  if (error.kind == "config") throw ConfigError(text);
  if (error.kind == "protocol") throw ProtocolError(text);
  if (error.kind == "timeout") throw TimeoutError(text);
  if (error.kind == "numerical") throw NumericalError(text);
  throw Error(text);
}

}  // namespace

std::string CoordinatorLink::roleName(Role role) {
  return role == Role::kNonlocal ? "nonlocal" : "local";
}

struct CoordinatorLink::Impl {
  TransportOptions options;
  Channels channels;
  std::unique_ptr<Transport> transport;
  Transport& bus;
  HeartbeatThread heartbeat;
  TransportStats stats;
  int64_t seq = 0;

  std::map<Role, PeerInfo> peers;
  // Hellos from another process than the accepted one, per role: how often
  // each was heard. One sighting may be a corrupted copy on a noisy bus; a
  // second process repeats its hello like the first.
  std::map<Role, std::map<std::string, int>> rivals;
  std::map<Role, Clock::time_point> last_heard;
  std::map<Role, std::string> last_rejection;
  // Seconds from the first send to the reply, per role, reply kind and
  // request size (a batch of 32 vectors takes longer than one), of the last
  // clean exchange: how long the next such request should take.
  std::map<std::tuple<Role, MessageKind, size_t>, double> round_trip;
  std::map<Role, std::string> peer_state;  // from heartbeats: setup, ready, done

  // The request in flight per role and its reply once it arrived.
  struct Pending {
    MessageKind reply_kind;
    int64_t seq;
    std::vector<uint8_t> bytes;
    Clock::time_point sent;
    Clock::time_point first_sent;
    double wait = 0;        // s after `sent` before the next resend
    bool acked = false;     // the participant said it has the request
    double acked_after = -1;  // s from the first send to the acknowledgement
    long resends = 0;
    std::optional<std::vector<uint8_t>> reply = std::nullopt;
    double compute_seconds = 0;  // as the participant reports it
  };
  std::map<Role, Pending> pending;
  bool handshake_done = false;  // every wanted participant said hello
  const bool trace = std::getenv("OBM_TRACE") != nullptr;  // one line per exchange

  Impl(TransportOptions o, const TransportFactory& factory)
      : options(std::move(o)),
        channels{options.run_id},
        transport(factory(std::hash<std::string>{}("coordinator" + options.run_id))),
        bus(*transport),
        heartbeat(factory, channels.coordinator(), options.run_id, "coordinator", options.heartbeat_timeout / 10) {}

  std::string who(Role role) const {
    auto it = peers.find(role);
    std::string name = it != peers.end() ? " '" + it->second.name + "'" : "";
    return "the " + CoordinatorLink::roleName(role) + " participant" + name;
  }

  void reject(std::optional<Role> role, const std::string& reason) {
    ++stats.rejected;
    obm::log::info() << "rejected a message: " << reason;
    if (role) last_rejection[*role] = reason;
  }

  // Checks run id and version; false (and logged) when the message must be ignored.
  bool acceptHeader(std::optional<Role> role, const obm_lcm::header_t& header, const char* what) {
    if (header.run_id != options.run_id) {
      reject(role, std::string(what) + " carries run id '" + header.run_id + "', this run is '" +
                       options.run_id + "'");
      return false;
    }
    if (header.protocol_version != kProtocolVersion) {
      std::string text = (role ? who(*role) : "a participant") + " speaks protocol version " +
                         std::to_string(header.protocol_version) + "; this coordinator speaks " +
                         std::to_string(kProtocolVersion);
      // Versions are settled by the handshake; afterwards another version can
      // only be a corrupt or foreign message (robust.bus_noise): rejected.
      if (!handshake_done) throw ProtocolError(text);
      reject(role, std::string(what) + ": " + text);
      return false;
    }
    if (role) last_heard[*role] = bus.arrivalOfCurrentMessage();
    return true;
  }

  // A set of points a hello announces (the overlap cloud, the control
  // sites): 3 finite coordinates and one positive weight per point.
  static void checkPointSet(const std::string& who, const std::string& what, int32_t count,
                            int32_t coordinate_count, const std::vector<double>& coordinates,
                            const std::vector<double>& weights) {
    if (coordinate_count != 3 * count)
      throw ProtocolError(who + " sends " + std::to_string(coordinate_count) + " coordinates for " +
                          std::to_string(count) + " points of its " + what);
    for (const auto& bad : {checkFinite(coordinates, "coordinates"), checkFinite(weights, "weights")})
      if (!bad.empty()) throw ProtocolError(who + ": " + what + ": " + bad);
    for (size_t i = 0; i < weights.size(); ++i)
      if (!(weights[i] > 0))
        throw ProtocolError(who + ": " + what + ": weight " + std::to_string(i) + " is not positive");
  }

  // "'fe_solver' (pid 4711 on host, instance 3f2a...)": enough to find the process.
  static std::string processOf(const std::string& program, int64_t pid, const std::string& host, int64_t instance) {
    std::ostringstream text;
    text << "'" << program << "' (pid " << pid << " on " << host << ", instance " << std::hex
         << static_cast<uint64_t>(instance) << ")";
    return text.str();
  }

  void onHello(const uint8_t* data, size_t size, const std::vector<Role>& wanted) {
    auto kind = kindOf(data, size);
    if (kind == MessageKind::kError) {
      obm_lcm::error_t error;
      try {
        error = decode<obm_lcm::error_t>(data, size);
      } catch (const MalformedMessage& e) {
        return reject(std::nullopt, e.what());
      }
      if (!acceptHeader(std::nullopt, error.header, "error")) return;
      const auto role = roleFromName(error.header.sender);
      rethrowPeerError(role ? who(*role) : "participant '" + error.header.sender + "'", error);
    }
    if (kind != MessageKind::kHello) return reject(std::nullopt, "unknown message on the hello channel");
    obm_lcm::hello_t hello;
    try {
      hello = decode<obm_lcm::hello_t>(data, size);
    } catch (const MalformedMessage& e) {
      return reject(std::nullopt, e.what());
    }
    auto role = roleFromName(hello.role);
    if (!role) return reject(std::nullopt, "hello with unknown role '" + hello.role + "'");
    if (!acceptHeader(role, hello.header, "hello")) return;
    if (auto accepted = peers.find(*role); accepted != peers.end()) {
      const PeerInfo& first = accepted->second;
      if (hello.instance_id == first.instance_id) return;  // a repeated hello
      const std::string second = processOf(hello.program, hello.pid, hello.host, hello.instance_id);
      if (handshake_done) return reject(role, "a hello from " + second + " as the " + hello.role + " participant, after the set-up");
      if (++rivals[*role][second] < 2) return reject(role, "a hello from " + second + " for the " + hello.role + " role, which " + first.process + " holds");
      throw ConfigError("two participants claim the " + hello.role + " role: " + first.process + " and " + second +
                        "; start one process per role, with --role nonlocal and --role local");
    }
    // A hello after the handshake (a late repeat, or a corrupt copy) changes nothing.
    if (handshake_done) return;
    bool is_wanted = false;
    for (Role r : wanted) is_wanted = is_wanted || r == *role;
    if (!is_wanted)
      throw ProtocolError("a " + hello.role + " participant '" + hello.name +
                          "' said hello, but this scene runs no " + hello.role + " model");
    const std::string name = "the " + hello.role + " participant '" + hello.name + "'";
    if (hello.control_count <= 0)
      throw ProtocolError(name + " announces " + std::to_string(hello.control_count) + " controls");
    if (*role == Role::kNonlocal) {
      if (hello.overlap_count <= 0) throw ProtocolError(name + " announces an empty overlap cloud");
      checkPointSet(name, "overlap cloud", hello.overlap_count, hello.coordinate_count, hello.coordinates,
                    hello.weights);
    } else if (hello.overlap_count != 0) {
      throw ProtocolError(name + " announces an overlap cloud; only the nonlocal side does");
    }
    if (hello.control_site_count != 0) {
      if (3 * hello.control_site_count != hello.control_count)
        throw ProtocolError(name + " announces " + std::to_string(hello.control_site_count) + " control sites for " +
                            std::to_string(hello.control_count) + " controls (one site per 3 controls)");
      checkPointSet(name, "control sites", hello.control_site_count, hello.control_coordinate_count,
                    hello.control_coordinates, hello.control_measures);
    } else if (hello.control_coordinate_count != 0) {
      throw ProtocolError(name + " sends control site coordinates but announces no control sites");
    }
    PeerInfo info{*role,
                  hello.name,
                  hello.version,
                  static_cast<size_t>(hello.control_count),
                  hello.has_adjoint != 0,
                  {hello.coordinates, hello.weights},
                  {hello.control_coordinates, hello.control_measures},
                  hello.can_evaluate != 0 && hello.control_site_count > 0,
                  hello.instance_id,
                  processOf(hello.program, hello.pid, hello.host, hello.instance_id)};
    peers[*role] = info;
    obm::log::info() << name << " (version " << hello.version << ", " << info.process << ") joined with "
                     << hello.control_count << " controls" << (hello.has_adjoint ? "" : ", without adjoint")
                     << (info.can_evaluate ? ", evaluates its field at points" : "")
                     << (*role == Role::kNonlocal ? ", " + std::to_string(hello.overlap_count) + " overlap points" : "");
  }

  // A message of type T from `role`, decoded and its header accepted; none
  // when it is malformed or not for this run (then rejected).
  template <class T>
  std::optional<T> accepted(Role role, const uint8_t* data, size_t size, const char* what) {
    T message;
    try {
      message = decode<T>(data, size);
    } catch (const MalformedMessage& e) {
      reject(role, e.what());
      return std::nullopt;
    }
    if (!acceptHeader(role, message.header, what)) return std::nullopt;
    return message;
  }

  void onReply(Role role, const uint8_t* data, size_t size) {
    auto kind = kindOf(data, size);
    if (!kind) return reject(role, "a message of unknown type from " + who(role));
    if (*kind == MessageKind::kHeartbeat) {
      if (auto beat = accepted<obm_lcm::heartbeat_t>(role, data, size, "heartbeat")) peer_state[role] = beat->state;
      return;
    }
    if (*kind == MessageKind::kError) {
      if (auto error = accepted<obm_lcm::error_t>(role, data, size, "error")) rethrowPeerError(who(role), *error);
      return;
    }
    auto it = pending.find(role);
    if (*kind == MessageKind::kAck) {
      const auto ack = accepted<obm_lcm::ack_t>(role, data, size, "acknowledgement");
      if (!ack) return;
      if (it != pending.end() && it->second.seq == ack->received_seq && !it->second.acked) {
        it->second.acked = true;
        it->second.acked_after = secondsSince(it->second.first_sent);
        ++stats.acknowledged;
        // Received: from now on only a lost reply can delay it; wait for the
        // work it needs (its kind's last round trip) before asking again.
        it->second.wait = afterAckWait(role, it->second.reply_kind, it->second.bytes.size());
        it->second.sent = Clock::now();
      }
      return;
    }
    if (*kind == MessageKind::kHello || *kind == MessageKind::kHeartbeat || isRequest(*kind))
      return reject(role, std::string("a ") + kindName(*kind) + " on the reply channel of " + who(role));
    ReplyHead head;
    try {
      head = decodeReplyHead(*kind, data, size);
    } catch (const MalformedMessage& e) {
      return reject(role, std::string(e.what()) + " from " + who(role));
    }
    if (!acceptHeader(role, head.header, kindName(*kind))) return;
    const int64_t request_seq = head.request_seq;
    if (it == pending.end() || it->second.reply_kind != *kind || it->second.seq != request_seq ||
        it->second.reply) {
      ++stats.duplicate_replies;  // a late answer to a retried request
      return;
    }
    it->second.reply = std::vector<uint8_t>(data, data + size);
    // Every reply ends with the participant's compute time (schema).
    if (const double seconds = trailingDouble(data, size); std::isfinite(seconds) && seconds >= 0)
      it->second.compute_seconds = seconds;
    // A round trip measured across retries includes lost messages: letting it
    // raise the estimate makes the retry interval grow with every loss (seen
    // at 30% loss: 10 s per exchange after 40 evaluations). Only a clean
    // exchange may raise it; any exchange may lower it.
    const double measured = secondsSince(it->second.first_sent);
    const auto key = std::make_tuple(role, *kind, it->second.bytes.size());
    auto rtt = round_trip.find(key);
    if (rtt == round_trip.end() || it->second.resends == 0) round_trip[key] = measured;
    else rtt->second = std::min(rtt->second, measured);
  }

  void subscribeAll(const std::vector<Role>& wanted) {
    bus.subscribe(channels.hello(), [this, wanted](const std::string&, const uint8_t* d, size_t n) {
      onHello(d, n, wanted);
    });
    for (Role role : wanted)
      bus.subscribe(channels.fromPeer(roleName(role)),
                    [this, role](const std::string&, const uint8_t* d, size_t n) { onReply(role, d, n); });
  }

  // After the acknowledgement the request is being worked on: ask again
  // only when twice the time this kind of request took last time has
  // passed (the reply may have been lost), and less often each time.
  double afterAckWait(Role role, MessageKind reply_kind, size_t request_bytes) const {
    auto it = round_trip.find({role, reply_kind, request_bytes});
    return it == round_trip.end() ? options.retry_interval
                                  : std::max(options.first_retry, 2 * it->second);
  }

  void checkAlive(Role role) {
    double silent = secondsSince(last_heard[role]);
    if (silent > options.heartbeat_timeout) {
      std::string text = who(role) + " has been silent for " + std::to_string(silent) +
                         " s (heartbeat timeout " + std::to_string(options.heartbeat_timeout) +
                         " s): it died, hangs without heartbeats, or cannot reach the bus";
      if (last_rejection.count(role)) text += "; last rejected message: " + last_rejection[role];
      throw TimeoutError(text + refusedByTheBus(bus));
    }
  }

  // Sends one request per role and waits until every reply came. A request
  // not acknowledged within first_retry is sent again, then after twice that,
  // and so on up to retry_interval: a lost request costs milliseconds.
  std::map<Role, std::vector<uint8_t>> exchange(
      const std::map<Role, std::pair<MessageKind, std::vector<uint8_t>>>& requests,
      const std::map<Role, int64_t>& seqs) {
    pending.clear();
    // Heartbeats that arrived while the coordinator itself was computing (a
    // QR of minutes in method = least_squares) are still queued: hear them
    // before judging anyone silent.
    while (bus.poll(0)) {
    }
    const Stopwatch exchange_time;
    for (const auto& [role, request] : requests) {
      Pending p{request.first, seqs.at(role), request.second, Clock::now(), Clock::now(),
                options.first_retry};
      bus.publish(channels.toPeer(roleName(role)), p.bytes);
      ++stats.requests;
      pending.emplace(role, std::move(p));
    }
    while (true) {
      bool all_answered = true;
      for (auto& [role, p] : pending) {
        if (p.reply) continue;
        all_answered = false;
        checkAlive(role);
        if (secondsSince(p.first_sent) > options.request_timeout)
          throw TimeoutError(who(role) + " did not answer a request within " +
                             std::to_string(options.request_timeout) + " s (request timeout)");
        if (secondsSince(p.sent) > p.wait) {
          bus.publish(channels.toPeer(roleName(role)), p.bytes);
          p.sent = Clock::now();
          p.wait = p.acked ? 2 * p.wait : std::min(2 * p.wait, options.retry_interval);
          ++p.resends;
          ++stats.retries;
        }
      }
      if (all_answered) break;
      bus.poll(0.002);
    }
    const double wall = exchange_time.seconds();
    double compute = 0;
    bool resent = false;
    for (const auto& [role, p] : pending) {
      compute = std::max(compute, p.compute_seconds);
      resent = resent || p.resends > 0;
      (role == Role::kNonlocal ? stats.nonlocal_compute_seconds : stats.local_compute_seconds) += p.compute_seconds;
    }
    // One line per exchange: debugging detail, or asked for with OBM_TRACE.
    for (const auto& [role, p] : pending)
      obm::log::Line(trace ? obm::log::Level::kInfo : obm::log::Level::kDebug)
          << "trace: " << kindName(p.reply_kind) << " from the " << roleName(role) << " side: " << p.bytes.size()
          << " bytes out, exchange " << std::fixed << std::setprecision(2) << wall * 1e3 << " ms, compute "
          << p.compute_seconds * 1e3 << " ms, acknowledged after " << p.acked_after * 1e3 << " ms, " << p.resends
          << " resends";
    stats.exchange_seconds += wall;
    stats.messaging_seconds += std::max(0.0, wall - compute);
    if (resent) stats.retry_wait_seconds += std::max(0.0, wall - compute);
    std::map<Role, std::vector<uint8_t>> replies;
    for (auto& [role, p] : pending) replies[role] = std::move(*p.reply);
    pending.clear();
    return replies;
  }
  // One call to every role of `arguments` at once (protocol/calls.hpp): the
  // requests filled from each role's argument, the replies checked.
  template <class Request, class Argument>
  std::map<Role, typename calls::ReplyTo<Request>::type> call(const std::map<Role, Argument>& arguments) {
    using Reply = typename calls::ReplyTo<Request>::type;
    std::map<Role, std::pair<MessageKind, std::vector<uint8_t>>> requests;
    std::map<Role, int64_t> seqs;
    for (const auto& [role, argument] : arguments) {
      Request request;
      request.header = makeHeader(options.run_id, ++seq, "coordinator");
      calls::fill(request, addressee(role), argument);
      requests[role] = {KindOf<Reply>::value, encode(request)};
      seqs[role] = request.header.seq;
    }
    std::map<Role, Reply> replies;
    for (auto& [role, bytes] : exchange(requests, seqs)) {
      auto reply = decode<Reply>(bytes.data(), bytes.size());
      calls::check(reply, addressee(role), arguments.at(role));
      replies[role] = std::move(reply);
    }
    return replies;
  }

  calls::Addressee addressee(Role role) const {
    const auto nonlocal = peers.find(Role::kNonlocal);
    return {peers.at(role), who(role), nonlocal == peers.end() ? 0 : 3 * nonlocal->second.cloud.size()};
  }
};

CoordinatorLink::CoordinatorLink(TransportOptions options) {
  if (options.lcm_url.empty()) options.lcm_url = defaultLcmUrl();
  const TransportFactory factory = lcmTransport(options);
  impl_ = std::make_unique<Impl>(std::move(options), factory);
}

CoordinatorLink::CoordinatorLink(TransportOptions options, const TransportFactory& transport)
    : impl_(std::make_unique<Impl>(std::move(options), transport)) {}

CoordinatorLink::~CoordinatorLink() = default;

std::map<Role, PeerInfo> CoordinatorLink::awaitParticipants(const std::vector<Role>& roles) {
  Impl& s = *impl_;
  s.subscribeAll(roles);
  auto started = Clock::now();
  auto last_report = started;
  while (s.peers.size() < roles.size()) {
    s.bus.poll(0.05);
    if (secondsSince(last_report) > s.options.setup_report_interval) {
      // Say whom we still wait for: a missing or misconfigured participant
      // is visible long before the set-up timeout.
      last_report = Clock::now();
      for (Role r : roles) {
        if (s.peers.count(r)) continue;
        auto state = s.peer_state.find(r);
        obm::log::info() << "still waiting for the " << roleName(r) << " participant after "
                         << static_cast<long>(secondsSince(started)) << " s of the " << s.options.setup_timeout
                         << " s set-up timeout ("
                         << (state == s.peer_state.end() ? "nothing heard from it yet"
                                                         : "its heartbeats say '" + state->second + "', no hello yet")
                         << ")" << refusedByTheBus(s.bus);
      }
    }
    if (secondsSince(started) > s.options.setup_timeout) {
      std::string missing;
      for (Role r : roles)
        if (!s.peers.count(r)) missing += (missing.empty() ? "" : ", ") + roleName(r);
      std::string text = "no hello from the " + missing + " participant within " +
                         std::to_string(s.options.setup_timeout) + " s (setup timeout)";
      for (Role r : roles)
        if (s.last_rejection.count(r)) text += "; last rejected message: " + s.last_rejection[r];
      throw TimeoutError(text + refusedByTheBus(s.bus));
    }
  }
  s.handshake_done = true;
  return s.peers;
}

void CoordinatorLink::setup(const std::vector<Role>& roles, const sdk::OverlapCloud& cloud) {
  std::map<Role, sdk::OverlapCloud> clouds;
  for (Role role : roles) clouds[role] = role == Role::kLocal ? cloud : sdk::OverlapCloud{};
  impl_->call<obm_lcm::setup_request_t>(clouds);
}

std::map<Role, sdk::ForwardResult> CoordinatorLink::forward(const PerRole& controls) {
  Batch batch;
  for (const auto& [role, values] : controls) batch[role] = {values};
  std::map<Role, sdk::ForwardResult> results;
  for (auto& [role, reply] : impl_->call<obm_lcm::forward_request_t>(batch)) {
    sdk::ForwardResult result;
    result.overlap_values = std::move(reply.values);
    for (size_t i = 0; i < reply.diagnostic_names.size(); ++i)
      result.diagnostics.emplace_back(reply.diagnostic_names[i], reply.diagnostic_values[i]);
    results[role] = std::move(result);
  }
  return results;
}

CoordinatorLink::Batch CoordinatorLink::forwardBatch(const Batch& controls) {
  Batch values;
  for (auto& [role, reply] : impl_->call<obm_lcm::forward_request_t>(controls)) {
    const size_t per_vector = reply.values.size() / controls.at(role).size();
    for (size_t v = 0; v < controls.at(role).size(); ++v)
      values[role].emplace_back(reply.values.begin() + static_cast<long>(v * per_vector),
                                reply.values.begin() + static_cast<long>((v + 1) * per_vector));
  }
  return values;
}

PerRole CoordinatorLink::evaluate(const PerRole& points) {
  PerRole fields;
  for (auto& [role, reply] : impl_->call<obm_lcm::evaluate_request_t>(points))
    fields[role] = std::move(reply.field_values);
  return fields;
}

PerRole CoordinatorLink::adjoint(const PerRole& seeds) {
  Batch batch;
  for (const auto& [role, seed] : seeds) batch[role] = {seed};
  PerRole gradients;
  for (auto& [role, reply] : impl_->call<obm_lcm::adjoint_request_t>(batch)) gradients[role] = std::move(reply.gradient);
  return gradients;
}

void CoordinatorLink::finalize(const PerRole& controls) {
  for (auto& [role, reply] : impl_->call<obm_lcm::finalize_request_t>(controls))
    obm::log::info() << impl_->who(role) << " wrote its outputs to " << reply.outputs;
}

std::map<Role, double> CoordinatorLink::setSolveTolerance(const std::map<Role, double>& tolerances) {
  std::map<Role, double> applied;
  for (auto& [role, reply] : impl_->call<obm_lcm::accuracy_request_t>(tolerances))
    applied[role] = reply.applied_tolerance;
  return applied;
}

void CoordinatorLink::announceDone() {
  Impl& s = *impl_;
  s.heartbeat.setState("done");
  // Stay on the bus until every participant confirmed (or went quiet), so
  // that a lost "done" heartbeat cannot leave one waiting for its timeout.
  auto started = Clock::now();
  auto all_done = [&] {
    for (const auto& [role, info] : s.peers) {
      bool quiet = secondsSince(s.last_heard[role]) > 3 * s.options.heartbeat_timeout / 10;
      if (s.peer_state[role] != "done" && !quiet) return false;
    }
    return true;
  };
  while (!all_done() && secondsSince(started) < s.options.heartbeat_timeout) s.bus.poll(0.02);
}

void CoordinatorLink::abort(const std::string& reason) {
  Impl& s = *impl_;
  obm_lcm::error_t error;
  error.header = makeHeader(s.options.run_id, ++s.seq, "coordinator");
  error.kind = "other";
  error.message = reason;
  try {
    for (int i = 0; i < 3; ++i) s.bus.publish(s.channels.coordinator(), encode(error));
  } catch (...) {
    // The participants will notice the silence through the heartbeat timeout.
  }
}

TransportStats CoordinatorLink::stats() const {
  TransportStats stats = impl_->stats;
  stats.dropped = impl_->bus.dropped();
  stats.unauthenticated = impl_->bus.unauthenticated();
  stats.replayed = impl_->bus.replayed();
  return stats;
}

}  // namespace obm::protocol
