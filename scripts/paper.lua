-- The paper's grid: methods × domains × seeds into one database, then the comparison table.
--
-- taskphase run scripts/paper.lua preset=quick|paper|paper_batched seeds=3 db=PATH
--   [domains=tank,pickplace,slide methods=ppo,temporal,reward,rnd,her,sail budget=ENV_STEPS threads=T]
-- (methods defaults to ppo,temporal,reward; rnd is the RND baseline, scripts/rnd.lua; her is HER
-- with demonstrations, scripts/her.lua, whose tank goal is the enemy flag;
-- sail is SAIL, scripts/sail.lua: its tank `paper` preset is refused, and recorded as failed)
-- Each run is an independent experiment (scripts/lib/experiment.lua); a run that fails is recorded
-- as failed and the grid goes on. Rerunning the same grid adds new runs beside the old ones.

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

local experiment = require("lib.experiment")

local KNOWN = { preset = true, seeds = true, db = true, domains = true, methods = true,
  budget = true, threads = true, experiment = true }
for k in pairs(arg) do
  if type(k) == "string" and not KNOWN[k] then
    error(("unknown argument '%s' for paper.lua; known: budget, db, domains, experiment, methods, preset, seeds, threads"):format(k))
  end
end

local function list(s, default)
  local out = {}
  for item in tostring(s or default):gmatch("[^,]+") do out[#out + 1] = item end
  return out
end

local preset = arg.preset or "quick"
local seeds = arg.seeds or 3
local db_path = arg.db or "results.db"
local exp_name = arg.experiment or ("paper-" .. preset)
local failures = 0
for _, domain in ipairs(list(arg.domains, "tank,pickplace,slide")) do
  for _, method in ipairs(list(arg.methods, "ppo,temporal,reward")) do
    for seed = 1, seeds do
      print(("== %s on %s, seed %d (preset %s)"):format(method, domain, seed, preset))
      local ok, err = pcall(experiment.main, method, {
        domain = domain, seed = seed, preset = preset, db = db_path, budget = arg.budget,
        threads = arg.threads, experiment = exp_name, quiet = true,
      })
      if not ok then
        failures = failures + 1
        print("   failed: " .. tostring(err))
      end
    end
  end
end

local db = taskphase.store.open(db_path)
local f = assert(io.open(here .. "/../data/sql/queries/final_eval_by_method.sql"))
local sql = f:read("a")
f:close()
local rows = db:query(sql)
print(("\n%-10s %-9s %5s %10s %9s %13s %12s"):format("domain", "method", "seeds", "eval_mean",
  "eval_std", "demonstrator", "env_steps"))
for _, r in ipairs(rows) do
  print(("%-10s %-9s %5d %10s %9s %13s %12s"):format(r.domain, r.algorithm, r.seeds,
    tostring(r.eval_mean), tostring(r.eval_std), tostring(r.demonstrator), tostring(r.env_steps)))
end
print(("\nresults in %s; plot with: taskphase plot %s --metric eval_score -o curves.png"):format(db_path, db_path))
if failures > 0 then error(("%d run(s) of the grid failed"):format(failures)) end
