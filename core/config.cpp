// Config reading, validation and JSON export.
#include "core/config.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "core/json.h"

namespace tp {
namespace {

std::string fmt(double v) {
  return shortest_number(v);
}

std::string range_text(double lo, double hi) {
  return "[" + fmt(lo) + ", " + fmt(hi) + "]";
}

const char* type_name(const Config::Value& v) {
  switch (v.index()) {
    case 0:
      return "boolean";
    case 1:
      return "number";
    case 2:
      return "string";
    default:
      return "list of numbers";
  }
}

void json_string(std::ostringstream& os, const std::string& s) {
  os << json_quote(s);
}

void json_number(std::ostringstream& os, double v) {
  std::string s;
  append_json_number(s, v);  // config values are range-checked, so null (NaN/Inf) is rare
  os << s;
}

}  // namespace

void Config::set_parsed(const std::string& key, const std::string& text) {
  if (text == "true" || text == "false") {
    set(key, text == "true");
    return;
  }
  char* end = nullptr;
  const double d = std::strtod(text.c_str(), &end);
  if (!text.empty() && end && *end == '\0') {
    set(key, d);
  } else {
    set(key, text);
  }
}

double Config::number(const std::string& key, double def, double lo, double hi) const {
  known_.insert(key);
  auto it = values_.find(key);
  if (it == values_.end()) return def;
  used_.insert(key);
  const double* v = std::get_if<double>(&it->second);
  if (!v) {
    throw ConfigError("config key '" + key + "' must be a number in " + range_text(lo, hi) +
                      ", got a " + type_name(it->second));
  }
  if (!(std::isfinite(*v) && *v >= lo && *v <= hi)) {
    throw ConfigError("config key '" + key + "' = " + fmt(*v) + " is out of range; allowed " +
                      range_text(lo, hi));
  }
  return *v;
}

int64_t Config::integer(const std::string& key, int64_t def, int64_t lo, int64_t hi) const {
  double v =
      number(key, static_cast<double>(def), static_cast<double>(lo), static_cast<double>(hi));
  if (v != std::floor(v)) {
    throw ConfigError("config key '" + key + "' = " + fmt(v) + " must be a whole number in " +
                      range_text(static_cast<double>(lo), static_cast<double>(hi)));
  }
  return static_cast<int64_t>(v);
}

bool Config::flag(const std::string& key, bool def) const {
  known_.insert(key);
  auto it = values_.find(key);
  if (it == values_.end()) return def;
  used_.insert(key);
  if (const bool* b = std::get_if<bool>(&it->second)) return *b;
  if (const double* d = std::get_if<double>(&it->second)) {
    if (*d == 0.0 || *d == 1.0) return *d != 0.0;  // key=1 / key=0 from a command line
  }
  if (const std::string* s = std::get_if<std::string>(&it->second)) {
    if (*s == "true") return true;
    if (*s == "false") return false;
  }
  throw ConfigError("config key '" + key + "' must be a boolean (true/false), got a " +
                    type_name(it->second));
}

std::string Config::choice(const std::string& key, const std::string& def,
                           const std::vector<std::string>& allowed) const {
  known_.insert(key);
  auto it = values_.find(key);
  if (it == values_.end()) return def;
  used_.insert(key);
  const std::string* s = std::get_if<std::string>(&it->second);
  std::string list;
  for (size_t i = 0; i < allowed.size(); ++i) list += (i ? " | " : "") + allowed[i];
  if (!s) {
    throw ConfigError("config key '" + key + "' must be one of " + list + ", got a " +
                      type_name(it->second));
  }
  for (const auto& a : allowed)
    if (a == *s) return *s;
  throw ConfigError("config key '" + key + "' = '" + *s + "' is not allowed; choose one of " +
                    list);
}

std::string Config::text(const std::string& key, const std::string& def) const {
  known_.insert(key);
  auto it = values_.find(key);
  if (it == values_.end()) return def;
  used_.insert(key);
  if (const std::string* s = std::get_if<std::string>(&it->second)) return *s;
  if (const double* d = std::get_if<double>(&it->second)) return fmt(*d);
  throw ConfigError("config key '" + key + "' must be a string, got a " + type_name(it->second));
}

std::vector<double> Config::numbers(const std::string& key, const std::vector<double>& def,
                                    double lo, double hi) const {
  known_.insert(key);
  auto it = values_.find(key);
  if (it == values_.end()) return def;
  used_.insert(key);
  std::vector<double> out;
  if (const double* d = std::get_if<double>(&it->second)) {
    out.push_back(*d);
  } else if (const auto* v = std::get_if<std::vector<double>>(&it->second)) {
    out = *v;
  } else {
    throw ConfigError("config key '" + key + "' must be a list of numbers in " +
                      range_text(lo, hi) + ", got a " + type_name(it->second));
  }
  for (size_t i = 0; i < out.size(); ++i) {
    if (!(std::isfinite(out[i]) && out[i] >= lo && out[i] <= hi)) {
      throw ConfigError("config key '" + key + "'[" + std::to_string(i + 1) + "] = " + fmt(out[i]) +
                        " is out of range; allowed " + range_text(lo, hi));
    }
  }
  return out;
}

void Config::reject_unknown(std::string_view context) const {
  std::string bad;
  for (const auto& [k, v] : values_) {
    if (!used_.count(k)) bad += (bad.empty() ? "'" : ", '") + k + "'";
  }
  if (bad.empty()) return;
  std::string known;
  for (const auto& k : known_) known += (known.empty() ? "" : ", ") + k;
  throw ConfigError("unknown config key " + bad + " for " + std::string(context) +
                    (known.empty() ? std::string() : "; known keys: " + known));
}

Config Config::section(const std::string& prefix) const {
  Config out;
  const std::string p = prefix + ".";
  for (const auto& [k, v] : values_) {
    if (k.compare(0, p.size(), p) == 0) {
      out.values_[k.substr(p.size())] = v;
      used_.insert(k);
    }
  }
  return out;
}

std::string Config::to_json() const {
  std::ostringstream os;
  os << '{';
  bool first = true;
  for (const auto& [k, v] : values_) {
    if (!first) os << ',';
    first = false;
    json_string(os, k);
    os << ':';
    switch (v.index()) {
      case 0:
        os << (std::get<bool>(v) ? "true" : "false");
        break;
      case 1:
        json_number(os, std::get<double>(v));
        break;
      case 2:
        json_string(os, std::get<std::string>(v));
        break;
      default: {
        os << '[';
        const auto& xs = std::get<std::vector<double>>(v);
        for (size_t i = 0; i < xs.size(); ++i) {
          if (i) os << ',';
          json_number(os, xs[i]);
        }
        os << ']';
      }
    }
  }
  os << '}';
  return os.str();
}

}  // namespace tp
