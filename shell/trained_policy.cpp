// Trained agents named by a file or a results database run, for render and evaluate.
#include "shell/trained_policy.h"

#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "learners/agent.h"
#include "store/results_store.h"
#include "store/run_checkpoint.h"

namespace tp::shell {

std::vector<uint8_t> agent_of_run_checkpoint(const std::string& blob) {
  const std::string agent = store::unpack_run_checkpoint(blob).agent;
  if (!looks_like_checkpoint(agent.data(), agent.size()))
    throw std::runtime_error("the run checkpoint holds no agent");
  return std::vector<uint8_t>(agent.begin(), agent.end());
}

std::optional<std::vector<uint8_t>> trained_checkpoint(const std::string& spec) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto colon = spec.rfind(':');
  if (colon != std::string::npos && colon + 1 < spec.size() &&
      spec.find_first_not_of("0123456789", colon + 1) == std::string::npos &&
      fs::is_regular_file(spec.substr(0, colon), ec)) {
    const std::string db = spec.substr(0, colon);
    const int64_t run = std::stoll(spec.substr(colon + 1));
    store::ResultsStore store(db);
    const auto c = store.latest_checkpoint(run);
    if (!c)
      throw std::runtime_error("run " + std::to_string(run) + " of " + db + " has no checkpoint");
    return agent_of_run_checkpoint(c->blob);
  }
  if (!fs::is_regular_file(spec, ec)) return std::nullopt;
  return read_checkpoint_file(spec);
}

}  // namespace tp::shell
