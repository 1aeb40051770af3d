-- Model selection: the agent of a run that scored highest in the run's own evaluations.
--
-- A run evaluates its agent alone every eval_every iterations on fresh episodes (curriculum.lua);
-- on the tank that score swings by several points per game within a few million steps once the
-- guide term is released, so the last agent is a poor summary of what training found. Choosing by
-- those evaluations is selection on their episodes: the chosen agent must then be measured on
-- other episodes (the closing evaluation's, or evaluate.lua's seed), which is what its callers do.

local checkpoint = require("lib.checkpoint")

local M = {}

-- The iteration with the highest eval_score among those with a checkpoint (ties: the earliest),
-- optionally only at or after from_steps env steps and at or before iteration up_to. Returns
-- {iter, env_steps, score, se, candidates, evaluations} or nil when no evaluation has a checkpoint;
-- candidates counts the evaluations that had one, evaluations all of them in the same range.
-- The evaluations considered: a run's eval_score rows in the range given (?1 run, ?2 from_steps,
-- ?3 up_to), `m` the metric row and `c` its checkpoint, if any.
local IN_RANGE = [[m.run = ?1 AND m.key = 'eval_score' AND m.value IS NOT NULL AND m.env_steps >= ?2
    AND m.iter <= ?3]]

function M.best(db, run_id, from_steps, up_to)
  local lo, hi = from_steps or 0, up_to or math.maxinteger
  local rows = db:query([[SELECT m.iter AS iter, m.env_steps AS steps, m.value AS score,
      (SELECT value FROM metrics s WHERE s.run = m.run AND s.iter = m.iter AND s.key = 'eval_score_se') AS se
    FROM metrics m JOIN checkpoints c ON c.run = m.run AND c.iter = m.iter
    WHERE ]] .. IN_RANGE .. [[ ORDER BY m.value DESC, m.iter ASC LIMIT 1]], run_id, lo, hi)
  if #rows == 0 then return nil end
  local counts = db:query([[SELECT count(*) AS evaluations, count(c.iter) AS candidates
    FROM metrics m LEFT JOIN checkpoints c ON c.run = m.run AND c.iter = m.iter WHERE ]] .. IN_RANGE,
    run_id, lo, hi)[1]
  local r = rows[1]
  return { iter = math.tointeger(r.iter), env_steps = math.tointeger(r.steps), score = r.score, se = r.se,
    candidates = math.tointeger(counts.candidates), evaluations = math.tointeger(counts.evaluations) }
end

-- The agent saved in a run's checkpoint blob, loaded into env (the run's instance count).
function M.load_agent(blob, env, algorithm)
  local state = checkpoint.unpack(blob)
  if algorithm == "her" or algorithm == "sail" then return taskphase.load_off_policy(state.agent, env) end
  return taskphase.load(state.agent, env)
end

-- One line saying which evaluation was chosen and among how many.
function M.describe(b)
  return ("the best of its evaluations during training: eval_score %.3f%s at iteration %d (%d env steps; best of %d evaluations with a checkpoint, of %d)"):format(
    b.score, b.se and (" ± %.3f"):format(b.se) or "", b.iter, b.env_steps, b.candidates, b.evaluations)
end

return M
