-- Algorithm 1 of the paper as a loop: train, raise beta by the schedule, retrain, until beta = 1.
--
-- One iteration = one rollout + one learner update (agent:iterate). After each iteration the
-- schedule sees the finished episodes and the iteration's statistics and may raise beta; at set
-- intervals the agent alone (beta = 1 control, target reward only) is evaluated, and that score,
-- not the mixed-control training score, is the headline metric `eval_score`. Everything goes to
-- the results store in one transaction per iteration, and a checkpoint (agent, env, schedule and
-- loop state) is written every `checkpoint_every` iterations so a killed run resumes exactly.

local checkpoint = require("lib.checkpoint")
local ranks = require("lib.ranks")
local presets = require("lib.presets")

local M = {}

local function mean(xs)
  if #xs == 0 then return nil end
  local s = 0
  for _, x in ipairs(xs) do s = s + x end
  return s / #xs
end

local function field_values(episodes, key)
  local out = {}
  for _, ep in ipairs(episodes) do
    local v = ep[key]
    if type(v) == "boolean" then v = v and 1 or 0 end
    if type(v) == "number" then out[#out + 1] = v end
  end
  return out
end

-- Standard error of the mean of xs (0 for fewer than two values).
function M.standard_error(xs)
  local n = #xs
  if n < 2 then return 0 end
  local m = mean(xs)
  local ss = 0
  for _, x in ipairs(xs) do ss = ss + (x - m) * (x - m) end
  return math.sqrt(ss / (n - 1) / n)
end

-- Headline value of a list of evaluation episodes: mean game score (tank) or final success (arm).
function M.episode_score(episodes)
  local s = field_values(episodes, "score")
  if #s > 0 then return mean(s) end
  return mean(field_values(episodes, "success"))
end

-- Evaluates `policy` alone on fresh episodes of the env's domain with the env's own options.
-- `overrides` replaces domain options for the evaluation episodes only (e.g. longer games).
-- deterministic = false plays the policy's samples (as in training) instead of its mean action.
function M.evaluate(env, policy, episodes, seed, overrides, deterministic)
  local cfg = env:config()
  cfg.n, cfg.seed, cfg.threads = nil, nil, nil
  for k, v in pairs(overrides or {}) do cfg[k] = v end
  local eps = taskphase.evaluate(env.name, {
    policy = policy, episodes = episodes, seed = seed, config = cfg, threads = env.threads,
    deterministic = deterministic ~= false,
  })
  local scores = field_values(eps, "score")
  if #scores == 0 then scores = field_values(eps, "success") end
  local out = { eval_score = M.episode_score(eps), eval_return = mean(field_values(eps, "return")),
    eval_score_se = M.standard_error(scores) }
  local any = field_values(eps, "success_any")
  if #any > 0 then out.eval_success_any = mean(any) end
  local caps = field_values(eps, "blue_captures")
  if #caps > 0 then
    out.eval_blue_captures = mean(caps)
    out.eval_red_captures = mean(field_values(eps, "red_captures"))
  end
  return out, eps
end

local function check(o, key, kind)
  if type(o[key]) ~= kind then
    error(("curriculum.run: option '%s' must be a %s (got %s)"):format(key, kind, type(o[key])), 3)
  end
end

-- o = {
--   method = "temporal" | "reward" | "ppo" | "rnd" (PPO with intrinsic rewards: the agent's own
--   option, so it runs as "ppo" does) | "her" | "sail" (off-policy agents: iterate{steps} as "ppo"), env =, agent =, schedule =, run = (store run or nil),
--   steps = rollout steps per iteration (all instances together),
--   budget = total env steps, mixer = "random_step" | "random_block" | "fixed_step", block = m,
--   demo_random_prob = share of demonstrator steps replaced by a random action (nil: domain's),
--   airl = (reward phasing), anneal = {after = 0.75, lr =, ent_coef =, clip =, guide_coef =, disc_lr =}
--   (each given option set once, when beta first reaches `after` with at least `after_steps`
--   env steps done),
--   eval_every = iterations, eval_episodes = K, eval_seed = S,
--   checkpoint_every = iterations, replace_checkpoints = true (keep only the latest checkpoint),
--   label = progress label, resume = checkpoint table or nil,
--   args = the script's arguments, kept in every checkpoint so a resume runs with them,
--   log = function(iter, metrics) (optional console line)
-- }
-- In a data-parallel run (mpirun -np K, lib/ranks.lua) every rank calls it with its own env and
-- agent (steps = this rank's share); `run` is given on rank 0 alone, which also evaluates and
-- shows the progress. The ranks' episodes and statistics are merged before the schedule sees
-- them, so each holds the same beta, and a checkpoint holds every rank's state.
function M.run(o)
  check(o, "env", "userdata")
  check(o, "agent", "userdata")
  check(o, "schedule", "table")
  check(o, "steps", "number")
  check(o, "budget", "number")
  local method = o.method or "temporal"
  local known = false
  for _, m in ipairs(presets.methods) do known = known or m == method end
  if not known then
    error("curriculum.run: method must be " .. table.concat(presets.methods, " | "), 2)
  end
  if method == "reward" and o.airl == nil then error("curriculum.run: reward phasing needs `airl`", 2) end
  local env, agent, schedule, run = o.env, o.agent, o.schedule, o.run
  local eval_every = o.eval_every or 10
  local ckpt_every = o.checkpoint_every or 10
  local loop = { iter = 0, env_steps = 0, wall_s = 0, annealed = false, recent = {} }
  if o.resume then
    loop = o.resume.loop
    schedule:restore(o.resume.schedule)
  end
  if run and loop.iter == 0 then run:phase(schedule:value(), 1) end

  local lead = ranks.rank == 0
  local bar = lead and taskphase.progress { total = o.budget, label = o.label or method } or nil
  if bar then bar:update(loop.env_steps) end
  local last = {}
  while loop.env_steps < o.budget do
    local beta = schedule:value()
    local stats
    if method == "temporal" then
      stats = agent:iterate { steps = o.steps, beta = beta, mixer = o.mixer or "random_step", block = o.block,
        demo_random_prob = o.demo_random_prob }
    elseif method == "reward" then
      stats = agent:iterate { steps = o.steps, reward = o.airl, reward_beta = beta }
    else
      stats = agent:iterate { steps = o.steps }
    end
    stats = ranks.merge_iteration(stats, env.n)
    loop.iter = loop.iter + 1
    loop.env_steps = loop.env_steps + stats.env_steps
    loop.wall_s = loop.wall_s + stats.wall_seconds
    local episodes = stats.episode_list or {}

    local metrics = {}
    for k, v in pairs(stats) do
      if type(v) == "number" then metrics[k] = v end
    end
    -- The policy's log-std per action dimension (which dimension's noise the entropy is made of).
    for j, v in ipairs(stats.log_std or {}) do metrics["log_std_" .. j] = v end
    -- `beta` is the curriculum's phase variable; the learner's own `beta` is the control share
    -- (1 for reward phasing and plain PPO), kept as `control_beta`.
    metrics.control_beta = stats.beta
    metrics.beta = beta
    local train_score = M.episode_score(episodes)
    if train_score then metrics.train_score = train_score end
    -- The paper's curves: mean score of the last 300 training episodes of the phased task.
    loop.recent = loop.recent or {}
    -- Game score (tank), else success (arm): the same value as episode_score.
    local values = field_values(episodes, "score")
    if #values == 0 then values = field_values(episodes, "success") end
    for _, v in ipairs(values) do loop.recent[#loop.recent + 1] = v end
    while #loop.recent > 300 do table.remove(loop.recent, 1) end
    if #loop.recent > 0 then metrics.train_score_300 = mean(loop.recent) end
    -- Training throughput of the whole run so far (rollout, AIRL and learner; no evaluation).
    if loop.wall_s > 0 then metrics.train_steps_per_s = loop.env_steps / loop.wall_s end

    local logged = {}
    for _, ep in ipairs(episodes) do logged[#logged + 1] = ep end
    if lead and (loop.iter % eval_every == 0 or loop.env_steps >= o.budget) then
      -- Fresh evaluation episodes each time (seed varies with the iteration), so successive
      -- evaluations are independent samples of the agent's score.
      local seed = (o.eval_seed or 1000003) + 7919 * loop.iter
      local ev, eval_eps = M.evaluate(env, agent, o.eval_episodes or 32, seed)
      for k, v in pairs(ev) do metrics[k] = v end
      -- Evaluation episodes are stored beside the training ones, marked eval = 1 in `info`.
      for _, ep in ipairs(eval_eps) do
        ep.eval = 1
        logged[#logged + 1] = ep
      end
    end

    local raised = schedule:update(episodes, stats)
    if ranks.size > 1 then
      local agreed = schedule:state()
      agreed.iter, agreed.env_steps = loop.iter, loop.env_steps
      ranks.check_same("the schedule", agreed)
    end
    if o.anneal and not loop.annealed and schedule:value() >= o.anneal.after - 1e-12
        and loop.env_steps >= (o.anneal.after_steps or 0) then
      agent:set { lr = o.anneal.lr, ent_coef = o.anneal.ent_coef, clip = o.anneal.clip,
        guide_coef = o.anneal.guide_coef }
      if o.airl and o.anneal.disc_lr then o.airl:set { lr = o.anneal.disc_lr } end
      loop.annealed = true
      metrics.annealed = 1
    end
    -- Time the previous iteration spent writing the store and its checkpoint (this one's is
    -- known only after it is written).
    metrics.store_seconds = loop.store_s or 0
    local store_t0 = taskphase.clock()
    if run then
      run:log(loop.iter, metrics, { env_steps = loop.env_steps, episodes = logged })
      if raised then run:phase(schedule:value(), loop.iter + 1) end
    end
    if loop.iter % ckpt_every == 0 or loop.env_steps >= o.budget then
      if ranks.size > 1 then
        -- Identical learners are what the gradient average promises; checked where a resume
        -- would start from.
        ranks.check_same("the learner's parameters", { checksum = agent:checksum(),
          discriminator = o.airl and o.airl:checksum() or 0 })
      end
      local others = ranks.gather_states(agent, env, o.airl)  -- collective: every rank takes part
      if run then
        run:checkpoint(loop.iter, checkpoint.pack {
          loop = loop, schedule = schedule:state(), args = o.args, agent = agent:checkpoint(),
          env = env:save_state(), airl = o.airl and o.airl:save() or nil, ranks = others,
        }, { replace_older = o.replace_checkpoints == true })
      end
    end
    loop.store_s = taskphase.clock() - store_t0
    last = metrics
    local note = ("β=%.3f"):format(schedule:value())
    if metrics.eval_score then note = note .. (" eval=%.3f"):format(metrics.eval_score) end
    if bar then bar:update(loop.env_steps, note) end
    if o.log then o.log(loop.iter, metrics) end
  end
  if bar then bar:finish() end
  return last, loop
end

return M
