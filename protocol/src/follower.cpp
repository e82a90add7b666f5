// participantMain() on several ranks: rank 0 serves the bus with the
// ordinary participantMain(), the other ranks follow it (protocol/follower.hpp).
#include "follower.hpp"

#include <cstdint>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <tuple>
#include <type_traits>

#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/ranks.hpp"
#include "calls.hpp"

namespace obm::sdk {
namespace ranks_protocol {
namespace {

// The Participant virtuals no request makes itself (the SDK calls describe(),
// the default batches call forward() and adjoint()), as rows of
// OBM_PARTICIPANT_CALLS without a request (stem "-"): with the calls, every
// virtual is relayed from its row's signature.
#define OBM_SDK_METHODS(X)                                                                        \
  X(-, describe, Description, (), ())                                                             \
  X(-, forward, ForwardResult, (const std::vector<double>& controls), (controls))                 \
  X(-, adjoint, std::vector<double>, (const std::vector<double>& seed), (seed))
#define OBM_RELAYED_METHODS(X) OBM_SDK_METHODS(X) OBM_PARTICIPANT_CALLS(X)

// What a message asks the followers to do: build, stop, release, or one of
// the relayed methods (Method::forward is forward()).
enum class Method : std::uint8_t {
  kBuild = 1,
  kStop,
  kRelease,
#define OBM_METHOD(stem, method, ...) method,
  OBM_RELAYED_METHODS(OBM_METHOD)
#undef OBM_METHOD
};

const char* methodName(Method method) {
  switch (method) {
    case Method::kBuild: return "the factory";
    case Method::kStop: return "stop";
    case Method::kRelease: return "the participant's destructor";
#define OBM_METHOD_NAME(stem, method, ...) \
  case Method::method: return #method "()";
      OBM_RELAYED_METHODS(OBM_METHOD_NAME)
#undef OBM_METHOD_NAME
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
  // A relayed method's arguments, each as its type is written.
  template <class... Arguments>
  Writer& with(const Arguments&... values) {
    (argument(values), ...);
    return *this;
  }
  const std::vector<unsigned char>& bytes() const { return bytes_; }

 private:
  void argument(double value) { raw(&value, sizeof value); }
  void argument(const std::vector<double>& values) { numbers(values); }
  void argument(const std::vector<std::vector<double>>& vectors) { batch(vectors); }
  void argument(const OverlapCloud& cloud) { numbers(cloud.coordinates).numbers(cloud.weights); }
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
  // A relayed method's argument of type T, as Writer::with() wrote it.
  template <class T>
  T argument() {
    if constexpr (std::is_same_v<T, double>) {
      double value;
      raw(&value, sizeof value);
      return value;
    } else if constexpr (std::is_same_v<T, std::vector<double>>) return numbers();
    else if constexpr (std::is_same_v<T, std::vector<std::vector<double>>>) return batch();
    else if constexpr (std::is_same_v<T, OverlapCloud>) {
      OverlapCloud cloud;
      cloud.coordinates = numbers();
      cloud.weights = numbers();
      return cloud;
    } else static_assert(sizeof(T) == 0, "a relayed argument type needs its Writer::argument() and this case");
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

  // Every relayed method: its arguments to the followers, then the call here.
#define OBM_RELAY(stem, method, result, parameters, arguments)                    \
  result method parameters override {                                             \
    leader_.announce(Writer(Method::method).with arguments.bytes());              \
    return leader_.make(#method "()", [&] { return inner_->method arguments; });  \
  }
  OBM_RELAYED_METHODS(OBM_RELAY)
#undef OBM_RELAY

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

// A follower's call of `method` with the arguments the message carries.
template <class Result, class... Parameters>
void replay(Participant& participant, Result (Participant::*method)(Parameters...), Reader& message) {
  // Braces read the arguments in order.
  std::tuple<std::decay_t<Parameters>...> arguments{message.argument<std::decay_t<Parameters>>()...};
  std::apply([&](const auto&... values) { (participant.*method)(values...); }, arguments);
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
#define OBM_REPLAY(stem, method, ...)                       \
  case Method::method:                                      \
    replay(*participant, &Participant::method, message);    \
    break;
        OBM_RELAYED_METHODS(OBM_REPLAY)
#undef OBM_REPLAY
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
