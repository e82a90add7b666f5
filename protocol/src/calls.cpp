// What each participant call means at both ends (protocol/calls.hpp): the
// participant's answer, then the coordinator's request and its reply check.
#include "calls.hpp"

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::protocol::calls {
namespace {

// A batched request's flat array as its vectors; the counts must agree.
std::vector<std::vector<double>> splitBatch(const std::vector<double>& flat, int32_t vector_count, size_t per_vector,
                                            const std::string& what, const std::string& items) {
  if (vector_count < 1 || flat.size() != static_cast<size_t>(vector_count) * per_vector)
    throw InvalidRequest(what + " carries " + std::to_string(flat.size()) + " " + items + " for " +
                         std::to_string(vector_count) + " vectors; this participant takes " +
                         std::to_string(per_vector) + " per vector");
  std::vector<std::vector<double>> batch;
  for (int32_t v = 0; v < vector_count; ++v)
    batch.emplace_back(flat.begin() + static_cast<long>(v * per_vector),
                       flat.begin() + static_cast<long>((v + 1) * per_vector));
  return batch;
}

void checkControls(const Answering& state, const std::vector<double>& controls, const std::string& what) {
  const size_t count = state.description.control_count;
  if (controls.size() != count)
    throw InvalidRequest(what + " carries " + std::to_string(controls.size()) + " controls, this participant has " +
                         std::to_string(count));
  if (auto bad = checkFinite(controls, "controls"); !bad.empty()) throw InvalidRequest(what + ": " + bad);
}

// The vectors of a batch one after the other, as a request carries them.
std::vector<double> flatten(const std::vector<std::vector<double>>& vectors) {
  std::vector<double> flat;
  for (const auto& v : vectors) flat.insert(flat.end(), v.begin(), v.end());
  return flat;
}

}  // namespace

// ---- setup: the local side receives the overlap cloud -----------------------

obm_lcm::setup_reply_t answer(Answering& state, const obm_lcm::setup_request_t& request) {
  if (request.coordinate_count != 3 * request.overlap_count)
    throw ProtocolError("setup request: coordinate count is not 3 x overlap count");
  for (const auto& bad : {checkFinite(request.coordinates, "coordinates"), checkFinite(request.weights, "weights")})
    if (!bad.empty()) throw ProtocolError("setup request: " + bad);
  if (state.description.role == sdk::Role::kLocal) {
    sdk::OverlapCloud cloud{request.coordinates, request.weights};
    obm::log::info() << "received the overlap cloud: " << cloud.size() << " points";
    state.participant.receiveOverlapCloud(cloud);
    state.overlap_values = 3 * cloud.size();
  } else {
    state.overlap_values = 3 * state.description.cloud.size();
  }
  state.accepted = true;
  return {};
}

// The nonlocal side announced its cloud in its hello: it is sent none.
void fill(obm_lcm::setup_request_t& request, const Addressee&, const sdk::OverlapCloud& cloud) {
  request.coordinates = cloud.coordinates;
  request.weights = cloud.weights;
  request.overlap_count = static_cast<int32_t>(request.weights.size());
  request.coordinate_count = static_cast<int32_t>(request.coordinates.size());
}

// The reply only says that the set-up is done.
void check(const obm_lcm::setup_reply_t&, const Addressee&, const sdk::OverlapCloud&) {}

// ---- forward: overlap values of one or several control vectors ---------------

obm_lcm::forward_reply_t answer(Answering& state, const obm_lcm::forward_request_t& request) {
  const auto batch = splitBatch(request.controls, request.vector_count, state.description.control_count,
                                "forward request", "controls");
  for (const auto& controls : batch) checkControls(state, controls, "forward request");
  std::vector<sdk::ForwardResult> results = state.participant.forwardBatch(batch);
  if (results.size() != batch.size())
    throw ProtocolError("forwardBatch() returned " + std::to_string(results.size()) + " results for " +
                        std::to_string(batch.size()) + " control vectors");
  obm_lcm::forward_reply_t reply;
  reply.vector_count = request.vector_count;
  for (auto& result : results) {
    if (result.overlap_values.size() != state.overlap_values)
      throw ProtocolError("forward() returned " + std::to_string(result.overlap_values.size()) +
                          " values, the overlap needs " + std::to_string(state.overlap_values));
    reply.values.insert(reply.values.end(), result.overlap_values.begin(), result.overlap_values.end());
  }
  reply.value_count = static_cast<int32_t>(reply.values.size());
  for (auto& [name, value] : results.back().diagnostics) {
    reply.diagnostic_names.push_back(name);
    reply.diagnostic_values.push_back(value);
  }
  reply.diagnostic_count = static_cast<int32_t>(reply.diagnostic_names.size());
  state.has_field = true;
  return reply;
}

void fill(obm_lcm::forward_request_t& request, const Addressee& to, const std::vector<std::vector<double>>& controls) {
  for (const auto& v : controls)
    if (v.size() != to.peer.control_count)
      throw ProtocolError("forward: " + std::to_string(v.size()) + " controls for " + to.who + ", which has " +
                          std::to_string(to.peer.control_count));
  request.vector_count = static_cast<int32_t>(controls.size());
  request.controls = flatten(controls);
  request.control_count = static_cast<int32_t>(request.controls.size());
}

void check(const obm_lcm::forward_reply_t& reply, const Addressee& from,
           const std::vector<std::vector<double>>& controls) {
  const size_t vectors = controls.size();
  if (reply.vector_count != static_cast<int32_t>(vectors) || reply.values.size() != vectors * from.overlap_values)
    throw ProtocolError(from.who + " returned " + std::to_string(reply.values.size()) + " overlap values for " +
                        std::to_string(vectors) + " control vectors; the overlap cloud needs " +
                        std::to_string(from.overlap_values) + " per vector");
  if (auto bad = checkFinite(reply.values, "overlap value"); !bad.empty())
    throw ProtocolError(from.who + " returned a non-finite forward result: " + bad);
}

// ---- adjoint: gradients of one or several seeds ------------------------------

obm_lcm::adjoint_reply_t answer(Answering& state, const obm_lcm::adjoint_request_t& request) {
  const auto seeds = splitBatch(request.seed, request.vector_count, state.overlap_values, "adjoint request",
                                "seed values");
  if (auto bad = checkFinite(request.seed, "seed"); !bad.empty()) throw InvalidRequest("adjoint request: " + bad);
  const size_t controls = state.description.control_count;
  obm_lcm::adjoint_reply_t reply;
  reply.vector_count = request.vector_count;
  for (const auto& gradient : state.participant.adjointBatch(seeds)) {
    if (gradient.size() != controls)
      throw ProtocolError("adjoint() returned " + std::to_string(gradient.size()) + " values for " +
                          std::to_string(controls) + " controls");
    reply.gradient.insert(reply.gradient.end(), gradient.begin(), gradient.end());
  }
  reply.gradient_count = static_cast<int32_t>(reply.gradient.size());
  return reply;
}

void fill(obm_lcm::adjoint_request_t& request, const Addressee&, const std::vector<std::vector<double>>& seeds) {
  request.vector_count = static_cast<int32_t>(seeds.size());
  request.seed = flatten(seeds);
  request.seed_count = static_cast<int32_t>(request.seed.size());
}

void check(const obm_lcm::adjoint_reply_t& reply, const Addressee& from, const std::vector<std::vector<double>>& seeds) {
  const size_t controls = from.peer.control_count;
  if (reply.vector_count != static_cast<int32_t>(seeds.size()) || reply.gradient.size() != seeds.size() * controls)
    throw ProtocolError(from.who + " returned a gradient of " + std::to_string(reply.gradient.size()) +
                        " entries but announced " + std::to_string(controls) + " controls");
  if (auto bad = checkFinite(reply.gradient, "gradient"); !bad.empty())
    throw ProtocolError(from.who + " returned a non-finite adjoint: " + bad);
}

// ---- evaluate: the field of the last forward at given points -----------------

obm_lcm::evaluate_reply_t answer(Answering& state, const obm_lcm::evaluate_request_t& request) {
  if (request.point_count <= 0 || request.point_coordinate_count != 3 * request.point_count)
    throw InvalidRequest("evaluate request carries " + std::to_string(request.point_coordinate_count) +
                         " coordinates for " + std::to_string(request.point_count) + " points");
  if (auto bad = checkFinite(request.point_coordinates, "point coordinates"); !bad.empty())
    throw InvalidRequest("evaluate request: " + bad);
  if (!state.description.can_evaluate)
    throw ProtocolError("an evaluate request came, but this participant announced can_evaluate = false");
  if (!state.has_field) throw ProtocolError("an evaluate request came before any forward request: there is no field yet");
  obm_lcm::evaluate_reply_t reply;
  reply.field_values = state.participant.evaluate(request.point_coordinates);
  if (reply.field_values.size() != request.point_coordinates.size())
    throw ProtocolError("evaluate() returned " + std::to_string(reply.field_values.size()) + " values for " +
                        std::to_string(request.point_count) + " points");
  if (auto bad = checkFinite(reply.field_values, "evaluated field"); !bad.empty())
    throw NumericalError("evaluate(): " + bad);
  reply.field_value_count = static_cast<int32_t>(reply.field_values.size());
  return reply;
}

void fill(obm_lcm::evaluate_request_t& request, const Addressee& to, const std::vector<double>& points) {
  if (!to.peer.can_evaluate)
    throw ProtocolError(to.who + " cannot evaluate its field at points (it did not announce can_evaluate)");
  if (points.empty() || points.size() % 3 != 0)
    throw ProtocolError("evaluate: " + std::to_string(points.size()) + " coordinates are not 3 per point");
  request.point_coordinates = points;
  request.point_coordinate_count = static_cast<int32_t>(points.size());
  request.point_count = static_cast<int32_t>(points.size() / 3);
}

void check(const obm_lcm::evaluate_reply_t& reply, const Addressee& from, const std::vector<double>& points) {
  if (reply.field_values.size() != points.size())
    throw ProtocolError(from.who + " returned " + std::to_string(reply.field_values.size()) + " field values for " +
                        std::to_string(points.size() / 3) + " points");
  if (auto bad = checkFinite(reply.field_values, "field value"); !bad.empty())
    throw ProtocolError(from.who + " returned a non-finite field: " + bad);
}

// ---- finalize: the optimal controls; the participant writes its outputs ------

obm_lcm::finalize_reply_t answer(Answering& state, const obm_lcm::finalize_request_t& request) {
  // Outputs are written once: a second finalize is not the run's.
  if (state.finalized) throw InvalidRequest("a second finalize request (seq " + std::to_string(request.header.seq) + ")");
  checkControls(state, request.optimal_controls, "finalize request");
  state.participant.finalize(request.optimal_controls);
  state.finalized = true;
  obm::log::info() << "finalized; outputs in " << state.run_dir.string();
  obm_lcm::finalize_reply_t reply;
  reply.outputs = state.run_dir.string();
  return reply;
}

void fill(obm_lcm::finalize_request_t& request, const Addressee&, const std::vector<double>& optimal_controls) {
  request.optimal_controls = optimal_controls;
  request.optimal_control_count = static_cast<int32_t>(optimal_controls.size());
}

// The reply names where the outputs went (the CoordinatorLink logs it).
void check(const obm_lcm::finalize_reply_t&, const Addressee&, const std::vector<double>&) {}

// ---- accuracy: how exactly the following solves need to be made --------------

obm_lcm::accuracy_reply_t answer(Answering& state, const obm_lcm::accuracy_request_t& request) {
  if (!(request.solve_tolerance >= 0 && request.solve_tolerance < 1))
    throw InvalidRequest("accuracy request: solve tolerance " + std::to_string(request.solve_tolerance) +
                         " is not in [0, 1)");
  obm_lcm::accuracy_reply_t reply;
  reply.applied_tolerance = state.participant.setSolveTolerance(request.solve_tolerance);
  return reply;
}

void fill(obm_lcm::accuracy_request_t& request, const Addressee&, double solve_tolerance) {
  if (!(solve_tolerance >= 0 && solve_tolerance < 1))
    throw ProtocolError("accuracy: solve tolerance " + std::to_string(solve_tolerance) + " is not in [0, 1)");
  request.solve_tolerance = solve_tolerance;
}

void check(const obm_lcm::accuracy_reply_t& reply, const Addressee& from, double) {
  if (!(reply.applied_tolerance >= 0 && reply.applied_tolerance < 1))
    throw ProtocolError(from.who + " reports the solve tolerance " + std::to_string(reply.applied_tolerance) +
                        ", not in [0, 1)");
}

}  // namespace obm::protocol::calls
