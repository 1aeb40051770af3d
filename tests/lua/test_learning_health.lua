-- Learning-health checks of the quick tank and pick-and-place presets through the real shell: fixed seeds, short
-- budgets, thresholds measured beforehand (docs/results.md, "Learning-health checks").
local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. here .. "/../../scripts/?.lua;" .. package.path

local t = require("harness")
local experiment = require("lib.experiment")

local db_path = os.tmpname()
os.remove(db_path)
local db

local function metric(run, key, iter)
  local rows = db:query("SELECT value FROM metrics WHERE run = ? AND key = ? AND iter = ?", run, key, iter)
  return rows[1] and rows[1].value
end

local function last(run, key)
  local rows = db:query("SELECT value FROM metrics WHERE run = ? AND key = ? ORDER BY iter DESC LIMIT 1", run, key)
  return rows[1] and rows[1].value
end

-- One quick-preset run into the shared database, two threads, no closing evaluation.
local function run_quick(method, domain, args)
  args.domain, args.preset, args.db, args.threads, args.quiet = domain, "quick", db_path, 2, true
  args.final_eval = 0
  local id = experiment.main(method, args)
  db = db or taskphase.store.open(db_path)
  return id
end

-- The thresholds were measured on 2048-step games (the quick preset's length when they were set).
local function run(args)
  args.env = { episode_steps = 2048 }
  return run_quick("temporal", "tank", args)
end

t.test("temporal phasing held at beta = 0.5 stays near the demonstrator, and the guide term keeps its actions", function()
  -- 1 M steps (122 updates). Measured on the released game (1ba1869), seed 1: train_score_300
  -- 0.007 (demonstrator 0; 2048-step games against the released AI seldom see a capture), entropy
  -- 3.24 -> 2.36. The guide term shows in the demonstrator's steps: their mean log-likelihood under
  -- the policy over the last 40 updates is -17.5 with it and -35.3 without (ppo.guide_coef=0), so a
  -- preset that lost its guide term fails here.
  local id = run { seed = 1, budget = 1000000, eval_every = 1000, fixed_beta = 0.5 }
  local score = last(id, "train_score_300")
  local entropy = last(id, "entropy")
  local logp = db:query("SELECT avg(value) AS v FROM metrics WHERE run = ? AND key = 'demo_logp' AND iter > 82", id)[1].v
  print(("  beta 0.5: train_score_300 %.3f, entropy %.3f, demo_logp %.2f"):format(score, entropy, logp))
  assert(score >= -0.3, ("mixed-control score %.3f fell more than 0.3 below the demonstrator's 0"):format(score))
  assert(entropy >= 2.0, ("policy entropy %.3f collapsed below 2.0"):format(entropy))
  assert(logp >= -25, ("the demonstrator's actions drifted to log-likelihood %.2f (below -25): is the guide term off?"):format(logp))
end)

t.test("the quick preset's curriculum starts from the demonstrator and hands control over in steps", function()
  -- The default schedule (threshold 0 over 10 games, alpha 0.1). Measured, seed 1, 2048-step games
  -- on the released game: beta 0 at the first update, 0.4 at update 10, 0.7 at 20, 1 from 30 on
  -- (the same with and without the guide term). A preset that lost its curriculum (beta 1 from
  -- the start, or a schedule that never raises it) fails here.
  local id = run { seed = 1, budget = 60 * 8192, eval_every = 1000 }
  local first, at20, final = metric(id, "beta", 1), metric(id, "beta", 20), last(id, "beta")
  print(("  curriculum: beta %.2f at update 1, %.2f at 20, %.2f at the end"):format(first, at20, final))
  assert(first <= 0.2, ("beta %.2f at the first update: the run did not start from the demonstrator"):format(first))
  assert(at20 > first and at20 < 1, ("beta %.2f at update 20: the curriculum did not move in steps"):format(at20))
  assert(final == 1, ("beta %.2f after 60 updates: the curriculum did not hand over control"):format(final))
end)

t.test("a cloned agent in full control keeps most of its score through its first PPO updates", function()
  -- 40 updates: 20 that train the critic alone, then 20 of the actor. Measured on the released
  -- game, seed 2: train_score_300 after 40 updates 0.000 (on the game before the fix, where red
  -- went for the flag, -0.24; a random policy there scored -3.1).
  local id = run { seed = 2, budget = 40 * 8192, eval_every = 1000, fixed_beta = 1 }
  local score = metric(id, "train_score_300", 40)
  print(("  beta 1: train_score_300 after 40 updates %.3f"):format(score))
  assert(score >= -0.5, ("score %.3f: the first PPO updates destroyed the clone"):format(score))
end)

t.test("reward phasing on pick-and-place keeps the clone while the discriminator warms up", function()
  -- 60 updates (20 of the critic alone) from the quick preset's clone, seed 1. Measured: the
  -- clone's training success (train_score_300) is 0.19 at the first update; after 60 updates
  -- 0.35 with the preset's 100-rollout warm-up of the discriminator and 0.06 without it (the
  -- random discriminator's R_d ranks the clone above the demonstrator, AUC 0.3-0.45).
  local warm = run_quick("reward", "pickplace", { seed = 1, budget = 60 * 1024, eval_every = 1000 })
  local cold = run_quick("reward", "pickplace", { seed = 1, budget = 60 * 1024, eval_every = 1000, airl = { warmup = 0 } })
  local w, c = metric(warm, "train_score_300", 60), metric(cold, "train_score_300", 60)
  print(("  pick-and-place, 60 updates: success %.3f with the warm-up, %.3f without"):format(w, c))
  assert(w >= 0.25, ("success %.3f after 60 updates with the warm-up: the clone was lost"):format(w))
  assert(c <= 0.15, ("success %.3f without the warm-up: the check no longer tells the two apart"):format(c))
end)

t.finish()
