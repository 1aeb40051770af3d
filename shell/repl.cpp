// Implementation of the REPL on top of libedit's readline interface.
#include "shell/repl.h"

#include <editline/readline.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <set>

#include "shell/lua_modules.h"
#include "shell/lua_state.h"
#include "shell/pretty_print.h"
#include "store/results_store.h"

namespace tp::shell {
namespace {

lua_State* g_completion_state = nullptr;
constexpr const char* kPrompt = "> ";
constexpr const char* kContinuationPrompt = ">> ";

const char* const kKeywords[] = {"and",   "break", "do",       "else", "elseif", "end",
                                 "false", "for",   "function", "goto", "if",     "in",
                                 "local", "nil",   "not",      "or",   "repeat", "return",
                                 "then",  "true",  "until",    "while"};

// Pushes the table in which names after `obj.` or `obj:` are looked up: the table itself for
// `.`, plus (via `also`) the __index table or our metatables' "methods" table. Returns the number
// of tables pushed (0..2).
int push_lookup_tables(lua_State* L, int obj) {
  int pushed = 0;
  obj = lua_absindex(L, obj);
  if (lua_type(L, obj) == LUA_TTABLE) {
    lua_pushvalue(L, obj);
    ++pushed;
  }
  if (lua_getmetatable(L, obj)) {
    const int mt = lua_gettop(L);
    lua_getfield(L, mt, "methods");
    if (lua_type(L, -1) != LUA_TTABLE) {
      lua_pop(L, 1);
      lua_getfield(L, mt, "__index");
      if (lua_type(L, -1) != LUA_TTABLE) lua_pop(L, 1), lua_pushnil(L);
    }
    lua_remove(L, mt);
    if (lua_isnil(L, -1)) {
      lua_pop(L, 1);
    } else {
      ++pushed;
    }
  }
  return pushed;
}

int repl_readline_signal_guard = 0;

// Ctrl-C at the prompt discards the line being edited instead of ending the shell.
void on_prompt_interrupt(int) {
  repl_readline_signal_guard = 1;
  // Write a newline so the next prompt starts on a fresh line; readline redraws from there.
  const char nl = '\n';
  (void)!write(STDOUT_FILENO, &nl, 1);
}

char* completion_generator(const char* text, int state) {
  static std::vector<std::string> matches;
  static size_t next = 0;
  if (state == 0) {
    matches = g_completion_state ? complete(g_completion_state, text) : std::vector<std::string>{};
    next = 0;
  }
  if (next >= matches.size()) return nullptr;
  return strdup(matches[next++].c_str());
}

char** attempted_completion(const char* text, int, int) {
  rl_attempted_completion_over = 1;  // no fallback to file names
  return rl_completion_matches(text, completion_generator);
}

// True if `status`/message at the top of the stack says the chunk is merely unfinished.
bool incomplete(lua_State* L, int status) {
  if (status != LUA_ERRSYNTAX) return false;
  size_t n = 0;
  const char* msg = lua_tolstring(L, -1, &n);
  static const char eof_mark[] = "<eof>";
  const size_t m = sizeof eof_mark - 1;
  return msg && n >= m && std::strcmp(msg + n - m, eof_mark) == 0;
}

struct LineReader {
  bool tty = isatty(STDIN_FILENO) && isatty(STDOUT_FILENO);

  // Returns false at end of input. `interrupted` is set when Ctrl-C discarded the line.
  bool read(const char* prompt, std::string& line, bool& interrupted) {
    interrupted = false;
    if (!tty) {
      char buf[4096];
      line.clear();
      if (!std::fgets(buf, sizeof buf, stdin)) return false;
      line = buf;
      while (line.back() != '\n' && std::fgets(buf, sizeof buf, stdin)) line += buf;
      if (!line.empty() && line.back() == '\n') line.pop_back();
      return true;
    }
    repl_readline_signal_guard = 0;
    struct sigaction sa {
    }, old{};
    sa.sa_handler = on_prompt_interrupt;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old);
    char* s = readline(prompt);
    sigaction(SIGINT, &old, nullptr);
    if (repl_readline_signal_guard) {
      interrupted = true;
      std::free(s);
      line.clear();
      return true;
    }
    if (!s) return false;
    line = s;
    std::free(s);
    return true;
  }
};

// Compiles the user's input: first as `return <input>` so expressions print their value, then as
// a statement. Leaves the function (or the error message) on the stack and returns the status.
int compile(lua_State* L, const std::string& input) {
  std::string code = input;
  if (!code.empty() && code[0] == '=') code = code.substr(1);  // Lua 5.1 style "=expr"
  const std::string as_expr = "return " + code + ";";
  if (luaL_loadbuffer(L, as_expr.data(), as_expr.size(), "=stdin") == LUA_OK) return LUA_OK;
  lua_pop(L, 1);
  return luaL_loadbuffer(L, code.data(), code.size(), "=stdin");
}

void print_results(lua_State* L, int base) {
  const int n = lua_gettop(L) - base;
  if (n <= 0) return;
  std::string out;
  for (int i = 1; i <= n; ++i) {
    out += (i > 1 ? "\t" : "") + pretty(L, base + i);
  }
  std::printf("%s\n", out.c_str());
  std::fflush(stdout);
  lua_settop(L, base);
}

}  // namespace

std::string history_path() {
  if (const char* p = std::getenv("TP_HISTORY")) return p;
  if (const char* home = std::getenv("HOME")) return std::string(home) + "/.taskphase_history";
  return "";
}

std::vector<std::string> complete(lua_State* L, const std::string& text) {
  const int top = lua_gettop(L);
  std::set<std::string> out;
  // Split "a.b.c:pre" into the path "a.b.c", the separator and the partial name "pre".
  const size_t sep = text.find_last_of(".:");
  const std::string partial = sep == std::string::npos ? text : text.substr(sep + 1);
  const std::string head = sep == std::string::npos ? "" : text.substr(0, sep + 1);
  auto collect = [&](int t) {
    lua_pushnil(L);
    while (lua_next(L, t) != 0) {
      if (lua_type(L, -2) == LUA_TSTRING) {
        const std::string k = lua_tostring(L, -2);
        if (k.compare(0, partial.size(), partial) == 0 && k.rfind("__", 0) != 0) {
          out.insert(head + k);
        }
      }
      lua_pop(L, 1);
    }
  };
  if (sep == std::string::npos) {
    lua_pushglobaltable(L);
    collect(lua_gettop(L));
    for (const char* k : kKeywords) {
      if (std::strncmp(k, partial.c_str(), partial.size()) == 0) out.insert(k);
    }
  } else {
    // Walk the path with raw lookups (plus metatable "methods"/__index tables) only.
    lua_pushglobaltable(L);
    size_t start = 0;
    bool ok = true;
    while (ok && start < sep) {
      const size_t dot = text.find_first_of(".:", start);
      const std::string part = text.substr(start, dot - start);
      const int obj = lua_gettop(L);
      const int pushed = push_lookup_tables(L, obj);
      bool found = false;
      for (int i = 0; i < pushed && !found; ++i) {
        lua_pushstring(L, part.c_str());
        lua_rawget(L, obj + 1 + i);
        if (!lua_isnil(L, -1)) {
          lua_replace(L, obj);
          found = true;
        } else {
          lua_pop(L, 1);
        }
      }
      lua_settop(L, obj);
      ok = found;
      start = dot + 1;
    }
    if (ok) {
      const int obj = lua_gettop(L);
      const int pushed = push_lookup_tables(L, obj);
      const bool method = text[sep] == ':';
      for (int i = 0; i < pushed; ++i) {
        // After ':' only functions make sense, and only from the method tables or the object.
        if (!method) {
          collect(obj + 1 + i);
        } else {
          lua_pushnil(L);
          while (lua_next(L, obj + 1 + i) != 0) {
            if (lua_type(L, -2) == LUA_TSTRING && lua_isfunction(L, -1)) {
              const std::string k = lua_tostring(L, -2);
              if (k.compare(0, partial.size(), partial) == 0 && k.rfind("__", 0) != 0) {
                out.insert(head + k);
              }
            }
            lua_pop(L, 1);
          }
        }
      }
    }
  }
  lua_settop(L, top);
  return {out.begin(), out.end()};
}

int run_repl(lua_State* L) {
  LineReader reader;
  const std::string hist = history_path();
  if (reader.tty) {
    g_completion_state = L;
    rl_attempted_completion_function = attempted_completion;
    // '.' and ':' are part of a name so that `taskphase.st<TAB>` completes the whole path.
    static char breaks[] = " \t\n\"\\'`@$><=;|&{(,+-*/%^~#[]";
    rl_basic_word_break_characters = breaks;
    rl_completer_word_break_characters = breaks;
    rl_completion_append_character = '\0';
    using_history();
    stifle_history(2000);
    if (!hist.empty()) read_history(hist.c_str());
    std::printf("taskphase %s (%s) - Ctrl-D exits, `taskphase --help` lists commands\n",
                store::code_version(), LUA_RELEASE);
    std::fflush(stdout);
  }
  std::string line;
  bool interrupted = false;
  while (reader.read(kPrompt, line, interrupted)) {
    if (interrupted) continue;
    std::string chunk = line;
    int status = compile(L, chunk);
    // Keep reading while the chunk is only unfinished (its syntax error is at <eof>).
    bool eof = false;
    while (incomplete(L, status)) {
      lua_pop(L, 1);
      if (!reader.read(kContinuationPrompt, line, interrupted)) {
        eof = true;
        break;
      }
      if (interrupted) break;
      chunk += "\n" + line;
      status = compile(L, chunk);
    }
    if (eof) break;
    if (interrupted) continue;
    if (chunk.find_first_not_of(" \t") != std::string::npos && reader.tty) {
      add_history(chunk.c_str());
      if (!hist.empty()) write_history(hist.c_str());
    }
    if (status != LUA_OK) {
      report_error(L);
      continue;
    }
    const int base = lua_gettop(L) - 1;
    if (protected_call(L, 0, LUA_MULTRET) != LUA_OK) {
      report_error(L);
      continue;
    }
    print_results(L, base);
  }
  if (reader.tty) std::printf("\n");
  g_completion_state = nullptr;
  close_open_runs(L, StateEnd::clean, "");
  return 0;
}

}  // namespace tp::shell
