// The table of `taskphase` subcommands: each command is a Command object defined in its own file.
#pragma once

#include <span>
#include <string>

namespace tp::shell {

// A subcommand. `name` may have several words ("bench env"): the dispatcher matches the longest
// name that the command line starts with. `main` receives the arguments after the name words
// (argv[0] is the full name). `COMMAND --help` prints usage + help without calling `main`.
struct Command {
  const char* name;     // "run", "bench env"
  const char* usage;    // arguments after the name, e.g. "FILE.lua [key=value ...]"
  const char* summary;  // one line for `taskphase --help`
  const char* help;     // full description of every option
  int (*main)(int argc, char** argv);
};

// Every registered command, in the order listed in commands.cpp.
std::span<const Command* const> all_commands();

// Entry point of the executable.
int dispatch(int argc, char** argv);

// Prints "usage: taskphase NAME USAGE" + help on stdout.
void print_command_help(const Command& c);

}  // namespace tp::shell
