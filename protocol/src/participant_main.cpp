// The participant side of the protocol: participantMain() (the command line
// every participant shares) and the server that answers the coordinator.
// A solver implements obm::sdk::Participant; everything here is messages.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include "obm/cli.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/participant.hpp"
#include "obm/timing.hpp"
#include "obm/transport.hpp"
#include "bus.hpp"
#include "heartbeat.hpp"
#include "participant_server.hpp"
#include "wire.hpp"

namespace obm::sdk {

std::vector<double> Participant::adjoint(const std::vector<double>&) {
  throw ProtocolError("this participant announced no adjoint, yet one was requested");
}

std::vector<ForwardResult> Participant::forwardBatch(const std::vector<std::vector<double>>& controls) {
  std::vector<ForwardResult> results;
  for (const auto& c : controls) results.push_back(forward(c));
  return results;
}

std::vector<std::vector<double>> Participant::adjointBatch(const std::vector<std::vector<double>>& seeds) {
  std::vector<std::vector<double>> results;
  for (const auto& seed : seeds) results.push_back(adjoint(seed));
  return results;
}

std::vector<double> Participant::evaluate(const std::vector<double>&) {
  throw ProtocolError("this participant cannot evaluate its field at points (can_evaluate = false), yet it was asked to");
}

namespace {

using protocol::MessageKind;
using Clock = std::chrono::steady_clock;

// Deadlines (hellos, heartbeat and set-up timeouts) are measured from these.
double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string errorKind(const std::exception& e) {
  if (dynamic_cast<const ConfigError*>(&e)) return "config";
  if (dynamic_cast<const ProtocolError*>(&e)) return "protocol";
  if (dynamic_cast<const TimeoutError*>(&e)) return "timeout";
  if (dynamic_cast<const NumericalError*>(&e)) return "numerical";
  return "other";
}

}  // namespace

const char* roleName(Role role) { return role == Role::kNonlocal ? "nonlocal" : "local"; }

Identity Identity::ofThisProcess(const std::string& program) {
  Identity identity;
  identity.program = program;
  std::random_device entropy;
  identity.instance_id = static_cast<int64_t>((static_cast<uint64_t>(entropy()) << 32) ^ entropy());
  char host[256] = {};
  identity.host = gethostname(host, sizeof host - 1) == 0 ? host : "unknown host";
  identity.pid = static_cast<int64_t>(getpid());
  return identity;
}

Server::Server(Participant& participant, const Description& description, const ServeSettings& settings,
               protocol::Transport& bus, protocol::HeartbeatThread& heartbeat)
    : description_(description),
      settings_(settings),
      bus_(bus),
      heartbeat_(heartbeat),
      channels_{settings.transport.run_id},
      role_(roleName(description.role)),
      state_{participant, description, settings.run_dir},
      trace_(std::getenv("OBM_TRACE") != nullptr) {
  bus_.subscribe(channels_.toPeer(role_),
                 [this](const std::string&, const uint8_t* d, size_t n) { onRequest(d, n); });
  bus_.subscribe(channels_.coordinator(),
                 [this](const std::string&, const uint8_t* d, size_t n) { onCoordinator(d, n); });
}

int Server::run() {
  heartbeat_.setState("ready");
  const auto& transport = settings_.transport;
  auto started = Clock::now();
  auto last_hello = Clock::time_point{};
  last_coordinator_ = Clock::now();
  while (!done_) {
    if (!state_.accepted && secondsSince(last_hello) > transport.retry_interval) {
      sendHello();
      last_hello = Clock::now();
    }
    bus_.poll(0.05);
    // The coordinator's heartbeats that arrived while a request was computed
    // are queued behind it: hear them before judging it silent, or a solve
    // longer than heartbeat_timeout would end the run.
    while (bus_.poll(0)) {
    }
    const double silent = secondsSince(last_coordinator_);
    if (silent > transport.heartbeat_timeout)
      throw TimeoutError("the coordinator has been silent for " + std::to_string(silent) +
                         " s (heartbeat timeout " + std::to_string(transport.heartbeat_timeout) + " s): exiting" +
                         protocol::refusedByTheBus(bus_));
    if (!state_.accepted && secondsSince(started) > transport.setup_timeout)
      throw TimeoutError("no coordinator accepted this participant");
  }
  heartbeat_.setState("done");
  return 0;
}

// Every outgoing header; the fault switches exist for the failure tests.
obm_lcm::header_t Server::header() {
  auto h = protocol::makeHeader(settings_.transport.run_id, ++seq_, role_);
  if (settings_.fault_protocol_version) h.protocol_version = settings_.fault_protocol_version;
  if (!settings_.fault_run_id.empty()) h.run_id = settings_.fault_run_id;
  return h;
}

void Server::log(const std::string& text) { obm::log::info() << text; }

void Server::reject(const std::string& reason) {
  ++stats_.rejected;
  log("rejected: " + reason);
}

void Server::sendHello() {
  obm_lcm::hello_t hello;
  hello.header = header();
  hello.role = role_;
  hello.name = description_.name;
  hello.version = description_.version;
  hello.control_count = static_cast<int32_t>(description_.control_count);
  hello.has_adjoint = description_.has_adjoint;
  hello.overlap_count = static_cast<int32_t>(description_.cloud.size());
  hello.coordinates = description_.cloud.coordinates;
  hello.coordinate_count = static_cast<int32_t>(hello.coordinates.size());
  hello.weights = description_.cloud.weights;
  hello.control_coordinates = description_.control_sites.coordinates;
  hello.control_coordinate_count = static_cast<int32_t>(hello.control_coordinates.size());
  hello.control_measures = description_.control_sites.weights;
  hello.control_site_count = static_cast<int32_t>(hello.control_measures.size());
  hello.can_evaluate = description_.can_evaluate;
  hello.instance_id = settings_.identity.instance_id;
  hello.program = settings_.identity.program;
  hello.host = settings_.identity.host;
  hello.pid = settings_.identity.pid;
  bus_.publish(channels_.hello(), protocol::encode(hello));
}

// Header checks shared by every incoming message. Returns false to ignore it.
bool Server::acceptHeader(const obm_lcm::header_t& header, const char* what) {
  const auto& run_id = settings_.transport.run_id;
  if (header.run_id != run_id) {
    reject(std::string("a ") + what + " from run '" + header.run_id + "' (this run is '" + run_id + "')");
    return false;
  }
  if (header.protocol_version != protocol::kProtocolVersion) {
    std::string text = std::string("the coordinator speaks protocol version ") +
                       std::to_string(header.protocol_version) + ", this participant " +
                       std::to_string(protocol::kProtocolVersion);
    // The version is settled by the handshake; afterwards another version
    // can only be a corrupt or foreign message: rejected, not fatal.
    if (!state_.accepted) throw ProtocolError(text);
    reject(std::string("a ") + what + ": " + text);
    return false;
  }
  last_coordinator_ = Clock::now();
  return true;
}

void Server::onCoordinator(const uint8_t* data, size_t size) {
  auto kind = protocol::kindOf(data, size);
  try {
    if (kind == MessageKind::kHeartbeat) {
      auto beat = protocol::decode<obm_lcm::heartbeat_t>(data, size);
      if (acceptHeader(beat.header, "heartbeat") && beat.state == "done" && state_.finalized) done_ = true;
    } else if (kind == MessageKind::kError) {
      auto error = protocol::decode<obm_lcm::error_t>(data, size);
      if (acceptHeader(error.header, "error")) throw StoppedByPeer("the coordinator stopped the run: " + error.message);
    } else {
      reject("a message of unknown type on the coordinator channel");
    }
  } catch (const protocol::MalformedMessage& e) {
    reject(e.what());
  }
}

void Server::onRequest(const uint8_t* data, size_t size) {
  auto kind = protocol::kindOf(data, size);
  // One line per request: debugging detail, or asked for with OBM_TRACE.
  obm::log::Line(trace_ ? obm::log::Level::kInfo : obm::log::Level::kDebug)
      << "received " << (kind ? protocol::kindName(*kind) : "unknown") << ", " << size << " bytes";
  if (!kind) return reject("a message of unknown type");
  std::vector<uint8_t> reply;
  try {
    reply = answer(*kind, data, size);
  } catch (const protocol::MalformedMessage& e) {
    // Dropped with its reason; the coordinator will send the request again.
    return reject(e.what());
  } catch (const protocol::calls::InvalidRequest& e) {
    // After the handshake the coordinator checks every size itself: a request
    // that fails our checks is corrupt or foreign (robust.bus_noise), not the run's.
    if (state_.accepted) return reject(e.what());
    throw;
  }
  if (reply.empty()) return;  // ignored, or answered again from the cache
  remember(seq_of_last_request_, reply);
  bus_.publish(channels_.fromPeer(role_), reply);
}

// The encoded reply to one request; empty when there is nothing (more) to send.
std::vector<uint8_t> Server::answer(MessageKind kind, const uint8_t* data, size_t size) {
#define OBM_ANSWER_CALL(stem, ...)                                                 \
  if (kind == protocol::KindOf<obm_lcm::stem##_request_t>::value)                  \
    return answerCall<obm_lcm::stem##_request_t>(data, size);
  OBM_PARTICIPANT_CALLS(OBM_ANSWER_CALL)
#undef OBM_ANSWER_CALL
  reject(std::string("an unexpected ") + protocol::kindName(kind));
  return {};
}

// What every call's answer shares around the call's own (protocol/calls.cpp).
template <class Request>
std::vector<uint8_t> Server::answerCall(const uint8_t* data, size_t size) {
  const auto request = protocol::decode<Request>(data, size);
  if (!acceptHeader(request.header, protocol::kindName(protocol::KindOf<Request>::value))) return {};
  if (replayed(request.header.seq)) return {};
  const Stopwatch compute;
  auto reply = protocol::calls::answer(state_, request);
  reply.header = header();
  reply.request_seq = request.header.seq;
  reply.compute_seconds = compute.seconds();
  ++stats_.computed;
  return protocol::encode(reply);
}

// Acknowledges the request at once (so that the coordinator stops resending
// it), then: true when it was answered before and the cached reply has been
// sent again.
bool Server::replayed(int64_t request_seq) {
  obm_lcm::ack_t ack;
  ack.header = header();
  ack.received_seq = request_seq;
  bus_.publish(channels_.fromPeer(role_), protocol::encode(ack));
  seq_of_last_request_ = request_seq;
  for (const auto& [seq, bytes] : cache_) {
    if (seq == request_seq) {
      bus_.publish(channels_.fromPeer(role_), bytes);
      ++stats_.replayed;
      return true;
    }
  }
  return false;
}

void Server::remember(int64_t request_seq, const std::vector<uint8_t>& reply) {
  cache_.emplace_back(request_seq, reply);
  while (cache_.size() > 4) cache_.pop_front();
}

namespace {

struct CommandLine {
  std::string command;
  std::filesystem::path scene;
  std::optional<Role> role;  // required for serve
  RunContext context;
  ServeSettings serve;
  std::filesystem::path write_cloud, read_cloud;  // check: --write-overlap-cloud, --overlap-cloud
};

cli::Parser participantCommandLine(const std::string& program) {
  cli::Parser parser(program, program + " check SCENE [--role nonlocal|local] [--write-overlap-cloud FILE | "
                                  "--overlap-cloud FILE]\n       " + program +
                                  " serve SCENE --role nonlocal|local [options]\n"
                                  "  check  validate the scene and build what a run builds up to its solves "
                                  "(no bus); exit 0 when valid\n"
                                  "  serve  take part in a coupled run on the bus (scripts/obm run starts it)\n"
                                  "exit status: 0 done, 2 scene or command line refused, 3 protocol, 4 timeout, "
                                  "5 numerical, 6 stopped by a failing peer, 1 other");
  parser.command("check", {"SCENE"}).command("serve", {"SCENE"});
  parser.choice("--role", {"nonlocal", "local"}, std::nullopt, "the side of the coupling this process plays")
      .requiredFor({"serve"});
  parser.text("--run-dir", "DIR", ".", "where outputs and the resolved scene go");
  cli::addLogLevelOption(parser);
  parser.text("--write-overlap-cloud", "FILE", "", "nonlocal role: write the overlap cloud a run would announce")
      .onlyFor({"check"});
  parser.text("--overlap-cloud", "FILE", "", "local role: take that cloud as a run's set-up would (all located)")
      .onlyFor({"check"});
  parser.text("--run-id", "ID", "run", "the run's id (channels are namespaced by it)").onlyFor({"serve"});
  parser.text("--lcm-url", "URL", "", "the bus (default: the private bus, ttl=0)").onlyFor({"serve"});
  const protocol::TransportOptions defaults;
  parser.number("--heartbeat-timeout", "S", defaults.heartbeat_timeout, "seconds of silence after which a peer is dead")
      .range(0, std::nullopt).onlyFor({"serve"});
  parser.number("--retry-interval", "S", defaults.retry_interval, "seconds between hellos").range(0, std::nullopt)
      .onlyFor({"serve"});
  parser.number("--drop-probability", "P", defaults.drop_probability, "fault injection: fraction of messages lost")
      .range(0, 1).onlyFor({"serve"});
  // Fault injection for the failure tests (not in the usage text).
  parser.integer("--fault-protocol-version", "N", 0).range(0, std::nullopt).onlyFor({"serve"});
  parser.text("--fault-run-id", "ID", "").onlyFor({"serve"});
  return parser;
}

CommandLine parse(const cli::Parsed& parsed) {
  CommandLine line;
  line.command = parsed.command();
  line.scene = parsed.positional(0);
  if (parsed.has("--role")) line.role = parsed.text("--role") == "nonlocal" ? Role::kNonlocal : Role::kLocal;
  line.context.scene_file = line.scene;
  line.context.run_dir = parsed.text("--run-dir");
  line.context.check_only = line.command == "check";
  line.context.role = line.role;
  cli::applyLogLevel(parsed);
  if (line.command == "serve") {
    auto& transport = line.serve.transport;
    transport.run_id = parsed.text("--run-id");
    transport.lcm_url = parsed.text("--lcm-url");
    transport.heartbeat_timeout = parsed.number("--heartbeat-timeout");
    transport.retry_interval = parsed.number("--retry-interval");
    transport.drop_probability = parsed.number("--drop-probability");
    line.serve.fault_protocol_version = static_cast<int>(parsed.integer("--fault-protocol-version"));
    line.serve.fault_run_id = parsed.text("--fault-run-id");
    line.context.run_id = transport.run_id;
  }
  if (line.command == "check") {
    line.write_cloud = parsed.text("--write-overlap-cloud");
    line.read_cloud = parsed.text("--overlap-cloud");
    if (!line.write_cloud.empty() && !line.read_cloud.empty())
      throw ConfigError("check: give --write-overlap-cloud (nonlocal role) or --overlap-cloud (local role), not both");
  }
  line.serve.run_dir = line.context.run_dir;
  return line;
}

void checkDescription(const Description& d) {
  if (d.name.empty()) throw ConfigError("describe(): the participant has no name");
  if (d.control_count == 0) throw ConfigError("describe(): the participant announces no controls");
  if (d.role == Role::kNonlocal) {
    if (d.cloud.size() == 0) throw ConfigError("describe(): the overlap cloud is empty");
    if (d.cloud.coordinates.size() != 3 * d.cloud.size())
      throw ConfigError("describe(): the overlap cloud needs 3 coordinates per weight");
    for (double w : d.cloud.weights)
      if (!(w > 0) || !std::isfinite(w)) throw ConfigError("describe(): an overlap weight is not positive");
  }
  const auto& sites = d.control_sites;
  if (sites.size() > 0) {
    if (3 * sites.size() != d.control_count)
      throw ConfigError("describe(): " + std::to_string(sites.size()) + " control sites for " +
                        std::to_string(d.control_count) + " controls (one site per 3 controls)");
    if (sites.coordinates.size() != 3 * sites.size())
      throw ConfigError("describe(): the control sites need 3 coordinates per measure");
    for (double w : sites.weights)
      if (!(w > 0) || !std::isfinite(w)) throw ConfigError("describe(): a control site's measure is not positive");
  }
}

// serve's refusal of a participant that plays another side than it was
// started for; check makes it too, before anything is built for a run.
void requireRole(const Description& description, Role role, const std::string& program_name) {
  if (description.role != role)
    throw ConfigError(std::string("started with --role ") + roleName(role) + ", but " + program_name +
                      " describes itself as the " + roleName(description.role) + " participant of this scene");
}

// A scene of one model ([scene] mode "nonlocal" or "local") runs its solver
// standalone: it has no coupling to describe.
bool coupledScene(scene::Scene& scene) {
  if (!scene.hasSection("scene")) return true;
  auto head = scene.requireSection("scene");
  return !head.has("mode") || head.text("mode") == "coupled";
}

// check: serve's checks on what the factory built short of its solves.
void checkParticipant(Participant& participant, const CommandLine& line, const std::string& program_name) {
  Description description = participant.describe();
  checkDescription(description);
  if (line.role) requireRole(description, *line.role, program_name);
  if (!line.write_cloud.empty()) {
    if (description.role != Role::kNonlocal)
      throw ConfigError("--write-overlap-cloud: the local participant announces no overlap cloud");
    writeOverlapCloud(line.write_cloud, description.cloud);
    obm::log::info() << "overlap cloud of " << description.cloud.size() << " points written to "
                     << line.write_cloud.string();
  }
  if (!line.read_cloud.empty()) {
    if (description.role != Role::kLocal)
      throw ConfigError("--overlap-cloud: the nonlocal participant announces the overlap cloud, it receives none");
    const OverlapCloud cloud = readOverlapCloud(line.read_cloud);
    participant.receiveOverlapCloud(cloud);
    obm::log::info() << "the overlap cloud of " << line.read_cloud.string() << " (" << cloud.size()
                     << " points) is taken as a run's set-up takes it";
  }
}

void sendFatalError(const CommandLine& line, const std::string& sender, const std::exception& e) {
  try {
    auto bus = protocol::lcmTransport(line.serve.transport)(1);
    const auto& run_id = line.serve.transport.run_id;
    obm_lcm::error_t error;
    error.header = protocol::makeHeader(run_id, 0, sender);
    error.kind = errorKind(e);
    error.message = e.what();
    // Sent a few times: the coordinator must hear it even on a lossy bus.
    for (int i = 0; i < 3; ++i) bus->publish(protocol::Channels{run_id}.hello(), protocol::encode(error));
  } catch (...) {
    // The bus itself failed: the coordinator will time out and name this participant.
  }
}

}  // namespace

std::string participantUsage(const std::string& program_name) {
  return participantCommandLine(program_name).usage();
}

void writeOverlapCloud(const std::filesystem::path& file, const OverlapCloud& cloud) {
  std::ofstream out(file);
  if (!out) throw Error("cannot write the overlap cloud to " + file.string());
  out.precision(17);
  out << "x,y,z,weight\n";
  for (size_t i = 0; i < cloud.size(); ++i)
    out << cloud.coordinates[3 * i] << "," << cloud.coordinates[3 * i + 1] << "," << cloud.coordinates[3 * i + 2]
        << "," << cloud.weights[i] << "\n";
  if (!out) throw Error("cannot write the overlap cloud to " + file.string());
}

OverlapCloud readOverlapCloud(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw ConfigError("--overlap-cloud: cannot read " + file.string());
  OverlapCloud cloud;
  std::string text;
  size_t number = 0;
  while (std::getline(in, text)) {
    ++number;
    if (number == 1 && text == "x,y,z,weight") continue;
    std::istringstream fields(text);
    double value[4];
    char comma[3];
    const bool read = fields >> value[0] >> comma[0] >> value[1] >> comma[1] >> value[2] >> comma[2] >> value[3] &&
                      comma[0] == ',' && comma[1] == ',' && comma[2] == ',' && (fields >> std::ws).eof();
    if (!read || !std::isfinite(value[0]) || !std::isfinite(value[1]) || !std::isfinite(value[2]) ||
        !(value[3] > 0) || !std::isfinite(value[3]))
      throw ConfigError(file.string() + ":" + std::to_string(number) +
                        ": expected x,y,z,weight (finite numbers, weight > 0), got '" + text + "'");
    cloud.coordinates.insert(cloud.coordinates.end(), {value[0], value[1], value[2]});
    cloud.weights.push_back(value[3]);
  }
  if (number == 0 || (number == 1 && cloud.size() == 0))
    throw ConfigError(file.string() + ": no point in the overlap cloud");
  return cloud;
}

int participantMain(int argc, char** argv, const std::string& program_name,
                    const ParticipantFactory& factory) {
  obm::log::setProgram(program_name);
  const cli::Parser parser = participantCommandLine(program_name);
  CommandLine line;
  try {
    const cli::Parsed parsed = parser.parse(argc, argv);
    if (cli::printedUsage(parser, parsed)) return 0;
    line = parse(parsed);
  } catch (const std::exception& e) {
    obm::log::error() << e.what();
    return exitCodeFor(e);
  }
  try {
    scene::Scene scene = scene::Scene::load(line.scene);
    scene.checkTopLevel();
    if (line.command == "check") {
      const bool coupled = coupledScene(scene);
      std::unique_ptr<Participant> participant = factory(scene, line.context);
      if (participant && coupled) {
        checkParticipant(*participant, line, program_name);
      } else if (!line.write_cloud.empty()) {
        // No file: the local side's check then meets no cloud (scripts/obm
        // passes it only when it was written), and a run locates it.
        obm::log::info() << "no overlap cloud written: " << program_name << "'s check "
                         << (coupled ? "builds no participant" : "is of a scene of one model");
      }
      obm::log::info() << line.scene.string() << ": scene is valid";
      return 0;
    }
    const Role role = *line.role;
    const std::string role_name = roleName(role);
    std::filesystem::create_directories(line.context.run_dir);
    line.serve.identity = Identity::ofThisProcess(program_name);
    const protocol::TransportFactory transport = protocol::lcmTransport(line.serve.transport);
    std::unique_ptr<protocol::Transport> bus = transport(std::hash<std::string>{}(program_name + line.serve.transport.run_id));
    // Heartbeats flow from before the set-up (a factorization may take
    // minutes), so that the coordinator knows this process is alive.
    protocol::HeartbeatThread heartbeat(transport, protocol::Channels{line.serve.transport.run_id}.fromPeer(role_name),
                                        line.serve.transport.run_id, role_name,
                                        line.serve.transport.heartbeat_timeout / 10);
    std::unique_ptr<Participant> participant = factory(scene, line.context);
    if (!participant) throw ConfigError("the participant factory returned nothing");
    // Two processes of one program (fe_solver on both sides) share the run
    // folder: the role keeps their resolved scenes apart.
    scene.writeResolved(line.context.run_dir / ("resolved_" + program_name + "_" + role_name + ".toml"));
    Description description = participant->describe();
    checkDescription(description);
    requireRole(description, role, program_name);
    obm::log::info() << "serving run " << line.serve.transport.run_id << " as " << role_name << " with "
                     << description.control_count << " controls" << (description.has_adjoint ? "" : ", no adjoint")
                     << " (instance " << std::hex << line.serve.identity.instance_id << std::dec << ", pid "
                     << line.serve.identity.pid << ")";
    Server server(*participant, description, line.serve, *bus, heartbeat);
    int code = server.run();
    obm::log::info() << "done (" << bus->dropped() << " messages dropped by fault injection, "
                     << server.stats().rejected << " rejected; dropped by the bus: " << bus->unauthenticated()
                     << " unauthenticated, " << bus->replayed() << " replayed)";
    return code;
  } catch (const std::exception& e) {
    obm::log::error() << e.what();
    // Sent as the role, like every message of this process: the coordinator
    // names the side that failed.
    if (line.command == "serve") sendFatalError(line, roleName(*line.role), e);
    return exitCodeFor(e);
  }
}

}  // namespace obm::sdk
