// The episodes an agent's iteration finished and their means: the part of every agent's
// iteration result (on- and off-policy alike) that does not depend on the learner.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "batch/vec_env.h"

namespace tp {

struct IterationEpisodes {
  std::vector<EpisodeRecord> episodes;  // finished during collection
  std::optional<double> mean_return;    // over `episodes`, when there are any
  std::optional<double> score;          // mean of the domain's "score" statistic, if it has one
  // Mean of each DomainSpec::episode_keys statistic over `episodes` (empty without episodes).
  std::vector<std::pair<std::string, double>> info;

  // Sets `episodes` and the means over them, `keys` naming the statistics of EpisodeRecord::info
  // (DomainSpec::episode_keys).
  void summarize(std::vector<EpisodeRecord> finished, const std::vector<std::string>& keys);
};

// f(name, value) for mean_return and score when present.
template <class F>
void for_each_scalar(const IterationEpisodes& s, F&& f) {
  if (s.mean_return) f("mean_return", *s.mean_return);
  if (s.score) f("score", *s.score);
}

}  // namespace tp
