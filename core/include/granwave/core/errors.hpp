// Error types shared by every module. Bad input is an InputError (the CLI maps it to exit
// code 2); a run that starts but cannot finish is a RunError (exit code 1). Both carry a
// message written for the user: file, key, value, rule and, where possible, a remedy.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace granwave {

// One problem found while validating an input: "where: key = value: rule".
struct Problem {
  std::string where;  // file name (or "--option" for a command-line value)
  std::string key;    // dotted key, e.g. "drive.amplitude_d"
  std::string value;  // the offending value as the user wrote it
  std::string rule;   // what it must satisfy, with a remedy where one helps
  [[nodiscard]] std::string str() const;
};

// Invalid input: every problem found, not just the first.
class InputError : public std::runtime_error {
 public:
  explicit InputError(std::vector<Problem> problems);
  explicit InputError(const std::string& message);
  [[nodiscard]] const std::vector<Problem>& problems() const { return problems_; }

 private:
  std::vector<Problem> problems_;
};

// A run that failed after its input was accepted (numerical failure, solver divergence,
// fit that did not converge, I/O failure while writing results).
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace granwave
