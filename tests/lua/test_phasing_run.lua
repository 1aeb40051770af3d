-- A short temporal- and reward-phasing run through the real shell writes the expected phases,
-- metrics and episodes to a real database.
local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. here .. "/../../scripts/?.lua;" .. package.path

local t = require("harness")
local experiment = require("lib.experiment")

local db_path = os.tmpname()
os.remove(db_path)

local function one(db, sql, ...)
  local rows = db:query(sql, ...)
  return rows[1]
end

t.test("temporal phasing on the tank logs phases, metrics and episodes", function()
  local id = experiment.main("temporal", { domain = "tank", preset = "quick", seed = 2, db = db_path,
    env = { episode_steps = 2048 }, budget = 65536, n = 8, steps = 4096, eval_every = 4, eval_episodes = 2, threads = 2, quiet = true })
  local db = taskphase.store.open(db_path)
  t.eq(one(db, "SELECT status FROM runs WHERE id = ?", id).status, "finished", "run status")
  -- Nested options are stored flattened with dots, as the shell reads option tables.
  local cfg = one(db, [[SELECT json_extract(config, '$.method') AS m, json_extract(config, '$."ppo.lr"') AS lr FROM runs WHERE id = ?]], id)
  t.eq(cfg.m, "temporal", "config stored as JSON")
  t.near(cfg.lr, 3e-4, 1e-12, "learner options in the config")
  -- Phase 0 is the initial beta = 0; the code's first check passes at once, so phase 1 is 0.1.
  local phases = db:query("SELECT idx, beta, first_iter FROM phases WHERE run = ? ORDER BY idx", id)
  t.eq(phases[1].beta, 0.0, "initial phase")
  t.near(phases[2].beta, 0.1, 1e-12, "first raise")
  t.eq(phases[2].first_iter, 2, "phase 1 starts after the first iteration")
  local iters = one(db, "SELECT count(DISTINCT iter) AS n FROM metrics WHERE run = ? AND iter > 0", id).n
  t.eq(iters, 16, "one metrics iteration per rollout (65536 / 4096)")
  for _, key in ipairs({ "beta", "eval_score", "policy_loss", "value_loss", "entropy", "approx_kl",
    "demo_share", "samples_per_s" }) do
    local r = one(db, "SELECT count(*) AS n FROM metrics WHERE run = ? AND key = ?", id, key)
    if r.n == 0 then error("metric '" .. key .. "' was not logged") end
  end
  t.eq(one(db, "SELECT count(*) AS n FROM metrics WHERE run = ? AND key = 'demo_level' AND iter = 0", id).n, 1, "demonstrator level")
  t.eq(one(db, "SELECT count(*) AS n FROM metrics WHERE run = ? AND key = 'bc_val_agreement'", id).n, 1, "K_s training logged")
  -- 8 instances of 2048-step episodes over 8192 steps each: 32 training episodes.
  t.eq(one(db, "SELECT count(*) AS n FROM episodes WHERE run = ? AND json_extract(info, '$.eval') IS NULL", id).n, 32, "training episodes")
  local ev = one(db, "SELECT count(*) AS n FROM episodes WHERE run = ? AND json_extract(info, '$.eval') = 1", id).n
  t.eq(ev, 8, "evaluation episodes (2 per evaluation, 4 evaluations)")
  -- The demonstrator's share of control falls as beta rises.
  local share = one(db, "SELECT value FROM metrics WHERE run = ? AND key = 'demo_share' AND iter = 1", id).value
  t.near(share, 1.0, 1e-9, "beta = 0 in the first iteration: the demonstrator acts everywhere")
  local later = one(db, "SELECT value FROM metrics WHERE run = ? AND key = 'demo_share' AND iter = 2", id).value
  t.near(later, 0.9, 0.05, "beta = 0.1: about 90 % demonstrator steps")
end)

t.test("reward phasing on pick-and-place logs AIRL statistics and fixed-clock phases", function()
  local id = experiment.main("reward", { domain = "pickplace", preset = "quick", seed = 1, db = db_path,
    budget = 101 * 1024, eval_every = 50, eval_episodes = 4, threads = 2, quiet = true })
  local db = taskphase.store.open(db_path)
  t.eq(one(db, "SELECT status FROM runs WHERE id = ?", id).status, "finished", "run status")
  -- Every 50 updates beta rises by 0.05: 101 updates give phases 0, 0.05, 0.1.
  local phases = db:query("SELECT beta, first_iter FROM phases WHERE run = ? ORDER BY idx", id)
  t.eq(#phases, 3, "phases")
  t.near(phases[3].beta, 0.1, 1e-12, "beta after 101 updates")
  t.eq(phases[2].first_iter, 51, "first raise after 50 updates")
  for _, key in ipairs({ "disc_loss", "disc_acc_expert", "disc_acc_policy", "dense_reward_mean", "reward_beta",
      "dense_auc", "f_auc" }) do
    local r = one(db, "SELECT count(*) AS n FROM metrics WHERE run = ? AND key = ?", id, key)
    t.eq(r.n, 101, "metric " .. key)
  end
  t.eq(one(db, "SELECT value FROM metrics WHERE run = ? AND key = 'control_beta' AND iter = 5", id).value, 1.0,
    "reward phasing leaves control to the agent")
  -- The quick arm preset starts from behaviour cloning of the demonstrator (51,200 steps), and the
  -- run ends with the agent alone on 100 episodes, mean action and samples.
  local bc = one(db, "SELECT value FROM metrics WHERE run = ? AND key = 'bc_eval_score' AND iter = 0", id)
  t.eq(bc ~= nil, true, "the warm start's evaluation is logged")
  local cfg = one(db, "SELECT json_extract(config, '$.pretrain_steps') AS k FROM runs WHERE id = ?", id)
  t.eq(cfg.k, 51200, "pretrain_steps in the stored config")
  for _, key in ipairs({ "final_eval_score", "final_eval_sampled_score" }) do
    local r = one(db, "SELECT value FROM metrics WHERE run = ? AND key = ?", id, key)
    t.eq(r ~= nil and r.value >= 0 and r.value <= 1, true, key .. " is a success rate")
  end
end)

t.test("phase_every sets the reward-phasing clock and is stored with the run", function()
  local id = experiment.main("reward", { domain = "pickplace", preset = "quick", seed = 1, db = db_path,
    budget = 5 * 1024, phase_every = 2, pretrain_steps = 0, eval_every = 100, eval_episodes = 1,
    final_eval = 0, threads = 1, quiet = true })
  local db = taskphase.store.open(db_path)
  local phases = db:query("SELECT beta, first_iter FROM phases WHERE run = ? ORDER BY idx", id)
  t.eq(#phases, 3, "5 updates, a raise every 2: phases 0, 0.05, 0.1")
  t.eq(phases[2].first_iter, 3, "first raise after 2 updates")
  t.eq(phases[3].first_iter, 5, "second raise after 4 updates")
  t.eq(one(db, "SELECT json_extract(config, '$.phase_every') AS k FROM runs WHERE id = ?", id).k, 2,
    "phase_every in the stored config")
end)

t.test("phase_window sets the temporal-phasing window and is stored with the run", function()
  local id = experiment.main("temporal", { domain = "tank", preset = "quick", seed = 2, db = db_path,
    env = { episode_steps = 2048 }, budget = 4 * 2048, n = 4, steps = 2048, pretrain_steps = 0, phase_window = 3, eval_every = 100,
    eval_episodes = 1, final_eval = 0, threads = 1, quiet = true })
  local db = taskphase.store.open(db_path)
  t.eq(one(db, "SELECT json_extract(config, '$.phase_window') AS k FROM runs WHERE id = ?", id).k, 3,
    "phase_window in the stored config")
end)

t.test("anneal.KEY=VALUE sets the learner's options once beta reaches anneal.after", function()
  -- fixed_beta = 1: beta is 1 from the first iteration, so the release lands after it.
  local id = experiment.main("temporal", { domain = "tank", preset = "quick", seed = 2, db = db_path,
    env = { episode_steps = 2048 }, budget = 3 * 2048, n = 4, steps = 2048, pretrain_steps = 0, fixed_beta = 1,
    anneal = { guide_coef = 0.01, lr = 1e-4, after_steps = 0 }, eval_every = 100, eval_episodes = 1, final_eval = 0, threads = 1, quiet = true })
  local db = taskphase.store.open(db_path)
  local g = db:query("SELECT iter, value FROM metrics WHERE run = ? AND key = 'guide_coef' ORDER BY iter", id)
  t.eq(#g, 3, "one guide weight per update")
  t.eq(g[1].value, 1.0, "the preset's guide weight in the update before the release")
  t.near(g[2].value, 0.01, 1e-15, "the released weight from the next update on")
  t.near(g[3].value, 0.01, 1e-15, "and it stays")
  t.eq(one(db, "SELECT iter FROM metrics WHERE run = ? AND key = 'annealed'", id).iter, 1, "the release is logged once")
  local cfg = one(db, [[SELECT json_extract(config, '$."anneal.guide_coef"') AS g, json_extract(config, '$."anneal.after"') AS a
    FROM runs WHERE id = ?]], id)
  t.near(cfg.g, 0.01, 1e-15, "anneal in the stored config")
  t.eq(cfg.a, 1, "anneal.after defaults to 1")
  -- A threshold run that never gets there keeps the preset's weight.
  local id2 = experiment.main("temporal", { domain = "tank", preset = "quick", seed = 2, db = db_path,
    env = { episode_steps = 2048 }, budget = 2 * 2048, n = 4, steps = 2048, pretrain_steps = 0,
    anneal = { guide_coef = 0.01 }, eval_every = 100, eval_episodes = 1, final_eval = 0, threads = 1, quiet = true })
  t.eq(one(db, "SELECT max(value) AS v FROM metrics WHERE run = ? AND key = 'guide_coef'", id2).v, 1.0,
    "beta < 1: no release")
  -- after_steps: beta is 1 at once, the release waits until 4096 env steps are done (iteration 2).
  local id3 = experiment.main("temporal", { domain = "tank", preset = "quick", seed = 2, db = db_path,
    env = { episode_steps = 2048 }, budget = 3 * 2048, n = 4, steps = 2048, pretrain_steps = 0, fixed_beta = 1,
    anneal = { guide_coef = 0.01, after_steps = 4096 }, eval_every = 100, eval_episodes = 1, final_eval = 0, threads = 1, quiet = true })
  local g3 = db:query("SELECT value FROM metrics WHERE run = ? AND key = 'guide_coef' ORDER BY iter", id3)
  t.eq(g3[1].value, 1.0, "no release before after_steps")
  t.eq(g3[2].value, 1.0, "no release before after_steps (the update that reaches them)")
  t.near(g3[3].value, 0.01, 1e-15, "released once after_steps are done")
end)

t.test("bad arguments are rejected by name", function()
  t.raises(function() experiment.main("temporal", { domain = "tank", budgett = 5 }) end, "budgett")
  t.raises(function() experiment.main("temporal", { domain = "chess" }) end, "chess")
  t.raises(function() experiment.main("temporal", { domain = "tank", preset = "slow" }) end, "preset")
  t.raises(function() experiment.main("temporal", { domain = "tank", steps = 1000, n = 3, db = db_path }) end, "multiple")
  t.raises(function() experiment.main("reward", { domain = "tank", phase_every = 0, db = db_path }) end, "phase_every must be an integer >= 1")
  t.raises(function() experiment.main("temporal", { domain = "tank", phase_every = 4, db = db_path }) end, "with reward phasing")
  t.raises(function() experiment.main("reward", { domain = "tank", phase_window = 4, db = db_path }) end, "with temporal phasing")
  t.raises(function() experiment.main("temporal", { domain = "tank", phase_window = 0.5, db = db_path }) end, "phase_window must be an integer >= 1")
  -- anneal is checked before anything runs, though it applies only when beta gets there.
  t.raises(function() experiment.main("temporal", { domain = "tank", anneal = { guide = 0.1 }, db = db_path }) end, "anneal.guide: unknown")
  t.raises(function() experiment.main("temporal", { domain = "tank", anneal = { guide_coef = -1 }, db = db_path }) end, "anneal.guide_coef must be a number in")
  t.raises(function() experiment.main("temporal", { domain = "tank", anneal = { after = 1.5 }, db = db_path }) end, "anneal.after must be a number in")
  t.raises(function() experiment.main("temporal", { domain = "tank", anneal = 3, db = db_path }) end, "anneal.KEY=VALUE")
  t.raises(function() experiment.main("temporal", { domain = "tank", anneal = { disc_lr = 1e-4 }, db = db_path }) end, "only reward phasing")
  t.raises(function() experiment.main("her", { domain = "reach", anneal = { lr = 1e-4 }, db = db_path }) end, "has none")
end)

os.remove(db_path)
os.remove(db_path .. "-wal")
os.remove(db_path .. "-shm")
t.finish()
