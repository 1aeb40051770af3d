// Where `taskphase run NAME` finds a script given by name (`temporal`) rather than by path.
#pragma once

#include <string>
#include <vector>

namespace tp::shell {

// The directories searched, in order: the installed scripts (EXE/../share/taskphase/scripts, for
// a `cmake --install` prefix), then this build's source tree (a binary run from build/).
std::vector<std::string> script_directories();

// `given` itself when it names a file (or holds a '/'); otherwise the first NAME or NAME.lua in
// script_directories(). Empty when a bare name is found nowhere.
std::string resolve_script(const std::string& given);

}  // namespace tp::shell
