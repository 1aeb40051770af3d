// Implementation of the REPL's value printer.
#include "shell/pretty_print.h"

#include <algorithm>
#include <cstdio>
#include <set>
#include <vector>

namespace tp::shell {
namespace {

bool is_identifier(const char* s, size_t n) {
  static const std::set<std::string> keywords = {
      "and",      "break",  "do",   "else", "elseif", "end",  "false", "for",
      "function", "goto",   "if",   "in",   "local",  "nil",  "not",   "or",
      "repeat",   "return", "then", "true", "until",  "while"};
  if (n == 0) return false;
  for (size_t i = 0; i < n; ++i) {
    const char c = s[i];
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' ||
                    (i > 0 && c >= '0' && c <= '9');
    if (!ok) return false;
  }
  return !keywords.count(std::string(s, n));
}

std::string quote(const char* s, size_t n) {
  std::string out = "\"";
  for (size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\%d", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  return out + "\"";
}

class Printer {
 public:
  Printer(lua_State* L, const PrettyOptions& o) : L_(L), o_(o) {}

  std::string value(int idx, int depth, int indent) {
    idx = lua_absindex(L_, idx);
    switch (lua_type(L_, idx)) {
      case LUA_TSTRING: {
        size_t n = 0;
        const char* s = lua_tolstring(L_, idx, &n);
        return quote(s, n);
      }
      case LUA_TTABLE:
        if (!luaL_getmetafield(L_, idx, "__tostring")) return table(idx, depth, indent);
        lua_pop(L_, 1);
        [[fallthrough]];
      default: {
        // luaL_tolstring honours __tostring and __name; it can raise if __tostring does.
        const char* s = luaL_tolstring(L_, idx, nullptr);
        std::string out = s ? s : "?";
        lua_pop(L_, 1);
        return out;
      }
    }
  }

 private:
  std::string key(int idx) {
    if (lua_type(L_, idx) == LUA_TSTRING) {
      size_t n = 0;
      const char* s = lua_tolstring(L_, idx, &n);
      if (is_identifier(s, n)) return std::string(s, n);
    }
    return "[" + value(idx, o_.max_depth, 0) + "]";
  }

  std::string table(int idx, int depth, int indent) {
    const void* id = lua_topointer(L_, idx);
    if (seen_.count(id)) return "<cycle>";
    if (depth >= o_.max_depth) return lua_next_empty(idx) ? "{}" : "{...}";
    seen_.insert(id);
    // Array part first (1..n in order), then the other keys sorted by their printed form.
    const lua_Integer n = static_cast<lua_Integer>(lua_rawlen(L_, idx));
    std::vector<std::string> items;
    size_t total = 0;
    for (lua_Integer i = 1; i <= n; ++i, ++total) {
      if (static_cast<int>(items.size()) >= o_.max_items) continue;
      lua_rawgeti(L_, idx, i);
      items.push_back(value(-1, depth + 1, indent + 2));
      lua_pop(L_, 1);
    }
    std::vector<std::pair<std::string, std::string>> named;
    lua_pushnil(L_);
    while (lua_next(L_, idx) != 0) {
      const bool in_array =
          lua_isinteger(L_, -2) && lua_tointeger(L_, -2) >= 1 && lua_tointeger(L_, -2) <= n;
      if (!in_array) {
        ++total;
        lua_pushvalue(L_, -2);  // printing a key must not convert the one lua_next uses
        std::string k = key(lua_gettop(L_));
        lua_pop(L_, 1);
        named.emplace_back(std::move(k), std::string());
        named.back().second = value(-1, depth + 1, indent + 2);
      }
      lua_pop(L_, 1);
    }
    seen_.erase(id);
    std::sort(named.begin(), named.end());
    for (auto& [k, v] : named) {
      if (static_cast<int>(items.size()) >= o_.max_items) break;
      items.push_back(k + " = " + v);
    }
    if (total > items.size()) {
      items.push_back("... (" + std::to_string(total - items.size()) + " more)");
    }
    if (items.empty()) return "{}";
    std::string one = "{";
    for (size_t i = 0; i < items.size(); ++i) one += (i ? ", " : "") + items[i];
    one += "}";
    if (static_cast<int>(one.size()) + indent <= o_.width && one.find('\n') == std::string::npos) {
      return one;
    }
    std::string pad(static_cast<size_t>(indent + 2), ' ');
    std::string out = "{\n";
    for (size_t i = 0; i < items.size(); ++i) {
      out += pad + items[i] + (i + 1 < items.size() ? ",\n" : "\n");
    }
    return out + std::string(static_cast<size_t>(indent), ' ') + "}";
  }

  bool lua_next_empty(int idx) {
    lua_pushnil(L_);
    if (lua_next(L_, idx) == 0) return true;
    lua_pop(L_, 2);
    return false;
  }

  lua_State* L_;
  PrettyOptions o_;
  std::set<const void*> seen_;
};

}  // namespace

std::string pretty(lua_State* L, int idx, const PrettyOptions& options) {
  Printer p(L, options);
  return p.value(idx, 0, 0);
}

}  // namespace tp::shell
