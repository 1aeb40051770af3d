-- Hyperparameters per (method, domain, preset) as data: `paper` follows the appendix, `quick` fits a 2-core machine.
--
-- Where each value comes from and why `quick` differs (appendix tables, the authors' code, the
-- measurements): docs/phasing.md, "Preset values and their reasons".
--
-- A method is a list of layers; a layer maps a scope ("any", "tank", "arm" or one domain) to a
-- base table and the overlays `quick` and `paper`, each listing only what it changes. A preset is
-- the merge of, layer by layer and scope by scope, the base and the preset's overlay. In the data
-- a schedule is a table {kind = "threshold" | "fixed" | "constant", ...} and a function is a value
-- computed from the merged preset; get() returns the schedule as a function building it.

local schedules = require("lib.schedules")

local M = {}

-- A preset never shares a table with the data or with another preset: experiment.lua sets its
-- fields in place.
local function copy(v)
  if type(v) ~= "table" then return v end
  local out = {}
  for k, x in pairs(v) do out[k] = copy(x) end
  return out
end

-- Tables merge key by key; a list (hidden = {128, 128}) or any other value replaces.
local function merge(into, overlay)
  for k, v in pairs(overlay or {}) do
    if type(v) == "table" and v[1] == nil and type(into[k]) == "table" then
      merge(into[k], v)
    else
      into[k] = copy(v)
    end
  end
  return into
end

local function with(a, b) return merge(copy(a), b) end

local TANK_FINAL = { episodes = 32, env = { episode_steps = 20480 }, label = "20480-step games" }
local ARM_FINAL = { episodes = 100, label = "episodes" }
local CONSTANT = { kind = "constant", beta = 1 }

-- The quick phasing presets' warm start: behaviour cloning on `steps` demonstrator steps.
local function warm_start(steps)
  return { pretrain_steps = steps, bc = { loss = "nll_clipped" }, ppo = { norm_obs_update = false, critic_warmup = 20 } }
end

-- The PPO methods' runs: instances, rollout, budget, evaluations, checkpoints.
local PPO_RUNS = {
  tank = {
    base = { env = {}, eval_episodes = 32, checkpoint_every = 10, final_eval = TANK_FINAL },
    paper = { n = 1, steps = 20480, budget = 30000 * 20480, eval_every = 50 },
    quick = { n = 16, steps = 16 * 512, budget = 3000000, eval_every = 120 },
  },
  arm = {
    base = { env = {}, steps = 1024, eval_episodes = 50, checkpoint_every = 25, final_eval = ARM_FINAL },
    paper = { n = 1, budget = 20000000, eval_every = 50 },
    quick = { n = 16, budget = 300000, eval_every = 15 },
  },
}

-- Table A.1's learner (temporal phasing, plain PPO).
local TABLE_A1 = {
  tank = {
    base = { ppo = { hidden = { 512, 512 }, topology = "shared", value_clip = true, gamma = 0.99, lam = 0.94, lr = 3e-5,
      clip = 0.3, ent_coef = 0.005, epochs = 3, minibatch = 2048 } },
    quick = { ppo = { hidden = { 128, 128 }, lr = 3e-4, minibatch = 1024, topology = "separate" } },
  },
  arm = {
    base = { ppo = { hidden = { 256, 256, 256 }, topology = "shared", value_clip = true, gamma = 0.98, lam = 0.95, lr = 3e-4,
      clip = 0.2, ent_coef = 0.005, epochs = 3, minibatch = 256 } },
    quick = { ppo = { hidden = { 128, 128 } } },
  },
}

-- Table A.2's learner (reward phasing, RND); on the arm it is Table A.1's.
local TABLE_A2 = {
  tank = {
    base = { ppo = { hidden = { 512, 512 }, topology = "shared", value_clip = true, gamma = 0.99, lam = 0.95, lr = 3e-4,
      clip = 0.2, ent_coef = 0.005, epochs = 3, minibatch = 2048 } },
    quick = { ppo = { hidden = { 128, 128 }, minibatch = 1024 } },
  },
  arm = TABLE_A1.arm,
}

local TEMPORAL = {
  tank = {
    base = { schedule = { kind = "threshold", alpha = 0.1, threshold = 0, unit = "episodes", metric = "score" } },
    paper = { phase_window = 50 },
    quick = with(warm_start(16 * 2048 * 4), { phase_window = 10, demo_random_prob = 0,
      ppo = { guide_on = "all", guide_coef = 1, ent_coef = 0 } }),
  },
  arm = {
    base = { phase_window = 50,
      schedule = { kind = "threshold", alpha = 0.015, beta0 = 0.1, unit = "rollouts", metric = "mean_reward" } },
    quick = with(warm_start(1024 * 50), { ppo = { topology = "separate" }, budget = 3500000, eval_every = 50 }),
  },
  pickplace = { base = { schedule = { threshold = 0.2 } } },
  -- Slide's quick preset updates on 16 x 1024 steps, as its reward-phasing preset does: an update of
  -- 1024 holds about one success of the push script's clone (docs/results.md, "Slide: larger
  -- updates"); phase_window 3 keeps the schedule's window at about 50 x 1024 steps.
  slide = {
    base = { schedule = { threshold = 0.1 } },
    quick = { pretrain_steps = 204800, steps = 16384, budget = 5000000, eval_every = 10, phase_window = 3,
      ppo = { hidden = { 256, 256, 256 }, minibatch = 4096, lr = 1e-4, epochs = 4, value_clip = false, max_grad_norm = 10 } },
  },
}

local REWARD = {
  tank = {
    base = { schedule = { kind = "fixed", alpha = 0.05, unit = "episodes" },
      airl = { hidden = { 128, 128 }, lr = 3e-4, gamma = 0.99 } },
    paper = { phase_every = 100, airl = { demos = 50, batch = 20480 } },
    quick = { phase_every = 20, airl = { demos = 16, batch = 1024 } },
  },
  arm = {
    base = { schedule = { kind = "fixed", unit = "iterations", late = { after = 0.75 } },
      anneal = { after = 0.75, lr = 7e-5, ent_coef = 0.001, disc_lr = 7e-5 },
      airl = { hidden = { 128, 128 }, lr = 3e-4, gamma = 0.98 } },
    paper = { phase_every = 200, schedule = { alpha = 0.015, late = { alpha = 0.001 } }, airl = { demos = 1024 } },
    quick = with(warm_start(1024 * 50), { phase_every = 50, schedule = { alpha = 0.05, late = { alpha = 0.05 } },
      budget = 1500000, env = { end_on_fall = false },
      ppo = { topology = "separate", epochs = 4, minibatch = 1024, value_clip = false, max_grad_norm = 10 },
      airl = { demos = 256, dense_form = "f", input_noise = 1, skip_above = 0.8, lr = 7e-5, warmup = 100 } }),
  },
  slide = {
    quick = { pretrain_steps = 204800, steps = 16384, phase_every = 8, budget = 4000000, eval_every = 10,
      ppo = { hidden = { 256, 256, 256 }, minibatch = 4096, lr = 1e-4 },
      airl = { warmup = 20, steps_per_update = 16, dense_scale = 0.1 } },
  },
}

local PLAIN = { any = { base = { schedule = CONSTANT } } }

local RND = {
  any = {
    base = { ppo = { rnd = { hidden = { 32, 32 }, features = 16, activation = "tanh", int_coef = 1, ext_coef = 2,
      int_gamma = 0.99, proportion = 0.25, init_steps = 6400 } } },
    quick = { ppo = { rnd = { init_steps = function(p) return p.steps // p.n end } } },
  },
}

local HER = {
  tank = {
    base = { env = { flag_goal = true }, n = 2, eval_episodes = 32, replace_checkpoints = true, final_eval = TANK_FINAL,
      schedule = CONSTANT, her = { gamma = 0.99, target_low = 0, target_high = 100, buffer_size = 300000 } },
    paper = { steps = 2 * 20480, budget = 30000 * 20480, eval_every = 25, checkpoint_every = 25,
      her = { hidden = { 512, 512 }, actor_lr = 1e-4, critic_lr = 1e-4, demo_episodes = 20 } },
    quick = { env = { episode_steps = 2048 }, steps = 2 * 2048, budget = 3000000, eval_every = 80, checkpoint_every = 100,
      her = { hidden = { 128, 128 }, actor_lr = 3e-4, critic_lr = 3e-4, demo_episodes = 50 } },
  },
  arm = {
    base = { env = {}, n = 2, steps = 100, her = {}, eval_every = 100, eval_episodes = 20, checkpoint_every = 1000,
      replace_checkpoints = true, final_eval = ARM_FINAL, schedule = CONSTANT },
    paper = { budget = 2500000 },
    quick = { budget = 500000 },
  },
  reach = { base = { her = { target_low = -50, target_high = 0 } } },
}

local SAIL = {
  tank = {
    base = { env = {}, n = 10, steps = 20480, eval_episodes = 32, checkpoint_every = 10, replace_checkpoints = true,
      final_eval = TANK_FINAL, schedule = CONSTANT,
      sail = { hidden = { 512, 512 }, gamma = 0.99, batch = 2048, demo_batch = 1024, demo_buffer_size = 600000,
        disc_batch = 2048, reward_low = -1, reward_high = 1 } },
    paper = { n = 1, budget = 30000 * 20480, eval_every = 50 },
    quick = { env = { episode_steps = 2048 }, budget = 3000000, eval_every = 10,
      sail = { hidden = { 128, 128 }, batch = 256, demo_batch = 128, disc_batch = 256, updates_per_step = 0.25,
        buffer_size = 300000 } },
  },
  arm = {
    base = { env = {}, n = 2, steps = 1024, sail = {}, eval_every = 20, eval_episodes = 20, checkpoint_every = 100,
      replace_checkpoints = true, final_eval = ARM_FINAL, schedule = CONSTANT },
    paper = { budget = 2500000 },
    quick = { budget = 500000 },
  },
  reach = { base = { sail = { reward_low = -1, reward_high = 0 } } },
}

-- Each domain a method accepts, and the scopes whose layers it reads after "any".
local PPO_DOMAINS = { tank = { "tank" }, pickplace = { "arm", "pickplace" }, slide = { "arm", "slide" } }
local GOAL_DOMAINS = with(PPO_DOMAINS, { reach = { "arm", "reach" } })

-- The methods, in the order the error messages list them. `batched`: paper_batched applies.
local METHODS = {
  { name = "temporal", layers = { PPO_RUNS, TABLE_A1, TEMPORAL }, domains = PPO_DOMAINS, batched = true },
  { name = "reward", layers = { PPO_RUNS, TABLE_A2, REWARD }, domains = PPO_DOMAINS, batched = true },
  { name = "ppo", layers = { PPO_RUNS, TABLE_A1, PLAIN }, domains = PPO_DOMAINS, batched = true },
  { name = "rnd", layers = { PPO_RUNS, TABLE_A2, PLAIN, RND }, domains = PPO_DOMAINS, batched = true },
  { name = "her", layers = { HER }, domains = GOAL_DOMAINS },
  { name = "sail", layers = { SAIL }, domains = GOAL_DOMAINS },
}
local BY_NAME, ALL, BATCHED = {}, {}, {}
for _, m in ipairs(METHODS) do
  BY_NAME[m.name] = m
  ALL[#ALL + 1] = m.name
  if m.batched then BATCHED[#BATCHED + 1] = m.name end
end

-- The window and the interval are the preset's phase_window and phase_every, read when the
-- schedule is built: the command line may change them after get() returns.
local BUILD = {
  constant = function(s) return schedules.constant(s.beta) end,
  threshold = function(s, p)
    return schedules.threshold { alpha = s.alpha, beta0 = s.beta0, window = p.phase_window, threshold = s.threshold,
      unit = s.unit, metric = s.metric }
  end,
  fixed = function(s, p) return schedules.fixed { alpha = s.alpha, every = p.phase_every, unit = s.unit, late = s.late } end,
}

local function derive(t, p)
  for k, v in pairs(t) do
    if type(v) == "function" then t[k] = v(p) elseif type(v) == "table" then derive(v, p) end
  end
end

local function resolve(m, domain, preset)
  local p = {}
  for _, layer in ipairs(m.layers) do
    merge(p, layer.any and layer.any.base)
    merge(p, layer.any and layer.any[preset])
    for _, scope in ipairs(m.domains[domain]) do
      merge(p, layer[scope] and layer[scope].base)
      merge(p, layer[scope] and layer[scope][preset])
    end
  end
  derive(p, p)
  local spec = p.schedule
  p.schedule = function() return BUILD[spec.kind](spec, p) end
  return p
end

-- `paper_batched`: the paper preset with its samples per update collected from BATCH_INSTANCES
-- instances at once instead of one (docs/phasing.md, "Presets").
-- Every method by name, in the order of METHODS (what curriculum.run accepts too).
M.methods = ALL

M.BATCH_INSTANCES = 16
function M.batched(p, domain)
  local k = M.BATCH_INSTANCES
  if p.steps % (p.n * k) ~= 0 then
    error(("paper_batched: %d steps per update cannot be split over %d instances"):format(p.steps, p.n * k), 3)
  end
  p.n = p.n * k
  return p
end

-- {env = domain options, n = instances, steps = rollout steps per iteration, budget = env steps,
-- ppo | her | sail = learner options, airl = discriminator options, schedule = function() ->
-- schedule, eval_every, eval_episodes, checkpoint_every, final_eval, and the method's own keys}.
function M.get(method, domain, preset)
  local m = BY_NAME[method]
  if not m then
    error(("unknown method '%s'; choose %s"):format(tostring(method), table.concat(ALL, " | ")), 2)
  end
  if preset == "paper_batched" then
    if not m.batched then
      error(("preset = 'paper_batched' is for the PPO methods (%s); %s's paper preset already collects from its reference's instances: use preset=paper"):format(
        table.concat(BATCHED, " | "), method), 2)
    end
    return M.batched(M.get(method, domain, "paper"), domain)
  end
  if preset ~= "quick" and preset ~= "paper" then
    error(("preset = '%s' is not allowed; choose quick | paper | paper_batched"):format(tostring(preset)), 2)
  end
  if not m.domains[domain] then
    error(("domain = '%s' is not allowed; choose tank | pickplace | slide (reach: the her and sail methods only)"):format(tostring(domain)), 2)
  end
  return resolve(m, domain, preset)
end

return M
