-- The main job: a short temporal-phasing experiment on the tank domain, logged to SQLite.
--
--   taskphase run scripts/quickstart.lua [db=results.db] [seed=1] [budget=3000000]
--
-- It is scripts/temporal.lua with the `quick` preset: behaviour cloning of the demonstrator on the
-- initial task, then PPO with the demonstrator in control of a share 1 - beta of the steps, beta
-- rising by 0.1 whenever the last 10 training games end with a score >= 0 (the demonstrator's
-- level). A few minutes on two cores; then it prints where the results are and how to query them.

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

local experiment = require("lib.experiment")

for k in pairs(arg) do
  if type(k) == "string" and k ~= "db" and k ~= "seed" and k ~= "budget" then
    error(("unknown argument '%s' for quickstart.lua; known: budget, db, seed"):format(k))
  end
end
local db = arg.db or "results.db"
local id = experiment.main("temporal", {
  domain = "tank", preset = "quick", seed = arg.seed or 1, db = db, budget = arg.budget or 3000000,
  experiment = "quickstart",
})

print(("\nresults are in %s (run %d). Two questions to ask it:"):format(db, id))
print(("  taskphase sql %s \"SELECT idx, beta, first_iter, last_iter FROM phases WHERE run = %d\""):format(db, id))
print(("  taskphase sql %s \"SELECT iter, env_steps, round(value, 3) AS eval_score FROM metrics WHERE run = %d AND key = 'eval_score' ORDER BY iter\""):format(db, id))
print(("and the learning curve: taskphase plot %s --runs %d --metric eval_score -o curve.png"):format(db, id))
