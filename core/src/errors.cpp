#include "granwave/core/errors.hpp"

namespace granwave {

std::string Problem::str() const {
  std::string s = where;
  if (!key.empty()) s += ": " + key;
  if (!value.empty()) s += " = " + value;
  s += ": " + rule;
  return s;
}

namespace {
std::string join(const std::vector<Problem>& problems) {
  std::string s;
  for (std::size_t i = 0; i < problems.size(); ++i) {
    if (i) s += '\n';
    s += problems[i].str();
  }
  return s;
}
}  // namespace

InputError::InputError(std::vector<Problem> problems)
    : std::runtime_error(join(problems)), problems_(std::move(problems)) {}

InputError::InputError(const std::string& message) : std::runtime_error(message) {}

}  // namespace granwave
