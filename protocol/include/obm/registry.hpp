#pragma once
// Named kinds of a choice a scene makes (a coordinator method, an FE linear
// solver): each kind has a `name`, a `read` of its options and a `make`.
// The registry keeps them in the order they were added and refuses a second
// kind of a name, a reserved name and a kind without read or make.
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace obm {

template <class Kind>
class Registry {
 public:
  // `what` names the choice in errors ("coordinator method"); `reserved`
  // are words of the scene key that are no kind ("auto").
  // `kinds` are added in their order.
  explicit Registry(std::string what, std::vector<std::string> reserved = {}, std::vector<Kind> kinds = {})
      : what_(std::move(what)), reserved_(std::move(reserved)) {
    for (Kind& kind : kinds) add(std::move(kind));
  }

  void add(Kind kind) {
    bool taken = kind.name.empty() || find(kind.name);
    for (const auto& word : reserved_) taken = taken || kind.name == word;
    if (taken) throw std::logic_error(what_ + " '" + kind.name + "' registered twice or under a reserved name");
    if (!kind.read || !kind.make) throw std::logic_error(what_ + " '" + kind.name + "' lacks read or make");
    kinds_.push_back(std::move(kind));
  }
  const Kind* find(std::string_view name) const {
    for (const auto& kind : kinds_)
      if (kind.name == name) return &kind;
    return nullptr;
  }
  std::vector<std::string> names() const {  // in the order they were added
    std::vector<std::string> names;
    for (const auto& kind : kinds_) names.push_back(kind.name);
    return names;
  }
  const std::vector<Kind>& kinds() const { return kinds_; }

 private:
  std::string what_;
  std::vector<std::string> reserved_;
  std::vector<Kind> kinds_;
};

}  // namespace obm
