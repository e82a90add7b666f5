// The follower protocol of a participant spread over ranks
// (protocol/follower.hpp), on ranks that are threads of this process.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "obm/errors.hpp"
#include "obm/ranks.hpp"
#include "follower.hpp"

namespace {

using obm::sdk::ranks_protocol::Leader;

// The ranks of one job: rank 0's broadcasts queue up for every other rank.
struct Job {
  explicit Job(int size) : inboxes(size) {}
  std::mutex mutex;
  std::condition_variable changed;
  std::vector<std::deque<std::vector<unsigned char>>> inboxes;
  int abort_status = -1;  // set by the first abort
  int aborted_by = -1;
  int waiting = 0;  // followers that have waited for a broadcast

  // The logger's program name is one per process: a test whose ranks all
  // set it lets the followers set theirs first (before their first wait).
  void untilEveryFollowerWaits() {
    std::unique_lock lock(mutex);
    changed.wait(lock, [&] { return waiting >= int(inboxes.size()) - 1; });
  }
};

struct JobAborted {};

class ThreadRanks final : public obm::sdk::Ranks {
 public:
  ThreadRanks(Job& job, int rank) : job_(job), rank_(rank) {}
  int rank() const override { return rank_; }
  int size() const override { return int(job_.inboxes.size()); }
  void broadcast(std::vector<unsigned char>& bytes) override {
    std::unique_lock lock(job_.mutex);
    if (rank_ == 0) {
      for (size_t r = 1; r < job_.inboxes.size(); ++r) job_.inboxes[r].push_back(bytes);
      job_.changed.notify_all();
      return;
    }
    auto& inbox = job_.inboxes[size_t(rank_)];
    ++job_.waiting;
    job_.changed.notify_all();
    job_.changed.wait(lock, [&] { return !inbox.empty() || job_.abort_status >= 0; });
    if (job_.abort_status >= 0) throw JobAborted{};
    bytes = std::move(inbox.front());
    inbox.pop_front();
  }
  [[noreturn]] void abort(int status) override {
    {
      std::lock_guard lock(job_.mutex);
      if (job_.abort_status < 0) {
        job_.abort_status = status;
        job_.aborted_by = rank_;
      }
    }
    job_.changed.notify_all();
    throw JobAborted{};
  }

 private:
  Job& job_;
  int rank_;
};

// Records every call it gets, as one line each.
class Recorder final : public obm::sdk::Participant {
 public:
  Recorder(std::vector<std::string>& calls, bool fail_forward) : calls_(calls), fail_forward_(fail_forward) {}
  obm::sdk::Description describe() override {
    calls_.push_back("describe");
    obm::sdk::Description d;
    d.name = "recorder";
    d.control_count = 2;
    return d;
  }
  void receiveOverlapCloud(const obm::sdk::OverlapCloud& cloud) override {
    calls_.push_back("cloud " + list(cloud.coordinates) + "| " + list(cloud.weights));
  }
  obm::sdk::ForwardResult forward(const std::vector<double>& controls) override {
    calls_.push_back("forward " + list(controls));
    if (fail_forward_) throw obm::NumericalError("the solve diverged");
    return {{controls[0] * 2}, {}};
  }
  std::vector<double> adjoint(const std::vector<double>& seed) override {
    calls_.push_back("adjoint " + list(seed));
    return seed;
  }
  std::vector<obm::sdk::ForwardResult> forwardBatch(const std::vector<std::vector<double>>& controls) override {
    std::string line = "forwardBatch";
    for (const auto& c : controls) line += " [" + list(c) + "]";
    calls_.push_back(line);
    return std::vector<obm::sdk::ForwardResult>(controls.size());
  }
  std::vector<double> evaluate(const std::vector<double>& points) override {
    calls_.push_back("evaluate " + list(points));
    return points;
  }
  void finalize(const std::vector<double>& controls) override { calls_.push_back("finalize " + list(controls)); }

 private:
  static std::string list(const std::vector<double>& values) {
    std::string text;
    for (double v : values) text += std::to_string(v) + " ";
    return text;
  }
  std::vector<std::string>& calls_;
  bool fail_forward_;
};

obm::sdk::ParticipantFactory recording(std::vector<std::string>& calls, obm::sdk::RunContext* context_seen,
                                       bool fail_forward = false) {
  return [&calls, context_seen, fail_forward](obm::scene::Scene&, const obm::sdk::RunContext& context) {
    calls.push_back("build " + context.run_id + " " + context.run_dir.string() +
                    (context.role == obm::sdk::Role::kLocal ? " local" : " other"));
    if (context_seen) *context_seen = context;
    return std::make_unique<Recorder>(calls, fail_forward);
  };
}

obm::sdk::RunContext runContext() {
  obm::sdk::RunContext context;
  context.scene_file = OBM_FRAMEWORK_SCENE;
  context.run_dir = "/tmp/some run";
  context.run_id = "r42";
  context.role = obm::sdk::Role::kLocal;
  return context;
}

TEST(ParticipantOnRanks, FollowersMakeEveryCallOfRankZeroWithItsArgumentsThenStopWithItsExitCode) {
  Job job(3);
  std::vector<std::string> calls_of[3];
  int follower_code[3] = {-1, -1, -1};
  std::vector<std::thread> followers;
  for (int r = 1; r < 3; ++r)
    followers.emplace_back([&, r] {
      ThreadRanks ranks(job, r);
      follower_code[r] = obm::sdk::ranks_protocol::follow("recorder", recording(calls_of[r], nullptr), ranks);
    });
  {
    ThreadRanks ranks(job, 0);
    Leader leader(ranks);
    auto scene = obm::scene::Scene::load(OBM_FRAMEWORK_SCENE);
    auto participant = leader.leading(recording(calls_of[0], nullptr))(scene, runContext());
    participant->describe();
    participant->receiveOverlapCloud({{1, 2, 3}, {0.5}});
    EXPECT_EQ(participant->forward({1.5, -2}).overlap_values, std::vector<double>{3.0});
    participant->adjoint({0.25});
    participant->forwardBatch({{1, 2}, {3, 4}});
    participant->evaluate({7, 8, 9});
    participant->finalize({1e-300, 2});
    EXPECT_EQ(leader.interruptedCall(), "");
    leader.stop(5);
  }
  for (auto& t : followers) t.join();
  ASSERT_EQ(calls_of[0].size(), 8u);
  EXPECT_EQ(calls_of[0][0], "build r42 /tmp/some run local");
  for (int r = 1; r < 3; ++r) {
    EXPECT_EQ(calls_of[r], calls_of[0]) << "rank " << r;
    EXPECT_EQ(follower_code[r], 5) << "rank " << r;
  }
  EXPECT_EQ(job.abort_status, -1);
}

TEST(ParticipantOnRanks, AFollowerWhoseCallThrowsAbortsTheJobWithTheErrorsExitCode) {
  Job job(2);
  std::vector<std::string> calls_of[2];
  std::thread follower([&] {
    ThreadRanks ranks(job, 1);
    EXPECT_THROW(obm::sdk::ranks_protocol::follow("recorder", recording(calls_of[1], nullptr, true), ranks),
                 JobAborted);
  });
  ThreadRanks ranks(job, 0);
  Leader leader(ranks);
  auto scene = obm::scene::Scene::load(OBM_FRAMEWORK_SCENE);
  auto participant = leader.leading(recording(calls_of[0], nullptr))(scene, runContext());
  participant->forward({1, 2});
  follower.join();
  EXPECT_EQ(job.aborted_by, 1);
  EXPECT_EQ(job.abort_status, obm::exitCodeFor(obm::NumericalError("")));
  EXPECT_EQ(calls_of[1].back(), "forward 1.000000 2.000000 ");
}

TEST(ParticipantOnRanks, RankZeroNamesTheCallThatThrewOnIt) {
  Job job(1);
  std::vector<std::string> calls;
  ThreadRanks ranks(job, 0);
  Leader leader(ranks);
  auto scene = obm::scene::Scene::load(OBM_FRAMEWORK_SCENE);
  auto participant = leader.leading(recording(calls, nullptr, true))(scene, runContext());
  EXPECT_THROW(participant->forward({1, 2}), obm::NumericalError);
  EXPECT_EQ(leader.interruptedCall(), "forward()");
}

// The whole participantMain() with `check` (no bus): every rank builds the
// participant from the scene with rank 0's context, and all return 0.
TEST(ParticipantOnRanks, CheckRunsTheFactoryOnEveryRankAndEndsThemAll) {
  Job job(2);
  std::vector<std::string> calls_of[2];
  obm::sdk::RunContext seen[2];
  int code[2] = {-1, -1};
  std::string scene = OBM_FRAMEWORK_SCENE;
  auto factory_for = [&](int r) {
    return [&, r](obm::scene::Scene& s, const obm::sdk::RunContext& context) -> std::unique_ptr<obm::sdk::Participant> {
      seen[r] = context;
      calls_of[r].push_back(s.hasSection("participant") ? "participant section" : "no participant section");
      return nullptr;
    };
  };
  std::thread follower([&] {
    ThreadRanks ranks(job, 1);
    std::vector<std::string> args = {"p", "check", scene, "--run-dir", "/tmp/checked", "--role", "local"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    code[1] = obm::sdk::participantMain(int(argv.size()), argv.data(), "p", factory_for(1), ranks);
  });
  job.untilEveryFollowerWaits();
  ThreadRanks ranks(job, 0);
  std::vector<std::string> args = {"p", "check", scene, "--run-dir", "/tmp/checked", "--role", "local"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  code[0] = obm::sdk::participantMain(int(argv.size()), argv.data(), "p", factory_for(0), ranks);
  follower.join();
  EXPECT_EQ(code[0], 0);
  EXPECT_EQ(code[1], 0);
  EXPECT_EQ(calls_of[1], calls_of[0]);
  EXPECT_TRUE(seen[1].check_only);
  EXPECT_EQ(seen[1].run_dir, "/tmp/checked");
  EXPECT_EQ(seen[1].role, obm::sdk::Role::kLocal);
}

}  // namespace

// A participant that counts how many exist, on all ranks together.
class Counted final : public obm::sdk::Participant {
 public:
  explicit Counted(std::atomic<int>& alive) : alive_(alive) { ++alive_; }
  ~Counted() override { --alive_; }
  obm::sdk::Description describe() override { return {}; }
  obm::sdk::ForwardResult forward(const std::vector<double>&) override { return {}; }
  void finalize(const std::vector<double>&) override {}

 private:
  std::atomic<int>& alive_;
};

// Waits up to 5 s for `alive` to reach `count`; true when it did.
bool reaches(const std::atomic<int>& alive, int count) {
  for (int i = 0; i < 500 && alive != count; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return alive == count;
}

// A distributed participant's destructor is collective (PETSc frees a
// distributed factorization on all ranks together): the followers must
// destroy theirs when rank 0 destroys its own, before the stop.
TEST(ParticipantOnRanks, FollowersDestroyTheirParticipantWhenRankZeroDestroysItsOwn) {
  Job job(2);
  std::atomic<int> alive{0};
  const obm::sdk::ParticipantFactory factory = [&alive](obm::scene::Scene&, const obm::sdk::RunContext&) {
    return std::make_unique<Counted>(alive);
  };
  int follower_code = -1;
  std::thread follower([&] {
    ThreadRanks ranks(job, 1);
    follower_code = obm::sdk::ranks_protocol::follow("counted", factory, ranks);
  });
  {
    ThreadRanks ranks(job, 0);
    Leader leader(ranks);
    auto scene = obm::scene::Scene::load(OBM_FRAMEWORK_SCENE);
    auto participant = leader.leading(factory)(scene, runContext());
    EXPECT_TRUE(reaches(alive, 2)) << "the follower did not build its participant";
    participant.reset();
    EXPECT_TRUE(reaches(alive, 0)) << "rank 0 destroyed its participant, the follower still holds one";
    leader.stop(0);
  }
  follower.join();
  EXPECT_EQ(follower_code, 0);
  EXPECT_EQ(alive, 0);
}
