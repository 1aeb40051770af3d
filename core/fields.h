// A definition's fields listed once: the per-type pieces that turn one X-macro field list into
// the struct, its Config reader, its checkpoint record and its conversions.
//
// A list is X(type, member, config key, default, lo, hi). The config key is nullptr for a field
// that is not read by the generic reader (sizes taken from the env, seeds derived from another
// one, options with a reading of their own); the definition reads those by hand beside its list.
// lo/hi bound numbers only.
//
// An enum E takes part by declaring `field_names(E)` next to it (found by argument-dependent
// lookup): its values' names in enumerator order, which are its Config choices, its checkpoint
// form and its Lua form.
#pragma once

#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/bytes.h"
#include "core/config.h"
#include "core/json.h"

// The struct members of a field list: TP_SOME_FIELDS(TP_FIELD_DECLARE) inside the struct.
#define TP_FIELD_DECLARE(type, name, key, init, lo, hi) type name = init;
// visit_fields(def, f) calls f(member name, config key or nullptr, member, lo, hi) for every
// field in list order, on a const or a mutable definition.
#define TP_FIELD_VISIT(type, name, key, init, lo, hi) f(#name, key, d.name, lo, hi);
#define TP_FIELD_VISITORS(Def, LIST)       \
  template <class F>                       \
  void visit_fields(Def& d, F&& f) {       \
    LIST(TP_FIELD_VISIT)                   \
  }                                        \
  template <class F>                       \
  void visit_fields(const Def& d, F&& f) { \
    LIST(TP_FIELD_VISIT)                   \
  }

namespace tp {

template <class E>
concept NamedEnum = std::is_enum_v<E> && requires(E e) {
  { field_names(e) } -> std::convertible_to<std::span<const char* const>>;
};

template <NamedEnum E>
const char* enum_name(E v) {
  const std::span<const char* const> names = field_names(E{});
  const auto i = static_cast<size_t>(v);
  return i < names.size() ? names[i] : "?";
}

template <NamedEnum E>
std::optional<E> enum_from_name(std::string_view s) {
  const std::span<const char* const> names = field_names(E{});
  for (size_t i = 0; i < names.size(); ++i)
    if (s == names[i]) return static_cast<E>(i);
  return std::nullopt;
}

// ---- Config reading: each field defaults to its current value ----
inline void read_field(const Config& c, const char* key, double& v, double lo, double hi) {
  v = c.number(key, v, lo, hi);
}
inline void read_field(const Config& c, const char* key, int& v, int64_t lo, int64_t hi) {
  v = static_cast<int>(c.integer(key, v, lo, hi));
}
inline void read_field(const Config& c, const char* key, uint64_t& v, int64_t lo, int64_t hi) {
  v = static_cast<uint64_t>(c.integer(key, static_cast<int64_t>(v), lo, hi));
}
inline void read_field(const Config& c, const char* key, bool& v, double, double) {
  v = c.flag(key, v);
}
// A list of whole numbers (layer widths): at least one element, each in [lo, hi].
inline void read_field(const Config& c, const char* key, std::vector<int>& v, int64_t lo,
                       int64_t hi) {
  const std::vector<double> read =
      c.numbers(key, std::vector<double>(v.begin(), v.end()), double(lo), double(hi));
  if (read.empty())
    throw ConfigError(std::string("config key '") + key + "' must list at least one layer width");
  std::vector<int> out;
  for (double x : read) {
    if (x != std::floor(x))
      throw ConfigError(std::string("config key '") + key + "' must hold integers");
    out.push_back(static_cast<int>(x));
  }
  v = std::move(out);
}
template <NamedEnum E>
void read_field(const Config& c, const char* key, E& v, double, double) {
  const std::span<const char* const> names = field_names(E{});
  v = *enum_from_name<E>(
      c.choice(key, enum_name(v), std::vector<std::string>(names.begin(), names.end())));
}

// Every field of `d` that has a config key, in list order.
template <class D>
void read_config_fields(const Config& c, D& d) {
  visit_fields(d, [&](const char* name, const char* key, auto& v, auto lo, auto hi) {
    if (!key) return;
    if constexpr (requires { read_field(c, key, v, lo, hi); }) {
      read_field(c, key, v, lo, hi);
    } else {
      throw std::logic_error(std::string("field '") + name +
                             "' has a config key but no generic reader; give it nullptr");
    }
  });
}

// Sets the one field of `d` whose config key is `key` from `c[key]`, read and checked as the
// Config reader reads it at construction (the same range, the same error); false when no field
// of `d` has that key. What changes a live learner's option (agent:set, an anneal) goes through
// the field's own declaration.
template <class D>
bool set_field_by_key(D& d, const Config& c, std::string_view key) {
  bool found = false;
  visit_fields(d, [&](const char*, const char* k, auto& v, auto lo, auto hi) {
    if (!k || key != k) return;
    if constexpr (requires { read_field(c, k, v, lo, hi); }) {
      read_field(c, k, v, lo, hi);
      found = true;
    }
  });
  return found;
}

// The [lo, hi] the field of `d` with config key `key` declares, if `d` has a numeric one.
template <class D>
std::optional<std::pair<double, double>> field_range(const D& d, std::string_view key) {
  std::optional<std::pair<double, double>> out;
  visit_fields(d, [&](const char*, const char* k, const auto& v, auto lo, auto hi) {
    using V = std::decay_t<decltype(v)>;
    if constexpr (std::is_arithmetic_v<V> && !std::is_same_v<V, bool>)
      if (k && key == k) out = std::pair<double, double>(double(lo), double(hi));
  });
  return out;
}

// ---- Checkpoint bytes of one value ----
inline void put_field(ByteWriter& w, double v) {
  w.put<double>(v);
}
inline void put_field(ByteWriter& w, int v) {
  w.put<int32_t>(v);
}
inline void put_field(ByteWriter& w, uint64_t v) {
  w.put<uint64_t>(v);
}
inline void put_field(ByteWriter& w, bool v) {
  w.put<uint8_t>(v ? 1 : 0);
}
inline void put_field(ByteWriter& w, const std::vector<int>& v) {
  w.put_vector(v);
}
template <NamedEnum E>
void put_field(ByteWriter& w, E v) {
  w.put_string(enum_name(v));
}
inline void get_field(ByteReader& r, double& v) {
  v = r.get<double>();
}
inline void get_field(ByteReader& r, int& v) {
  v = r.get<int32_t>();
}
inline void get_field(ByteReader& r, uint64_t& v) {
  v = r.get<uint64_t>();
}
inline void get_field(ByteReader& r, bool& v) {
  v = r.get<uint8_t>() != 0;
}
inline void get_field(ByteReader& r, std::vector<int>& v) {
  v = r.get_vector<int>();
}
template <NamedEnum E>
void get_field(ByteReader& r, E& v) {
  const std::string s = r.get_string();
  const std::optional<E> e = enum_from_name<E>(s);
  if (!e) throw std::runtime_error("unknown value '" + s + "'");
  v = *e;
}

// A definition in a checkpoint, as a record: the number of fields, then each field's member
// name and its value's bytes. The reader matches names, so a field added to a list later is
// simply absent from older records and keeps its default; a new field's default must therefore
// be the behaviour from before it existed. A name the reader does not know (a newer build's
// field) or a value of the wrong size is an error, never a silent misreading.
template <class D>
void write_field_record(ByteWriter& w, const D& d) {
  ByteWriter body;
  uint64_t n = 0;
  visit_fields(d, [&](const char* name, const char*, const auto& v, auto, auto) {
    ByteWriter value;
    put_field(value, v);
    body.put_string(name);
    body.put_vector(value.bytes());
    ++n;
  });
  w.put<uint64_t>(n);
  const std::vector<uint8_t>& b = body.bytes();
  w.bytes().insert(w.bytes().end(), b.begin(), b.end());
}

// Every number of `d` (each element of a list) inside the [lo, hi] its list gives (lo == hi means
// unbounded), every enum one of its names: what a Config reading guarantees, checked on a
// definition decoded from bytes, so a damaged checkpoint cannot order a billion epochs.
template <class D>
void check_field_ranges(const D& d, const std::string& what) {
  visit_fields(d, [&](const char* name, const char*, const auto& v, auto lo, auto hi) {
    using V = std::decay_t<decltype(v)>;
    const auto check = [&](double x) {
      if (double(lo) == double(hi)) return;
      if (!(x >= double(lo) && x <= double(hi)))
        throw std::runtime_error(what + " field '" + name + "' = " + shortest_number(x) +
                                 " is outside [" + shortest_number(double(lo)) + ", " +
                                 shortest_number(double(hi)) + "] (damaged file?)");
    };
    if constexpr (NamedEnum<V>) {
      if (static_cast<size_t>(v) >= field_names(V{}).size())
        throw std::runtime_error(what + " field '" + name + "' holds no known value");
    } else if constexpr (std::is_same_v<V, std::vector<int>>) {
      for (int x : v) check(double(x));
    } else if constexpr (std::is_arithmetic_v<V> && !std::is_same_v<V, bool>) {
      check(double(v));
    }
  });
}

// `what` names the record in errors ("PPO checkpoint: network").
template <class D>
void read_field_record(ByteReader& r, D& d, const std::string& what) {
  const uint64_t n = r.get<uint64_t>();
  std::map<std::string, std::vector<uint8_t>> values;
  for (uint64_t k = 0; k < n; ++k) {
    std::string name = r.get_string();
    std::vector<uint8_t> bytes = r.get_vector<uint8_t>();
    if (!values.emplace(std::move(name), std::move(bytes)).second)
      throw std::runtime_error(what + ": a field is stored twice");
  }
  std::set<std::string> known;
  visit_fields(d, [&](const char* name, const char*, auto& v, auto, auto) {
    known.insert(name);
    const auto it = values.find(name);
    if (it == values.end()) return;
    try {
      ByteReader fr(it->second, "its value");
      get_field(fr, v);
      fr.expect_done();
    } catch (const std::exception& e) {
      throw std::runtime_error(what + " field '" + name + "': " + e.what());
    }
  });
  for (const auto& [name, bytes] : values)
    if (!known.count(name))
      throw std::runtime_error(what + ": unknown field '" + name + "' (written by a newer build?)");
  check_field_ranges(d, what);
}

// ---- Config values (a definition as a table of options, e.g. for the results store) ----
inline Config::Value config_value(double v) {
  return v;
}
inline Config::Value config_value(int v) {
  return static_cast<double>(v);
}
inline Config::Value config_value(uint64_t v) {
  return static_cast<double>(v);
}
inline Config::Value config_value(bool v) {
  return v;
}
inline Config::Value config_value(const std::vector<int>& v) {
  return std::vector<double>(v.begin(), v.end());
}
template <NamedEnum E>
Config::Value config_value(E v) {
  return std::string(enum_name(v));
}

// Sets every field of `d` that has a config key into `c` under that key.
template <class D>
void config_fields(const D& d, Config& c) {
  visit_fields(d, [&](const char*, const char* key, const auto& v, auto, auto) {
    if (key) c.set(key, config_value(v));
  });
}

}  // namespace tp
