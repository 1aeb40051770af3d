-- The sealed test games: one seed that no run, tuning, probe or selection uses, so the headline
-- numbers measured on it are free of selection.
--
-- Game j of the sealed set is instance j's first episode of an evaluation batch seeded with
-- `seed` (as every evaluation here: batch/evaluate.h), so the set is a fixed list of games for a
-- given count. Training evaluations use 1000003 + 7919 * iteration, closing evaluations 2000003,
-- scripts/evaluate.lua's default 3000017; 900000001 is none of these for any iteration.
local M = {}

M.seed = 900000001

-- Games per domain: 128 tank games of 20480 steps (2.6 M steps per mode), 200 arm episodes.
function M.episodes(domain)
  return domain == "tank" and 128 or 200
end

return M
