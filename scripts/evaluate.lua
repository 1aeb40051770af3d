-- The agent of a run's latest checkpoint alone on fresh episodes, with its mean action and its samples.
--
--   taskphase run scripts/evaluate.lua db=PATH run=ID [iter=I] [best=true [from_steps=N]]
--     [episodes=K] [lengths=2048,20480] [seed=S | sealed=true [record=true]] [threads=T]
--     [env.KEY=VALUE ...]
--
-- iter=I takes the run's latest checkpoint at or before iteration I instead of its last.
-- best=true takes the agent that scored highest in the run's own evaluations during training
-- (`eval_score`, among the iterations that have a checkpoint; with iter=I only those up to I, with
-- from_steps=N only those at or after N env steps). That is model selection on the games of
-- those evaluations, so the episodes played here are the test: keep `seed` away from the run's
-- evaluation seeds (the default is).
--
-- sealed=true plays the sealed test games (scripts/lib/sealed.lua: a seed no run, probe or
-- selection uses; 128 tank games, 200 arm episodes unless episodes= is given): the games every
-- headline number is measured on. record=true (with sealed=true) also stores the result in the
-- run's metrics at the evaluated checkpoint's iteration: sealed_score, sealed_score_se,
-- sealed_sampled_score, sealed_sampled_score_se (sealed_best_* with best=true), which
-- `taskphase plot --metric sealed_score` draws. Without record=true the database is only read.
-- `lengths` (tank: episode_steps) plays each game
-- length with as many games as cover the steps of K games of the longest one, so every length is
-- measured on the same number of steps; without it, K episodes of the domain's default length.
-- env.KEY=VALUE sets a domain option the run was trained with (e.g. env.flag_goal=true for a HER
-- tank run). Per length and mode it prints the mean score per episode with its standard error, and
-- on the tank the captures and pickups of both sides per game.

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path
local curriculum = require("lib.curriculum")
local selection = require("lib.selection")
local sealed = require("lib.sealed")

local KNOWN = { db = true, run = true, iter = true, best = true, from_steps = true, episodes = true, lengths = true,
  seed = true, sealed = true, record = true, threads = true, env = true }
for k in pairs(arg) do
  if type(k) == "string" and not KNOWN[k] then
    error(("unknown argument '%s'; known: best, db, env.KEY, episodes, from_steps, iter, lengths, record, run, sealed, seed, threads"):format(k), 0)
  end
end
if type(arg.db) ~= "string" then error("argument db=PATH is required", 0) end
local id = arg.run
if math.type(id) ~= "integer" or id < 1 then error("argument run must be a run id (an integer >= 1)", 0) end
for _, flag in ipairs({ "sealed", "record" }) do
  if arg[flag] ~= nil and type(arg[flag]) ~= "boolean" then error(("argument %s must be true or false"):format(flag), 0) end
end
if arg.sealed and arg.seed ~= nil then error("argument seed cannot be given with sealed=true (the sealed games have their own seed)", 0) end
if arg.record and not arg.sealed then error("argument record=true needs sealed=true (only sealed results are stored)", 0) end
local episodes = arg.episodes or 32
if math.type(episodes) ~= "integer" or episodes < 1 then error("argument episodes must be a positive integer", 0) end
local threads = arg.threads or 1
if math.type(threads) ~= "integer" or threads < 1 then error("argument threads must be a positive integer", 0) end
local seed = arg.sealed and sealed.seed or arg.seed or 3000017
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
if arg.sealed and arg.episodes == nil then episodes = sealed.episodes(domain) end
if arg.iter ~= nil and (math.type(arg.iter) ~= "integer" or arg.iter < 0) then
  error("argument iter must be an iteration (an integer >= 0)", 0)
end
if arg.best ~= nil and type(arg.best) ~= "boolean" then error("argument best must be true or false", 0) end
if arg.from_steps ~= nil and (math.type(arg.from_steps) ~= "integer" or arg.from_steps < 0) then
  error("argument from_steps must be a number of env steps (an integer >= 0)", 0)
end
if arg.from_steps ~= nil and not arg.best then error("argument from_steps needs best=true", 0) end
local at = arg.iter
local selected
if arg.best then
  selected = selection.best(db, id, arg.from_steps, arg.iter)
  if not selected then
    error(("run %d has no evaluation at an iteration with a checkpoint%s%s"):format(id,
      arg.from_steps and (" at or after %d env steps"):format(arg.from_steps) or "",
      arg.iter and (" up to iteration %d"):format(arg.iter) or ""), 0)
  end
  at = selected.iter
end
local iter, blob = db:latest_checkpoint(id, at)
if not iter then
  error(("run %d has no checkpoint%s"):format(id, at and (" at or before iteration %d"):format(at) or ""), 0)
end

-- The agent keeps per-instance state (its normalisers' reward streams), so the env it is loaded
-- into has the run's instance count; the evaluation plays its own episodes beside it.
local env_opts = { n = math.tointeger(runs[1].n) or 1, seed = 1, threads = threads }
for k, v in pairs(arg.env or {}) do env_opts[k] = v end
local env = taskphase.make(domain, env_opts)
local agent = selection.load_agent(blob, env, algorithm)
print(("run %d (%s, %s), checkpoint of iteration %d%s"):format(id, algorithm, domain, iter,
  arg.sealed and (", sealed test games (seed %d)"):format(seed) or ""))
if selected then print("  " .. selection.describe(selected)) end

local function per_game(eps, key)
  local sum, k = 0, 0
  for _, e in ipairs(eps) do
    if e[key] ~= nil then sum, k = sum + e[key], k + 1 end
  end
  return k > 0 and sum / k or nil
end

local recorded = {}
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
    if arg.record and (not len or len == longest) then
      local prefix = (arg.best and "sealed_best_" or "sealed_") .. (deterministic and "" or "sampled_")
      recorded[prefix .. "score"], recorded[prefix .. "score_se"] = out.eval_score, out.eval_score_se
    end
  end
end

if arg.record then
  -- Stored beside the run's own metrics at the checkpoint's iteration (one statement, so a
  -- failure leaves none of them).
  local steps = math.tointeger(db:query("SELECT max(env_steps) AS s FROM metrics WHERE run = ?1 AND iter = ?2", id, iter)[1].s)
  local rows = {}
  local keys = {}
  for k in pairs(recorded) do keys[#keys + 1] = k end
  table.sort(keys)
  for _, k in ipairs(keys) do
    rows[#rows + 1] = ("(%d, %d, %s, '%s', %.17g)"):format(id, iter, steps and ("%d"):format(steps) or "NULL", k, recorded[k])
  end
  db:exec("INSERT OR REPLACE INTO metrics (run, iter, env_steps, key, value) VALUES " .. table.concat(rows, ", "))
  print(("recorded %s at iteration %d of run %d"):format(table.concat(keys, ", "), iter, id))
end
