// Unit tests of the protocol's two ends against each other on an in-memory
// bus (no network): the participant's server (the SDK below
// participantMain) and the coordinator's link. Handshake, a forward request
// answered, malformed messages rejected with the typed error and counted, a
// duplicate role refused naming both processes, a repeated request answered
// from the reply cache, and the coordinator saying whom it waits for.
#include <gtest/gtest.h>

#include <atomic>
#include <exception>
#include <future>
#include <thread>

#include "obm/coordinator_link.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/participant.hpp"
#include "in_memory_participant.hpp"
#include "heartbeat.hpp"
#include "memory_transport.hpp"
#include "participant_server.hpp"
#include "wire.hpp"

using namespace obm;
using obm::sdk::Role;

namespace {

constexpr const char* kRunId = "unit";

protocol::TransportOptions fastOptions() { return obm::testing::fastTransportOptions(kRunId); }

// d = 2 ν + 1 at every overlap value (3 controls, one overlap point).
class DoublingParticipant : public sdk::Participant {
 public:
  explicit DoublingParticipant(Role role) : role_(role) {}
  sdk::Description describe() override {
    sdk::Description d;
    d.role = role_;
    d.name = "doubling";
    d.version = "1";
    d.control_count = 3;
    d.has_adjoint = true;
    if (role_ == Role::kNonlocal) d.cloud = {{0.5, 0.5, 0.5}, {1.0}};
    return d;
  }
  sdk::ForwardResult forward(const std::vector<double>& controls) override {
    ++forwards;
    sdk::ForwardResult result;
    for (double c : controls) result.overlap_values.push_back(2 * c + 1);
    result.diagnostics = {{"forwards", double(forwards.load())}};
    return result;
  }
  std::vector<double> adjoint(const std::vector<double>& seed) override {
    std::vector<double> gradient;
    for (double s : seed) gradient.push_back(2 * s);
    return gradient;
  }
  void finalize(const std::vector<double>&) override { finalized = true; }

  std::atomic<int> forwards{0};
  std::atomic<bool> finalized{false};

 private:
  Role role_;
};

// One participant process on the shared bus (tests/participants/in_memory_participant.hpp).
class ParticipantProcess : public obm::testing::InMemoryParticipant<DoublingParticipant> {
 public:
  ParticipantProcess(std::shared_ptr<protocol::MemoryBus> bus, Role role, const std::string& program, int64_t pid)
      : InMemoryParticipant(std::move(bus), kRunId, program, pid, role) {}
};

// Every reply of `kind` on `channel` published so far that answers `request_seq`.
std::vector<std::vector<uint8_t>> repliesTo(const protocol::MemoryBus& bus, const std::string& channel,
                                            protocol::MessageKind kind, int64_t request_seq) {
  std::vector<std::vector<uint8_t>> found;
  for (const auto& message : bus.published()) {
    if (message.channel != channel || protocol::kindOf(message.bytes.data(), message.bytes.size()) != kind) continue;
    if (protocol::decodeReplyHead(kind, message.bytes.data(), message.bytes.size()).request_seq == request_seq)
      found.push_back(message.bytes);
  }
  return found;
}

// Waits up to 2 s for `done`.
template <class Condition>
bool eventually(Condition done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

TEST(ProtocolLink, HandshakeForwardAdjointAndFinalize) {
  auto bus = protocol::MemoryBus::create();
  ParticipantProcess nonlocal(bus, Role::kNonlocal, "pd_like", 101);
  ParticipantProcess local(bus, Role::kLocal, "fe_like", 102);
  protocol::CoordinatorLink link(fastOptions(), bus->factory());
  const std::vector<Role> roles = {Role::kNonlocal, Role::kLocal};
  auto peers = link.awaitParticipants(roles);
  ASSERT_EQ(peers.size(), 2u);
  EXPECT_EQ(peers.at(Role::kNonlocal).name, "doubling");
  EXPECT_EQ(peers.at(Role::kNonlocal).control_count, 3u);
  EXPECT_EQ(peers.at(Role::kNonlocal).cloud.size(), 1u);
  EXPECT_EQ(peers.at(Role::kNonlocal).instance_id, nonlocal.identity().instance_id);
  EXPECT_NE(peers.at(Role::kLocal).process.find("'fe_like' (pid 102"), std::string::npos)
      << peers.at(Role::kLocal).process;

  link.setup(roles, peers.at(Role::kNonlocal).cloud);
  auto results = link.forward({{Role::kNonlocal, {1, 2, 3}}, {Role::kLocal, {0, -1, 0.5}}});
  EXPECT_EQ(results.at(Role::kNonlocal).overlap_values, (std::vector<double>{3, 5, 7}));
  EXPECT_EQ(results.at(Role::kLocal).overlap_values, (std::vector<double>{1, -1, 2}));
  ASSERT_EQ(results.at(Role::kLocal).diagnostics.size(), 1u);
  EXPECT_EQ(results.at(Role::kLocal).diagnostics[0].first, "forwards");
  auto gradients = link.adjoint({{Role::kNonlocal, {1, 1, 1}}, {Role::kLocal, {0, 1, 2}}});
  EXPECT_EQ(gradients.at(Role::kLocal), (std::vector<double>{0, 2, 4}));

  link.finalize({{Role::kNonlocal, {0, 0, 0}}, {Role::kLocal, {0, 0, 0}}});
  link.announceDone();
  EXPECT_EQ(nonlocal.finish(), 0);
  EXPECT_EQ(local.finish(), 0);
  EXPECT_TRUE(nonlocal.participant().finalized);
  EXPECT_EQ(nonlocal.participant().forwards, 1);
  EXPECT_EQ(link.stats().rejected, 0);
}

// A forward that computes for longer than the heartbeat timeout: the
// coordinator's heartbeats of that time wait in the participant's queue, and
// the participant hears them before it judges the coordinator silent.
class SlowParticipant : public DoublingParticipant {
 public:
  using DoublingParticipant::DoublingParticipant;
  sdk::ForwardResult forward(const std::vector<double>& controls) override {
    std::this_thread::sleep_for(std::chrono::duration<double>(1.2 * fastOptions().heartbeat_timeout));
    return DoublingParticipant::forward(controls);
  }
};

TEST(ProtocolLink, ASolveLongerThanTheHeartbeatTimeoutIsNotSilence) {
  auto bus = protocol::MemoryBus::create();
  obm::testing::InMemoryParticipant<SlowParticipant> nonlocal(bus, kRunId, "slow", 111, Role::kNonlocal);
  ParticipantProcess local(bus, Role::kLocal, "fe_like", 112);
  protocol::CoordinatorLink link(fastOptions(), bus->factory());
  const std::vector<Role> roles = {Role::kNonlocal, Role::kLocal};
  auto peers = link.awaitParticipants(roles);
  link.setup(roles, peers.at(Role::kNonlocal).cloud);
  auto results = link.forward({{Role::kNonlocal, {1, 2, 3}}, {Role::kLocal, {0, -1, 0.5}}});
  EXPECT_EQ(results.at(Role::kNonlocal).overlap_values, (std::vector<double>{3, 5, 7}));
  // A second request after the long one: the participant is still serving.
  auto gradients = link.adjoint({{Role::kNonlocal, {1, 1, 1}}, {Role::kLocal, {0, 1, 2}}});
  EXPECT_EQ(gradients.at(Role::kNonlocal), (std::vector<double>{2, 2, 2}));
  link.finalize({{Role::kNonlocal, {0, 0, 0}}, {Role::kLocal, {0, 0, 0}}});
  link.announceDone();
  EXPECT_EQ(nonlocal.finish(), 0);
  EXPECT_EQ(local.finish(), 0);
}

TEST(ProtocolLink, MalformedMessagesAreRejectedWithTheTypedErrorAndCounted) {
  auto bus = protocol::MemoryBus::create();
  ParticipantProcess nonlocal(bus, Role::kNonlocal, "pd_like", 201);
  protocol::CoordinatorLink link(fastOptions(), bus->factory());
  auto peers = link.awaitParticipants({Role::kNonlocal});
  link.setup({Role::kNonlocal}, peers.at(Role::kNonlocal).cloud);

  // A forward request cut short: the decoder's typed error, not a text to match.
  obm_lcm::forward_request_t request;
  request.header = protocol::makeHeader(kRunId, 500, "coordinator");
  request.vector_count = 1;
  request.controls = {1, 2, 3};
  request.control_count = 3;
  auto truncated = protocol::encode(request);
  truncated.resize(truncated.size() - 5);
  EXPECT_THROW(protocol::decode<obm_lcm::forward_request_t>(truncated.data(), truncated.size()),
               protocol::MalformedMessage);
  const protocol::Channels channels{kRunId};
  bus->inject(channels.toPeer("nonlocal"), truncated);
  // And a reply cut short on the way back, to the coordinator.
  obm_lcm::forward_reply_t reply;
  reply.header = protocol::makeHeader(kRunId, 9, "nonlocal");
  reply.request_seq = 1;
  reply.vector_count = 1;
  reply.values = {1, 2, 3};
  reply.value_count = 3;
  reply.diagnostic_count = 0;
  reply.compute_seconds = 0;
  auto bad_reply = protocol::encode(reply);
  bad_reply.resize(bad_reply.size() - 3);
  bus->inject(channels.fromPeer("nonlocal"), bad_reply);

  // The run goes on: the next request is answered.
  auto results = link.forward({{Role::kNonlocal, {0, 0, 0}}});
  EXPECT_EQ(results.at(Role::kNonlocal).overlap_values, (std::vector<double>{1, 1, 1}));
  EXPECT_EQ(link.stats().rejected, 1);
  link.finalize({{Role::kNonlocal, {0, 0, 0}}});
  link.announceDone();
  EXPECT_EQ(nonlocal.finish(), 0);
  EXPECT_EQ(nonlocal.stats().rejected, 1);
  EXPECT_EQ(nonlocal.participant().forwards, 1);  // the truncated request was not computed
}

TEST(ProtocolLink, RepeatedRequestIsAnsweredFromTheReplyCache) {
  auto bus = protocol::MemoryBus::create();
  ParticipantProcess nonlocal(bus, Role::kNonlocal, "pd_like", 301);
  protocol::CoordinatorLink link(fastOptions(), bus->factory());
  auto peers = link.awaitParticipants({Role::kNonlocal});
  link.setup({Role::kNonlocal}, peers.at(Role::kNonlocal).cloud);

  // The same request twice (a resend whose first copy did arrive).
  obm_lcm::forward_request_t request;
  request.header = protocol::makeHeader(kRunId, 1000, "coordinator");
  request.vector_count = 1;
  request.controls = {1, 1, 1};
  request.control_count = 3;
  const auto bytes = protocol::encode(request);
  const protocol::Channels channels{kRunId};
  bus->inject(channels.toPeer("nonlocal"), bytes);
  ASSERT_TRUE(eventually([&] {
    return repliesTo(*bus, channels.fromPeer("nonlocal"), protocol::MessageKind::kForwardReply, 1000).size() == 1;
  }));
  bus->inject(channels.toPeer("nonlocal"), bytes);
  ASSERT_TRUE(eventually([&] {
    return repliesTo(*bus, channels.fromPeer("nonlocal"), protocol::MessageKind::kForwardReply, 1000).size() == 2;
  }));
  const auto replies = repliesTo(*bus, channels.fromPeer("nonlocal"), protocol::MessageKind::kForwardReply, 1000);
  EXPECT_EQ(replies[0], replies[1]);  // the cached bytes, not a second computation
  EXPECT_EQ(nonlocal.participant().forwards, 1);

  link.finalize({{Role::kNonlocal, {0, 0, 0}}});
  link.announceDone();
  EXPECT_EQ(nonlocal.finish(), 0);
  EXPECT_EQ(nonlocal.stats().replayed, 1);
  EXPECT_EQ(nonlocal.stats().computed, 3);  // setup, the forward once, finalize
}

TEST(ProtocolLink, DuplicateRoleIsRefusedNamingBothProcesses) {
  auto bus = protocol::MemoryBus::create();
  ParticipantProcess first(bus, Role::kNonlocal, "pd_solver", 401);
  ParticipantProcess second(bus, Role::kNonlocal, "fe_solver", 402);
  protocol::CoordinatorLink link(fastOptions(), bus->factory());
  const auto started = std::chrono::steady_clock::now();
  std::string error;
  try {
    link.awaitParticipants({Role::kNonlocal, Role::kLocal});
  } catch (const ConfigError& e) {
    error = e.what();
  }
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_NE(error.find("two participants claim the nonlocal role"), std::string::npos) << error;
  EXPECT_NE(error.find("'pd_solver' (pid 401"), std::string::npos) << error;
  EXPECT_NE(error.find("'fe_solver' (pid 402"), std::string::npos) << error;
  EXPECT_NE(error.find("--role"), std::string::npos) << error;
  EXPECT_LT(waited, 2.0);  // at once, not after the set-up timeout
  link.abort(error);
  EXPECT_THROW(first.finish(), StoppedByPeer);
  EXPECT_THROW(second.finish(), StoppedByPeer);
}

TEST(ProtocolLink, CoordinatorSaysWhomItWaitsFor) {
  auto bus = protocol::MemoryBus::create();
  ParticipantProcess nonlocal(bus, Role::kNonlocal, "pd_solver", 501);
  auto options = fastOptions();
  options.setup_timeout = 0.7;
  protocol::CoordinatorLink link(options, bus->factory());
  ::testing::internal::CaptureStdout();
  EXPECT_THROW(link.awaitParticipants({Role::kNonlocal, Role::kLocal}), TimeoutError);
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("still waiting for the local participant after"), std::string::npos) << out;
  EXPECT_NE(out.find("of the 0.7 s set-up timeout (nothing heard from it yet)"), std::string::npos) << out;
  EXPECT_EQ(out.find("still waiting for the nonlocal participant"), std::string::npos) << out;
  link.abort("test over");
  EXPECT_THROW(nonlocal.finish(), StoppedByPeer);
}

TEST(ParticipantMain, ServeWithoutRoleIsRefusedNamingIt) {
  const char* argv[] = {"pd_solver", "serve", "scene.toml", "--run-id", "x"};
  ::testing::internal::CaptureStderr();
  const int code = sdk::participantMain(5, const_cast<char**>(argv), "pd_solver",
                                        [](scene::Scene&, const sdk::RunContext&) { return nullptr; });
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(code, static_cast<int>(ExitCode::kConfig));
  EXPECT_NE(err.find("missing --role: give nonlocal or local"), std::string::npos) << err;
}

// `check SCENE` with a participant that logs one info and one warning line.
struct CheckOutput {
  int code;
  std::string out, err;
};

CheckOutput check(std::vector<std::string> options) {
  std::vector<std::string> arguments = {"pd_solver", "check", OBM_FRAMEWORK_SCENE};
  arguments.insert(arguments.end(), options.begin(), options.end());
  std::vector<char*> argv;
  for (auto& a : arguments) argv.push_back(a.data());
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  const int code = sdk::participantMain(static_cast<int>(argv.size()), argv.data(), "pd_solver",
                                        [](scene::Scene&, const sdk::RunContext&) {
                                          obm::log::info() << "read the regions";
                                          obm::log::warning() << "an overlap point lies on a face";
                                          return std::unique_ptr<sdk::Participant>();
                                        });
  CheckOutput result{code, ::testing::internal::GetCapturedStdout(), ::testing::internal::GetCapturedStderr()};
  obm::log::setLevel(obm::log::Level::kInfo);  // the level is the process's: leave it as the other tests expect
  return result;
}

TEST(ParticipantMain, InfoLinesCarryTheProgramName) {
  const CheckOutput run = check({});
  EXPECT_EQ(run.code, 0) << run.err;
  EXPECT_NE(run.out.find("pd_solver: read the regions\n"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find(std::string("pd_solver: ") + OBM_FRAMEWORK_SCENE + ": scene is valid\n"), std::string::npos)
      << run.out;
  EXPECT_NE(run.err.find("pd_solver: warning: an overlap point lies on a face\n"), std::string::npos) << run.err;
}

TEST(ParticipantMain, LogLevelWarningSilencesInfoLines) {
  const CheckOutput run = check({"--log-level", "warning"});
  EXPECT_EQ(run.code, 0) << run.err;
  EXPECT_EQ(run.out, "");  // the verdict is the exit status
  EXPECT_NE(run.err.find("pd_solver: warning: an overlap point lies on a face\n"), std::string::npos) << run.err;
}

TEST(ParticipantMain, LogLevelErrorSilencesWarnings) {
  const CheckOutput run = check({"--log-level", "error"});
  EXPECT_EQ(run.code, 0) << run.err;
  EXPECT_EQ(run.out, "");
  EXPECT_EQ(run.err, "");
}

TEST(ParticipantMain, UnknownLogLevelIsAConfigErrorNamingTheOption) {
  const CheckOutput run = check({"--log-level", "loud"});
  EXPECT_EQ(run.code, static_cast<int>(ExitCode::kConfig));
  EXPECT_EQ(run.out, "");
  EXPECT_NE(run.err.find("pd_solver: error: --log-level must be error or warning or info or debug, got 'loud'"),
            std::string::npos)
      << run.err;
}

}  // namespace
