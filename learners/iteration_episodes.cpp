// Means over an iteration's finished episodes, in episode order (the order fixes the sums' bits).
#include "learners/iteration_episodes.h"

namespace tp {

void IterationEpisodes::summarize(std::vector<EpisodeRecord> finished,
                                  const std::vector<std::string>& keys) {
  episodes = std::move(finished);
  mean_return.reset();
  score.reset();
  info.clear();
  if (episodes.empty()) return;
  std::vector<double> sums(keys.size(), 0.0);
  double ret = 0;
  for (const auto& ep : episodes) {
    ret += ep.ret;
    for (size_t k = 0; k < sums.size() && k < ep.info.size(); ++k) sums[k] += ep.info[k];
  }
  const double n = static_cast<double>(episodes.size());
  mean_return = ret / n;
  for (size_t k = 0; k < keys.size(); ++k) {
    info.emplace_back(keys[k], sums[k] / n);
    if (keys[k] == "score") score = sums[k] / n;
  }
}

}  // namespace tp
