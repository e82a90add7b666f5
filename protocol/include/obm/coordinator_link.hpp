#pragma once
// The coordinator's side of the protocol: find the participants, hand the
// overlap cloud to the local side, and exchange forward / adjoint / finalize
// requests with both at once. Retries, timeouts, validation and caching are
// done here; the coordinator sees plain vectors.
#include <map>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "obm/participant.hpp"
#include "obm/transport.hpp"

namespace obm::protocol {

struct PeerInfo {
  sdk::Role role;
  std::string name;
  std::string version;
  size_t control_count = 0;
  bool has_adjoint = false;
  sdk::OverlapCloud cloud;  // nonlocal only
  sdk::OverlapCloud control_sites;  // one per 3 controls, with measures; may be empty
  bool can_evaluate = false;
  int64_t instance_id = 0;  // random, chosen by the process at start
  std::string process;      // "'pd_solver' (pid 4711 on host, instance 3f2a...)", for messages
};

using PerRole = std::map<sdk::Role, std::vector<double>>;

class CoordinatorLink {
 public:
  // On the LCM bus of options.lcm_url.
  explicit CoordinatorLink(TransportOptions options);
  // On any bus (the unit tests use an in-memory one).
  CoordinatorLink(TransportOptions options, const TransportFactory& transport);
  ~CoordinatorLink();

  // Waits until every role in `roles` has said hello (within setup_timeout),
  // saying every setup_report_interval whom it still waits for; validates
  // each hello (version, run id, sizes, finite values). Two processes that
  // claim one role are a ConfigError naming both.
  std::map<sdk::Role, PeerInfo> awaitParticipants(const std::vector<sdk::Role>& roles);
  // Accepts the participants; the local side gets `cloud`.
  void setup(const std::vector<sdk::Role>& roles, const sdk::OverlapCloud& cloud);

  // Requests go to all listed roles at once; the call returns when all answered.
  std::map<sdk::Role, sdk::ForwardResult> forward(const PerRole& controls);
  // Several control vectors per role, one batched request each (solved as one
  // block of right-hand sides); the overlap values come back in the same order.
  using Batch = std::map<sdk::Role, std::vector<std::vector<double>>>;
  Batch forwardBatch(const Batch& controls);
  PerRole adjoint(const PerRole& seeds);
  // Each listed role's field of its last forward at the given points (3 M
  // coordinates each); only for roles that announced can_evaluate.
  PerRole evaluate(const PerRole& points);
  void finalize(const PerRole& controls);
  // Each listed role's solves from now on stop at that relative residual
  // where it is looser than the role's own (0: its own); returns what each applied.
  std::map<sdk::Role, double> setSolveTolerance(const std::map<sdk::Role, double>& tolerances);

  // Tells the participants that the run is over (after finalize) or aborted.
  void announceDone();
  void abort(const std::string& reason);

  TransportStats stats() const;
  static std::string roleName(sdk::Role role);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace obm::protocol
