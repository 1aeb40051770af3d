-- Quickstart: an epsilon-greedy sweep on a 10-armed Gaussian bandit, logged to the results store.
--
--   taskphase run scripts/quickstart.lua [db=results.db] [iters=300] [seeds=3] [steps=20]
--
-- Each (epsilon, seed) pair is one run: per iteration the agent takes `steps` actions, and the
-- mean reward and the fraction of optimal actions are logged. The summary at the end is SQL over
-- the store. (A real experiment with the domains and learners replaces this script later.)

local db_path = arg.db or "results.db"
local iters = arg.iters or 300
local seeds = arg.seeds or 3
local steps = arg.steps or 20
local epsilons = {0.0, 0.01, 0.1, 0.3}
local arms = 10

local function gaussian()
  -- Box-Muller; 1 - random() keeps the logarithm's argument in (0, 1].
  return math.sqrt(-2 * math.log(1 - math.random())) * math.cos(2 * math.pi * math.random())
end

local function argmax(t)
  local best, besti = -math.huge, 1
  for i = 1, #t do
    if t[i] > best then best, besti = t[i], i end
  end
  return besti
end

local db = taskphase.store.open(db_path)
local progress = taskphase.progress{total = #epsilons * seeds * iters, label = "quickstart"}
local done = 0

for _, eps in ipairs(epsilons) do
  for seed = 1, seeds do
    math.randomseed(seed)
    local means = {}
    for a = 1, arms do means[a] = gaussian() end
    local best = argmax(means)
    local q, n = {}, {}
    for a = 1, arms do q[a], n[a] = 0, 0 end

    local run <close> = db:new_run{
      name = string.format("eps=%g seed=%d", eps, seed),
      experiment = "quickstart-bandit",
      domain = "bandit10",
      algorithm = "epsilon-greedy",
      seed = seed,
      config = {epsilon = eps, arms = arms, steps_per_iter = steps},
    }
    for it = 0, iters - 1 do
      local total, optimal = 0, 0
      for _ = 1, steps do
        local a = (math.random() < eps) and math.random(arms) or argmax(q)
        local r = means[a] + gaussian()
        n[a] = n[a] + 1
        q[a] = q[a] + (r - q[a]) / n[a]
        total = total + r
        if a == best then optimal = optimal + 1 end
      end
      run:log(it, {reward = total / steps, optimal = optimal / steps},
              {env_steps = (it + 1) * steps})
      done = done + 1
      progress:update(done, string.format("eps=%g seed=%d", eps, seed))
    end
  end
end
progress:finish()

-- Summary: mean and spread across seeds of the reward over the last fifth of training.
local tail = math.max(1, iters // 5)
local rows = db:query([[
  WITH per_run AS (
    SELECT r.id, json_extract(r.config, '$.epsilon') AS eps, avg(m.value) AS reward,
           avg(o.value) AS optimal
    FROM runs r
    JOIN experiments e ON e.id = r.experiment AND e.name = 'quickstart-bandit'
    JOIN metrics m ON m.run = r.id AND m.key = 'reward'
    JOIN metrics o ON o.run = r.id AND o.key = 'optimal' AND o.iter = m.iter
    WHERE r.status = 'finished' AND m.iter >= ?1
    GROUP BY r.id)
  SELECT eps, count(*) AS runs, avg(reward) AS reward,
         sqrt(max(avg(reward * reward) - avg(reward) * avg(reward), 0)) AS reward_std,
         avg(optimal) AS optimal
  FROM per_run GROUP BY eps ORDER BY eps]], iters - tail)

print(string.format("\nbandit sweep in %s (last %d of %d iterations, %d steps each)", db_path,
                    tail, iters, steps))
print(string.format("%8s  %4s  %14s  %9s", "epsilon", "runs", "reward", "optimal"))
for _, r in ipairs(rows) do
  print(string.format("%8g  %4d  %7.3f ± %-5.3f  %8.1f%%", r.eps, r.runs, r.reward, r.reward_std,
                      100 * r.optimal))
end
print(string.format("\nexplore it: taskphase sql %s \"SELECT * FROM v_runs\"", db_path))
