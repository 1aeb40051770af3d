// The list of subcommands and the dispatcher that picks one from the command line.
#include "shell/commands.h"

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "store/results_store.h"

// ============================================================================================
// THE COMMAND LIST. To add `taskphase foo`: define `const tp::shell::Command command_foo{...}` in
// shell/cmd_foo.cpp, add that file to shell/CMakeLists.txt, and add one line `X(foo)` here.
// Multi-word commands ("bench env") use an underscore in the symbol: X(bench_env).
// ============================================================================================
#define TP_COMMAND_LIST(X) \
  X(run)                   \
  X(repl)                  \
  X(sql)                   \
  X(merge)                 \
  X(sweep)                 \
  X(bench_tank)            \
  X(bench_pickplace)       \
  X(bench_slide)           \
  X(bench_ppo)             \
  X(bench_offpolicy)       \
  X(plot)                  \
  X(export)                \
  X(demos)                 \
  X(render)

namespace tp::shell {

#define TP_DECLARE_COMMAND(sym) extern const Command command_##sym;
TP_COMMAND_LIST(TP_DECLARE_COMMAND)
#undef TP_DECLARE_COMMAND

namespace {

#define TP_COMMAND_ADDRESS(sym) &command_##sym,
const Command* const kCommands[] = {TP_COMMAND_LIST(TP_COMMAND_ADDRESS)};
#undef TP_COMMAND_ADDRESS

std::vector<std::string> words(const char* name) {
  std::vector<std::string> out;
  std::string cur;
  for (const char* p = name; *p; ++p) {
    if (*p == ' ') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += *p;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

bool is_help(const char* a) {
  return !std::strcmp(a, "--help") || !std::strcmp(a, "-h");
}

void print_overview(FILE* out) {
  std::fprintf(
      out,
      "taskphase: batched simulation and curriculum learning from demonstrations.\n\n"
      "usage: taskphase [COMMAND] [ARGS...]\n"
      "       taskphase                      start the interactive shell (same as `repl`)\n"
      "       taskphase -i FILE.lua [k=v...]  run a script, then start the shell\n"
      "       taskphase FILE.lua [k=v...]     same as `taskphase run FILE.lua ...`\n"
               "       taskphase -e CHUNK             run Lua code (see `taskphase run --help`)\n\n"
      "commands:\n");
  for (const Command* c : kCommands) std::fprintf(out, "  %-16s %s\n", c->name, c->summary);
  std::fprintf(out,
               "\n`taskphase COMMAND --help` describes a command and all of its options.\n"
               "`taskphase --version` prints the release and the commit (the code version stored\n"
               "with every run).\n");
}

// Finds the command whose name words match the longest prefix of argv[1..]; returns the number of
// words consumed in `used`.
const Command* find_command(int argc, char** argv, int& used) {
  const Command* best = nullptr;
  used = 0;
  for (const Command* c : kCommands) {
    const auto w = words(c->name);
    if (static_cast<int>(w.size()) > argc - 1 || static_cast<int>(w.size()) <= used) continue;
    bool match = true;
    for (size_t i = 0; i < w.size() && match; ++i) match = (w[i] == argv[1 + i]);
    if (match) {
      best = c;
      used = static_cast<int>(w.size());
    }
  }
  return best;
}

// `taskphase bench` with no sub-word: list the commands in that group.
bool print_group(const char* group) {
  bool any = false;
  for (const Command* c : kCommands) {
    const auto w = words(c->name);
    if (w.size() > 1 && w[0] == group) {
      if (!any) std::printf("taskphase %s: subcommands\n", group);
      any = true;
      std::printf("  %-16s %s\n", c->name, c->summary);
    }
  }
  return any;
}

}  // namespace

std::span<const Command* const> all_commands() {
  return kCommands;
}

void print_command_help(const Command& c) {
  std::printf("usage: taskphase %s %s\n\n%s\n\n%s", c.name, c.usage, c.summary, c.help);
  const size_t n = std::strlen(c.help);
  if (n == 0 || c.help[n - 1] != '\n') std::printf("\n");
}

int dispatch(int argc, char** argv) {
  if (argc < 2) {
    char name[] = "repl";
    char* args[] = {name, nullptr};
    return command_repl.main(1, args);
  }
  const char* first = argv[1];
  if (is_help(first)) {
    print_overview(stdout);
    return 0;
  }
  if (!std::strcmp(first, "--version")) {
    // The release (CMake's project version) and the commit every run records.
    std::printf("taskphase %s (commit %s)\n", TP_PROJECT_VERSION, tp::store::code_version());
    return 0;
  }
  if (!std::strcmp(first, "-i") || !std::strcmp(first, "-e")) {
    // `-i FILE.lua ...` is `run -i FILE.lua ...`, `-e CHUNK` is `run -e CHUNK`.
    std::vector<char*> args{const_cast<char*>("run")};
    for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
    args.push_back(nullptr);
    return command_run.main(static_cast<int>(args.size()) - 1, args.data());
  }
  const size_t flen = std::strlen(first);
  if (flen > 4 && !std::strcmp(first + flen - 4, ".lua")) {
    std::vector<char*> args{const_cast<char*>("run")};
    for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
    args.push_back(nullptr);
    return command_run.main(static_cast<int>(args.size()) - 1, args.data());
  }
  int used = 0;
  const Command* c = find_command(argc, argv, used);
  if (!c) {
    if (print_group(first)) return argc > 2 && !is_help(argv[2]) ? 2 : 0;
    std::fprintf(stderr, "taskphase: unknown command '%s'\n\n", first);
    print_overview(stderr);
    return 2;
  }
  if (argc > used + 1 && is_help(argv[used + 1])) {
    print_command_help(*c);
    return 0;
  }
  // argv[used] becomes the command's argv[0]; its name is the full command name.
  std::vector<char*> args{const_cast<char*>(c->name)};
  for (int i = used + 1; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  return c->main(static_cast<int>(args.size()) - 1, args.data());
}

}  // namespace tp::shell
