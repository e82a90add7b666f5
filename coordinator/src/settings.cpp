#include "settings.hpp"

#include "obm/errors.hpp"

namespace obm::coordinator {

const char* modeName(Mode mode) {
  switch (mode) {
    case Mode::kCoupled: return "coupled";
    case Mode::kNonlocalOnly: return "nonlocal";
    case Mode::kLocalOnly: return "local";
  }
  return "?";
}

Settings Settings::read(scene::Scene& scene) {
  scene.checkTopLevel();
  Settings s;
  scene::Table head = scene.requireSection("scene");
  s.scene_name = head.text("name");
  head.text("description", "");
  std::string mode = head.choice("mode", {"coupled", "nonlocal", "local"}, "coupled");
  s.mode = mode == "coupled" ? Mode::kCoupled : mode == "nonlocal" ? Mode::kNonlocalOnly : Mode::kLocalOnly;
  head.text("units", "");
  head.finish();

  if (s.mode != Mode::kLocalOnly && !scene.hasSection("pd") && !scene.hasSection("participant"))
    throw ConfigError(scene.fileName() + ": mode '" + mode + "' needs a [pd] section");
  if (s.mode != Mode::kNonlocalOnly && !scene.hasSection("fe") && !scene.hasSection("participant"))
    throw ConfigError(scene.fileName() + ": mode '" + mode + "' needs an [fe] section");

  if (auto c = scene.section("coordinator")) {
    s.method = c->choice("method", {"auto", "subspace", "cgls", "lbfgs", "least_squares"}, s.method);
    s.start = c->choice("start", {"auto", "substitution", "zero"}, s.start);
    s.substitution_sweeps = c->positiveInteger("substitution_sweeps", s.substitution_sweeps);
    s.gradient_every = c->nonNegativeInteger("gradient_every", s.gradient_every);
    s.diagnose_every = c->nonNegativeInteger("diagnose_every", s.diagnose_every);
    s.subspace_memory = c->positiveInteger("subspace_memory", s.subspace_memory);
    if (s.subspace_memory < 4) c->fail("subspace_memory", "must be at least 4");
    if (c->has("rigid_motions") && s.method != "auto" && s.method != "subspace")
      c->fail("rigid_motions", "applies to method = \"subspace\" (the default) only, not \"" + s.method + "\"");
    s.rigid_motions = c->flag("rigid_motions", s.rigid_motions);
    s.regularization = c->nonNegativeNumber("regularization", s.regularization);
    s.change_tolerance = c->positiveNumber("change_tolerance", s.change_tolerance);
    if (s.change_tolerance >= 1) c->fail("change_tolerance", "must be below 1");
    s.change_window = c->positiveInteger("change_window", s.change_window);
    s.diagnose_iterates = c->flag("diagnose_iterates", s.diagnose_iterates);
    s.least_squares_memory_gib = c->positiveNumber("least_squares_memory_gib", s.least_squares_memory_gib);
    s.least_squares_rcond = c->positiveNumber("least_squares_rcond", s.least_squares_rcond);
    if (s.least_squares_rcond >= 1) c->fail("least_squares_rcond", "must be below 1");
    s.batch_size = c->positiveInteger("batch_size", s.batch_size);
    s.gradient = c->choice("gradient", {"auto", "adjoint", "finite_difference", "none"}, s.gradient);
    s.without_adjoint =
        c->choice("without_adjoint", {"finite_difference", "derivative_free"}, s.without_adjoint);
    s.gradient_tolerance = c->positiveNumber("gradient_tolerance", s.gradient_tolerance);
    s.objective_tolerance = c->positiveNumber("objective_tolerance", s.objective_tolerance);
    s.step_tolerance = c->positiveNumber("step_tolerance", s.step_tolerance);
    s.max_evaluations = c->positiveInteger("max_evaluations", s.max_evaluations);
    s.lbfgs_memory = c->positiveInteger("lbfgs_memory", s.lbfgs_memory);
    s.check_gradient = c->flag("check_gradient", s.check_gradient);
    s.write_checkpoint = c->flag("write_checkpoint", s.write_checkpoint);
    c->finish();
  } else if (s.mode == Mode::kCoupled) {
    scene.requireSection("coordinator");
  }

  if (auto b = scene.section("bus")) {
    auto& t = s.transport;
    t.heartbeat_timeout = b->positiveNumber("heartbeat_timeout", t.heartbeat_timeout);
    t.retry_interval = b->positiveNumber("retry_interval", t.retry_interval);
    t.request_timeout = b->positiveNumber("request_timeout", t.request_timeout);
    t.setup_timeout = b->positiveNumber("setup_timeout", t.setup_timeout);
    t.drop_probability = b->nonNegativeNumber("drop_probability", t.drop_probability);
    if (t.drop_probability >= 0.9) b->fail("drop_probability", "must be below 0.9");
    if (t.retry_interval >= t.heartbeat_timeout)
      b->fail("retry_interval", "must be shorter than heartbeat_timeout");
    b->finish();
  }

  if (auto l = scene.section("launcher")) {
    s.nonlocal_program = l->text("nonlocal", s.nonlocal_program);
    s.local_program = l->text("local", s.local_program);
    if (l->has("nonlocal_args")) s.nonlocal_args = l->texts("nonlocal_args");
    if (l->has("local_args")) s.local_args = l->texts("local_args");
    if (l->has("np_nonlocal")) s.nonlocal_ranks = l->positiveInteger("np_nonlocal", 1);
    if (l->has("np_local")) s.local_ranks = l->positiveInteger("np_local", 1);
    l->finish();
  }
  return s;
}

}  // namespace obm::coordinator
