// Script lookup by name: the installed share directory, then the source tree the binary was built
// from.
#include "shell/script_path.h"

#include <filesystem>

namespace tp::shell {

namespace fs = std::filesystem;

std::vector<std::string> script_directories() {
  std::vector<std::string> out;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) out.push_back((exe.parent_path().parent_path() / "share/taskphase/scripts").string());
  out.push_back(TP_SOURCE_SCRIPTS);
  return out;
}

std::string resolve_script(const std::string& given) {
  std::error_code ec;
  if (given.find('/') != std::string::npos || fs::is_regular_file(given, ec)) return given;
  for (const std::string& dir : script_directories()) {
    for (const std::string& name : {given, given + ".lua"}) {
      const fs::path p = fs::path(dir) / name;
      if (fs::is_regular_file(p, ec)) return p.string();
    }
  }
  return "";
}

}  // namespace tp::shell
