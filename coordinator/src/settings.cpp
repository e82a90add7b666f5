#include "settings.hpp"

#include <algorithm>

#include "method.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::coordinator {

const char* modeName(Mode mode) {
  switch (mode) {
    case Mode::kCoupled: return "coupled";
    case Mode::kNonlocalOnly: return "nonlocal";
    case Mode::kLocalOnly: return "local";
  }
  return "?";
}

namespace {

bool contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::string quotedList(const std::vector<std::string>& names) {
  std::string list;
  for (const auto& name : names) list += (list.empty() ? "\"" : ", \"") + name + "\"";
  return list;
}

// Each method's keys: from [coordinator.<method>], or (deprecated) flat in
// [coordinator]. Every registered method's options are read, so that a
// wrong value is refused whichever method the scene uses.
void readMethodOptions(scene::Table& c, const MethodRegistry& registry, Settings& s) {
  // auto resolves at run time, to subspace unless there is neither a gradient nor a field to substitute.
  const std::string used = s.method == "auto" ? "subspace" : s.method;
  for (const MethodKind& kind : registry.kinds()) {
    scene::Table own = c.subtableOrEmpty(kind.name);
    for (const std::string& key : own.keys()) {
      if (contains(kind.keys, key)) continue;
      for (const auto& [name, flat] : kind.flat_names)
        if (flat == key) own.fail(key, "write it as '" + name + "' in [coordinator." + kind.name + "]");
      std::vector<std::string> others;  // the methods whose key it is, by its name there or its flat name
      for (const MethodKind& other : registry.kinds()) {
        bool theirs = contains(other.keys, key);
        for (const auto& [name, flat] : other.flat_names) theirs = theirs || flat == key;
        if (theirs) others.push_back(other.name);
      }
      if (!others.empty())
        own.fail(key, "is a key of method " + quotedList(others) + " ([coordinator." + others.front() +
                          "]), not of \"" + kind.name + "\"");
    }
    for (const auto& [name, flat] : kind.flat_names)
      if (own.has(name) && c.has(flat))
        c.fail(flat, "given twice: here (deprecated) and as " + name + " in [coordinator." + kind.name + "]");
    MethodTable source(own, &c, kind.flat_names);
    s.method_options[kind.name] = kind.read(source);
    own.finish();
  }
  // The flat keys of the methods' own settings still work, with a line saying where they go now.
  std::map<std::string, std::vector<std::string>> owners;  // flat key -> the methods that read it
  std::map<std::string, std::string> new_name;
  for (const MethodKind& kind : registry.kinds())
    for (const auto& [name, flat] : kind.flat_names) {
      owners[flat].push_back(kind.name);
      new_name[flat] = name;
    }
  for (const auto& [flat, methods] : owners) {
    if (!c.has(flat)) continue;
    if (contains(methods, used))
      obm::log::warning() << c.location(flat) << ": deprecated; write it as " << new_name[flat] << " in [coordinator."
                          << used << "]";
    else
      obm::log::warning() << c.location(flat) << ": a key of method " << quotedList(methods)
                          << ", which this scene does not use (method = \"" << s.method
                          << "\"); it has no effect (write it in [coordinator." << methods.front()
                          << "] to keep it for that method)";
  }
}

void readCoordinator(scene::Table& c, const MethodRegistry& registry, Settings& s) {
  std::vector<std::string> methods = registry.names();
  methods.insert(methods.begin(), "auto");
  s.method = c.choice("method", methods, s.method);
  s.start = c.choice("start", {"auto", "substitution", "zero"}, s.start);
  s.regularization = c.nonNegativeNumber("regularization", s.regularization);
  s.change_tolerance = c.positiveNumber("change_tolerance", s.change_tolerance);
  if (s.change_tolerance >= 1) c.fail("change_tolerance", "must be below 1");
  s.change_window = c.positiveInteger("change_window", s.change_window);
  s.gradient = c.choice("gradient", {"auto", "adjoint", "finite_difference", "none"}, s.gradient);
  s.without_adjoint = c.choice("without_adjoint", {"finite_difference", "derivative_free"}, s.without_adjoint);
  s.gradient_tolerance = c.positiveNumber("gradient_tolerance", s.gradient_tolerance);
  s.solve_tolerance_factor = c.nonNegativeNumber("solve_tolerance_factor", s.solve_tolerance_factor);
  s.loosest_solve_tolerance = c.positiveNumber("loosest_solve_tolerance", s.loosest_solve_tolerance);
  if (s.loosest_solve_tolerance > 1e-2)
    c.fail("loosest_solve_tolerance", "must be at most 1e-2: a looser solve is no solve");
  if (c.has("loosest_solve_tolerance") && s.solve_tolerance_factor == 0)
    c.fail("loosest_solve_tolerance", "only with solve_tolerance_factor > 0 (inexact solves are off)");
  s.objective_tolerance = c.positiveNumber("objective_tolerance", s.objective_tolerance);
  s.max_evaluations = c.positiveInteger("max_evaluations", s.max_evaluations);
  s.check_gradient = c.flag("check_gradient", s.check_gradient);
  s.write_checkpoint = c.flag("write_checkpoint", s.write_checkpoint);
  readMethodOptions(c, registry, s);
  c.finish();
}

}  // namespace

Settings Settings::read(scene::Scene& scene) { return read(scene, MethodRegistry::global()); }

Settings Settings::read(scene::Scene& scene, const MethodRegistry& registry) {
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

  // Every key of [coordinator] has a default: the section may be left out.
  scene::Table coordinator = scene.sectionOrEmpty("coordinator");
  readCoordinator(coordinator, registry, s);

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
