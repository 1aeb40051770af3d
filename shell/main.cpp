// Entry point of the `taskphase` executable: everything happens in the subcommand dispatcher.
#include "shell/commands.h"

int main(int argc, char** argv) {
  return tp::shell::dispatch(argc, argv);
}
