// Validated key=value configuration shared by every layer: unknown keys and out-of-range values are
// errors.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace tp {

// Thrown for any invalid configuration; the message always names the key and what is allowed.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A flat map of option values. Readers declare each key with its default and allowed range at
// the point of use; reject_unknown() then reports any key that no reader consumed, so a typo in
// a script never silently falls back to a default.
class Config {
 public:
  using Value = std::variant<bool, double, std::string, std::vector<double>>;

  Config() = default;

  void set(const std::string& key, Value v) { values_[key] = std::move(v); }
  // Sets a value given as command-line text: "true"/"false" as a flag, a number as a number,
  // anything else as text.
  void set_parsed(const std::string& key, const std::string& text);
  bool has(const std::string& key) const { return values_.count(key) != 0; }
  const std::map<std::string, Value>& values() const { return values_; }

  // Each reader marks the key as used and validates it.
  double number(const std::string& key, double def, double lo, double hi) const;
  int64_t integer(const std::string& key, int64_t def, int64_t lo, int64_t hi) const;
  bool flag(const std::string& key, bool def) const;
  std::string choice(const std::string& key, const std::string& def,
                     const std::vector<std::string>& allowed) const;
  std::string text(const std::string& key, const std::string& def) const;
  std::vector<double> numbers(const std::string& key, const std::vector<double>& def, double lo,
                              double hi) const;

  // Throws ConfigError listing every key that was set but never read, with the known keys.
  void reject_unknown(std::string_view context) const;

  // The subset of keys starting with `prefix.`, with the prefix removed.
  Config section(const std::string& prefix) const;

  // Deterministic JSON object (keys sorted) of every value, for the results store.
  std::string to_json() const;

 private:
  std::map<std::string, Value> values_;
  mutable std::set<std::string> used_;
  mutable std::set<std::string> known_;
};

}  // namespace tp
