// The one error type for bad input, and the error for a run that went unstable.
// An InputError always names the file, the line (0 when unknown), the key and what was expected,
// so the CLI can print it as one line: "file.toml:LINE: key 'a.b': expected ..., got ...".
#pragma once
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace pdlab {

class InputError : public std::runtime_error {
public:
  InputError(std::string file, int line, std::string key, std::string message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }
  const std::string& message() const { return message_; }

private:
  std::string file_, key_, message_;
  int line_;
};

// A run stopped because the state is no longer physical (NaN/Inf, energy blow-up).
class UnstableError : public std::runtime_error {
public:
  UnstableError(std::string message, long step, double time)
      : std::runtime_error(std::move(message)), step_(step), time_(time) {}
  long step() const { return step_; }
  double time() const { return time_; }

private:
  long step_;
  double time_;
};

// Levenshtein distance (insertions, deletions, substitutions).
size_t edit_distance(const std::string& a, const std::string& b);
// Levenshtein-nearest candidate, or "" when none is close enough to suggest.

std::string suggest(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace pdlab
