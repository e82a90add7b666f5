// participantMain() on several ranks: rank 0 serves the bus with the
// ordinary participantMain(), the other ranks follow it (protocol/follower.hpp).
#include "protocol/follower.hpp"

#include <cstdint>
#include <cstring>
#include <optional>
#include <stdexcept>

#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/ranks.hpp"

namespace obm::sdk {
namespace ranks_protocol {
namespace {

enum class Method : std::uint8_t {
  kBuild = 1,
  kDescribe,
  kReceiveOverlapCloud,
  kForward,
  kAdjoint,
  kForwardBatch,
  kAdjointBatch,
  kEvaluate,
  kFinalize,
  kStop,
  kRelease,
};

const char* methodName(Method method) {
  switch (method) {
    case Method::kBuild: return "the factory";
    case Method::kDescribe: return "describe()";
    case Method::kReceiveOverlapCloud: return "receiveOverlapCloud()";
    case Method::kForward: return "forward()";
    case Method::kAdjoint: return "adjoint()";
    case Method::kForwardBatch: return "forwardBatch()";
    case Method::kAdjointBatch: return "adjointBatch()";
    case Method::kEvaluate: return "evaluate()";
    case Method::kFinalize: return "finalize()";
    case Method::kStop: return "stop";
    case Method::kRelease: return "the participant's destructor";
  }
  return "an unknown call";
}

// The bytes of one message: the method, then its arguments in order. Every
// rank runs the same program on the same kind of machine, so numbers travel
// in their native representation.
class Writer {
 public:
  explicit Writer(Method method) { bytes_.push_back(static_cast<unsigned char>(method)); }
  Writer& integer(std::int64_t value) { return raw(&value, sizeof value); }
  Writer& text(const std::string& value) {
    integer(static_cast<std::int64_t>(value.size()));
    return raw(value.data(), value.size());
  }
  Writer& numbers(const std::vector<double>& values) {
    integer(static_cast<std::int64_t>(values.size()));
    return raw(values.data(), values.size() * sizeof(double));
  }
  Writer& batch(const std::vector<std::vector<double>>& vectors) {
    integer(static_cast<std::int64_t>(vectors.size()));
    for (const auto& v : vectors) numbers(v);
    return *this;
  }
  const std::vector<unsigned char>& bytes() const { return bytes_; }

 private:
  Writer& raw(const void* data, size_t size) {
    const size_t at = bytes_.size();
    bytes_.resize(at + size);
    if (size > 0) std::memcpy(bytes_.data() + at, data, size);
    return *this;
  }
  std::vector<unsigned char> bytes_;
};

class Reader {
 public:
  explicit Reader(const std::vector<unsigned char>& bytes) : bytes_(bytes) {
    if (bytes_.empty()) throw ProtocolError("an empty message from rank 0");
  }
  Method method() const { return static_cast<Method>(bytes_[0]); }
  std::int64_t integer() {
    std::int64_t value;
    raw(&value, sizeof value);
    return value;
  }
  std::string text() {
    std::string value(length(1), '\0');
    raw(value.data(), value.size());
    return value;
  }
  std::vector<double> numbers() {
    std::vector<double> values(length(sizeof(double)));
    raw(values.data(), values.size() * sizeof(double));
    return values;
  }
  std::vector<std::vector<double>> batch() {
    std::vector<std::vector<double>> vectors(length(1));
    for (auto& v : vectors) v = numbers();
    return vectors;
  }

 private:
  size_t length(size_t element_size) {
    const std::int64_t n = integer();
    if (n < 0 || static_cast<size_t>(n) * element_size > bytes_.size() - offset_)
      throw ProtocolError("a message from rank 0 is shorter than the lengths it announces");
    return static_cast<size_t>(n);
  }
  void raw(void* out, size_t size) {
    if (size > bytes_.size() - offset_) throw ProtocolError("a message from rank 0 ends early");
    std::memcpy(out, bytes_.data() + offset_, size);
    offset_ += size;
  }
  const std::vector<unsigned char>& bytes_;
  size_t offset_ = 1;
};

// Rank 0's participant: announces each call to the followers, then makes it.
class LeadingParticipant final : public Participant {
 public:
  LeadingParticipant(std::unique_ptr<Participant> inner, Leader& leader)
      : inner_(std::move(inner)), leader_(leader) {}
  // A participant's destructor may be collective too (a distributed
  // factorization is freed by all ranks together), so the followers destroy
  // theirs at the same point. After a failed call the job is about to be
  // ended and the followers may be inside a collective: nothing is
  // announced then, and rank 0's participant is left to the exit.
  ~LeadingParticipant() override {
    if (!leader_.interruptedCall().empty()) {
      (void)inner_.release();
      return;
    }
    try {
      leader_.announce(Writer(Method::kRelease).bytes());
    } catch (...) {
      (void)inner_.release();
      return;
    }
    inner_.reset();
  }

  Description describe() override {
    leader_.announce(Writer(Method::kDescribe).bytes());
    return leader_.make("describe()", [&] { return inner_->describe(); });
  }
  void receiveOverlapCloud(const OverlapCloud& cloud) override {
    leader_.announce(Writer(Method::kReceiveOverlapCloud).numbers(cloud.coordinates).numbers(cloud.weights).bytes());
    leader_.make("receiveOverlapCloud()", [&] { inner_->receiveOverlapCloud(cloud); return 0; });
  }
  ForwardResult forward(const std::vector<double>& controls) override {
    leader_.announce(Writer(Method::kForward).numbers(controls).bytes());
    return leader_.make("forward()", [&] { return inner_->forward(controls); });
  }
  std::vector<double> adjoint(const std::vector<double>& seed) override {
    leader_.announce(Writer(Method::kAdjoint).numbers(seed).bytes());
    return leader_.make("adjoint()", [&] { return inner_->adjoint(seed); });
  }
  std::vector<ForwardResult> forwardBatch(const std::vector<std::vector<double>>& controls) override {
    leader_.announce(Writer(Method::kForwardBatch).batch(controls).bytes());
    return leader_.make("forwardBatch()", [&] { return inner_->forwardBatch(controls); });
  }
  std::vector<std::vector<double>> adjointBatch(const std::vector<std::vector<double>>& seeds) override {
    leader_.announce(Writer(Method::kAdjointBatch).batch(seeds).bytes());
    return leader_.make("adjointBatch()", [&] { return inner_->adjointBatch(seeds); });
  }
  std::vector<double> evaluate(const std::vector<double>& points) override {
    leader_.announce(Writer(Method::kEvaluate).numbers(points).bytes());
    return leader_.make("evaluate()", [&] { return inner_->evaluate(points); });
  }
  void finalize(const std::vector<double>& optimal_controls) override {
    leader_.announce(Writer(Method::kFinalize).numbers(optimal_controls).bytes());
    leader_.make("finalize()", [&] { inner_->finalize(optimal_controls); return 0; });
  }

 private:
  std::unique_ptr<Participant> inner_;
  Leader& leader_;
};

std::vector<unsigned char> buildMessage(const RunContext& context) {
  Writer message(Method::kBuild);
  message.text(context.scene_file.string()).text(context.run_dir.string()).text(context.run_id);
  message.integer(context.check_only ? 1 : 0);
  message.integer(!context.role ? -1 : *context.role == Role::kNonlocal ? 0 : 1);
  message.integer(static_cast<std::int64_t>(obm::log::level()));
  return message.bytes();
}

RunContext readBuild(Reader& message) {
  RunContext context;
  context.scene_file = message.text();
  context.run_dir = message.text();
  context.run_id = message.text();
  context.check_only = message.integer() != 0;
  const std::int64_t role = message.integer();
  if (role >= 0) context.role = role == 0 ? Role::kNonlocal : Role::kLocal;
  // A follower's info lines would repeat rank 0's (the same scene, the same
  // set-up): it reports warnings and errors, and everything at debug level.
  const auto level = static_cast<obm::log::Level>(message.integer());
  obm::log::setLevel(level == obm::log::Level::kInfo ? obm::log::Level::kWarning : level);
  return context;
}

}  // namespace

ParticipantFactory Leader::leading(const ParticipantFactory& factory) {
  return [this, factory](scene::Scene& scene, const RunContext& context) -> std::unique_ptr<Participant> {
    announce(buildMessage(context));
    auto participant = make("the factory", [&] { return factory(scene, context); });
    if (!participant) return nullptr;
    return std::make_unique<LeadingParticipant>(std::move(participant), *this);
  };
}

void Leader::announce(const std::vector<unsigned char>& message) {
  std::vector<unsigned char> bytes = message;
  ranks_.broadcast(bytes);
}

void Leader::stop(int exit_code) { announce(Writer(Method::kStop).integer(exit_code).bytes()); }

int follow(const std::string& program_name, const ParticipantFactory& factory, Ranks& ranks) {
  obm::log::setProgram(program_name + " rank " + std::to_string(ranks.rank()));
  std::optional<scene::Scene> scene;
  std::unique_ptr<Participant> participant;
  const char* call = "the first message";
  try {
    for (;;) {
      std::vector<unsigned char> bytes;
      ranks.broadcast(bytes);
      Reader message(bytes);
      call = methodName(message.method());
      // Rank 0 checks every call it makes; a follower only needs a
      // participant to make it on.
      if (message.method() != Method::kBuild && message.method() != Method::kStop && !participant)
        throw ProtocolError(std::string("rank 0 announced ") + call + " but this rank has no participant");
      switch (message.method()) {
        case Method::kBuild: {
          const RunContext context = readBuild(message);
          scene.emplace(scene::Scene::load(context.scene_file));
          scene->checkTopLevel();
          participant = factory(*scene, context);
          break;
        }
        case Method::kDescribe: participant->describe(); break;
        case Method::kReceiveOverlapCloud: {
          OverlapCloud cloud;
          cloud.coordinates = message.numbers();
          cloud.weights = message.numbers();
          participant->receiveOverlapCloud(cloud);
          break;
        }
        case Method::kForward: participant->forward(message.numbers()); break;
        case Method::kAdjoint: participant->adjoint(message.numbers()); break;
        case Method::kForwardBatch: participant->forwardBatch(message.batch()); break;
        case Method::kAdjointBatch: participant->adjointBatch(message.batch()); break;
        case Method::kEvaluate: participant->evaluate(message.numbers()); break;
        case Method::kFinalize: participant->finalize(message.numbers()); break;
        case Method::kRelease: participant.reset(); break;
        case Method::kStop: return static_cast<int>(message.integer());
        default: throw ProtocolError("rank 0 announced an unknown call (" + std::to_string(bytes[0]) + ")");
      }
    }
  } catch (const std::exception& e) {
    obm::log::error() << call << " failed on rank " << ranks.rank() << " of " << ranks.size() << ": " << e.what()
                      << "; ending every rank";
    ranks.abort(exitCodeFor(e));
  }
  return 1;  // not reached: Ranks::abort() does not return
}

}  // namespace ranks_protocol

int participantMain(int argc, char** argv, const std::string& program_name, const ParticipantFactory& factory,
                    Ranks& ranks) {
  if (ranks.size() == 1) return participantMain(argc, argv, program_name, factory);
  if (ranks.rank() != 0) return ranks_protocol::follow(program_name, factory, ranks);
  ranks_protocol::Leader leader(ranks);
  const int code = participantMain(argc, argv, program_name, leader.leading(factory));
  if (!leader.interruptedCall().empty()) {
    // participantMain() has logged why and told the coordinator.
    obm::log::error() << leader.interruptedCall() << " failed on rank 0 of " << ranks.size()
                      << "; ending every rank (the others may be waiting for it)";
    ranks.abort(code == 0 ? 1 : code);
  }
  leader.stop(code);
  return code;
}

}  // namespace obm::sdk
