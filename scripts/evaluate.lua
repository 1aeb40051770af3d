-- The agent of a run's latest checkpoint alone on fresh episodes, with its mean action and its samples.
--
--   taskphase run scripts/evaluate.lua db=PATH run=ID [iter=I] [episodes=K] [lengths=2048,20480]
--     [seed=S] [threads=T] [env.KEY=VALUE ...]
--
-- iter=I takes the run's latest checkpoint at or before iteration I instead of its last.
--
-- Nothing is written: the database is only read. `lengths` (tank: episode_steps) plays each game
-- length with as many games as cover the steps of K games of the longest one, so every length is
-- measured on the same number of steps; without it, K episodes of the domain's default length.
-- env.KEY=VALUE sets a domain option the run was trained with (e.g. env.flag_goal=true for a HER
-- tank run). Per length and mode it prints the mean score per episode with its standard error, and
-- on the tank the captures and pickups of both sides per game.

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path
local checkpoint = require("lib.checkpoint")
local curriculum = require("lib.curriculum")

local KNOWN = { db = true, run = true, iter = true, episodes = true, lengths = true, seed = true, threads = true, env = true }
for k in pairs(arg) do
  if type(k) == "string" and not KNOWN[k] then
    error(("unknown argument '%s'; known: db, env.KEY, episodes, iter, lengths, run, seed, threads"):format(k), 0)
  end
end
if type(arg.db) ~= "string" then error("argument db=PATH is required", 0) end
local id = arg.run
if math.type(id) ~= "integer" or id < 1 then error("argument run must be a run id (an integer >= 1)", 0) end
local episodes = arg.episodes or 32
if math.type(episodes) ~= "integer" or episodes < 1 then error("argument episodes must be a positive integer", 0) end
local threads = arg.threads or 1
if math.type(threads) ~= "integer" or threads < 1 then error("argument threads must be a positive integer", 0) end
local seed = arg.seed or 3000017
if math.type(seed) ~= "integer" or seed < 0 then error("argument seed must be an integer >= 0", 0) end
local lengths = {}
if arg.lengths ~= nil then
  for part in tostring(arg.lengths):gmatch("[^,]+") do
    local v = math.tointeger(tonumber(part))
    if not v or v < 1 then error(("argument lengths=%s must be positive integers separated by commas"):format(arg.lengths), 0) end
    lengths[#lengths + 1] = v
  end
end

local db <close> = taskphase.store.open(arg.db)
local runs = db:query("SELECT domain, algorithm, json_extract(config, '$.n') AS n FROM runs WHERE id = ?1", id)
if #runs == 0 then error(("no run with id %d in %s"):format(id, arg.db), 0) end
local domain, algorithm = runs[1].domain, runs[1].algorithm
if arg.iter ~= nil and (math.type(arg.iter) ~= "integer" or arg.iter < 0) then
  error("argument iter must be an iteration (an integer >= 0)", 0)
end
local iter, blob = db:latest_checkpoint(id, arg.iter)
if not iter then
  error(("run %d has no checkpoint%s"):format(id, arg.iter and (" at or before iteration %d"):format(arg.iter) or ""), 0)
end
local state = checkpoint.unpack(blob)

-- The agent keeps per-instance state (its normalisers' reward streams), so the env it is loaded
-- into has the run's instance count; the evaluation plays its own episodes beside it.
local env_opts = { n = math.tointeger(runs[1].n) or 1, seed = 1, threads = threads }
for k, v in pairs(arg.env or {}) do env_opts[k] = v end
local env = taskphase.make(domain, env_opts)
local agent
if algorithm == "her" or algorithm == "sail" then
  agent = taskphase.load_off_policy(state.agent, env)
else
  agent = taskphase.load(state.agent, env)
end
print(("run %d (%s, %s), checkpoint of iteration %d"):format(id, algorithm, domain, iter))

local function per_game(eps, key)
  local sum, k = 0, 0
  for _, e in ipairs(eps) do
    if e[key] ~= nil then sum, k = sum + e[key], k + 1 end
  end
  return k > 0 and sum / k or nil
end

local longest = 0
for _, l in ipairs(lengths) do longest = math.max(longest, l) end
local plays = #lengths > 0 and lengths or { false }
for _, deterministic in ipairs({ true, false }) do
  for _, len in ipairs(plays) do
    local count = len and episodes * (longest // len) or episodes
    local overrides = len and { episode_steps = len } or nil
    local out, eps = curriculum.evaluate(env, agent, count, seed, overrides, deterministic)
    local line = ("%-8s %s: %.3f ± %.3f per episode"):format(deterministic and "mean" or "sampled",
      len and ("%d games of %d steps"):format(count, len) or ("%d episodes"):format(count),
      out.eval_score, out.eval_score_se)
    local bc = per_game(eps, "blue_captures")
    if bc then
      line = line .. ("; per game: captures blue %.3f, red %.3f; pickups blue %.3f, red %.3f; deaths blue %.2f, red %.2f"):format(bc,
        per_game(eps, "red_captures"), per_game(eps, "blue_pickups"), per_game(eps, "red_pickups"),
        per_game(eps, "blue_deaths"), per_game(eps, "red_deaths"))
    end
    print(line)
  end
end
