-- Reference checks: our learners on tasks no one here designed, at the budgets and settings of
-- rl-baselines3-zoo's benchmark table (its hyperparams/*.yml), so their scores can be set against it.
--
-- taskphase run scripts/reference.lua algo=td3|ddpg|ppo seed=N db=PATH [budget=ENV_STEPS threads=T
--   eval_every=STEPS eval_episodes=K final_eval=K name=RUN_NAME experiment=NAME quiet=true]
--
-- td3, ddpg on pendulum (Gymnasium's Pendulum-v1): the zoo's settings for both -- (400, 300)
--   ReLU networks, gamma 0.98, lr 1e-3, buffer 200,000, Gaussian noise 0.1, 10,000 random steps
--   before learning, then after every episode as many updates as it had steps (train_freq
--   [1, episode], gradient_steps -1), batch 256, tau 0.005; 20,000 steps. The zoo reports
--   TD3 -152 +- 90 and DDPG -152 +- 94 (mean +- std over its evaluation episodes).
-- ppo on pendulum: the zoo's settings (4 environments x 1024 steps per update, gamma 0.9, lambda
--   0.95, 10 epochs of minibatches of 64, lr 1e-3, clip 0.2, no entropy bonus, SB3's default
--   (64, 64) tanh actor and critic, its value loss vf_coef * MSE, gradient norm 0.5, no
--   normalisation); 100,000 steps. The zoo's run explores with gSDE (use_sde, resampled every 4
--   steps), which taskphase does not have: ours is PPO's plain state-independent Gaussian. The
--   zoo reports -172 +- 104.
-- Every `eval_every` steps the deterministic policy plays `eval_episodes` fresh episodes; at the
-- end `final_eval` of them. Results go to the store like every other run (algorithm = algo).

local ZOO = {
  td3 = { hidden = { 400, 300 }, gamma = 0.98, actor_lr = 1e-3, critic_lr = 1e-3, buffer_size = 200000,
    noise = 0.1, start_steps = 10000, updates_per_step = 1, batch = 256, polyak = 0.995 },
  ddpg = { hidden = { 400, 300 }, gamma = 0.98, actor_lr = 1e-3, critic_lr = 1e-3, buffer_size = 200000,
    noise = 0.1, start_steps = 10000, updates_per_step = 1, batch = 256, polyak = 0.995 },
  ppo = { hidden = { 64, 64 }, topology = "separate", activation = "tanh", gamma = 0.9, lam = 0.95,
    epochs = 10, minibatch = 64, lr = 1e-3, clip = 0.2, ent_coef = 0, vf_coef = 0.5, value_loss = "mse",
    max_grad_norm = 0.5, norm_reward = false, norm_obs = false, norm_adv = true, log_std_init = 0 },
}
local PPO_ENVS, PPO_STEPS = 4, 4096
local KNOWN = { algo = true, seed = true, db = true, budget = true, threads = true, eval_every = true,
  eval_episodes = true, final_eval = true, name = true, experiment = true, quiet = true }

local args = arg or {}
for k in pairs(args) do
  if type(k) == "string" and not KNOWN[k] then
    local names = {}
    for n in pairs(KNOWN) do names[#names + 1] = n end
    table.sort(names)
    error(("unknown argument '%s'; known: %s"):format(k, table.concat(names, ", ")))
  end
end
local algo = args.algo or "td3"
if not ZOO[algo] then error(("argument algo=%s: choose td3 | ddpg | ppo"):format(tostring(algo))) end
local function count(key, default)
  local v = args[key]
  if v == nil then return default end
  if math.type(v) ~= "integer" or v < 1 then error(("argument %s must be a positive integer"):format(key)) end
  return v
end
local seed = args.seed or 1
if math.type(seed) ~= "integer" or seed < 0 then error("argument seed must be an integer >= 0") end
local ppo = algo == "ppo"
local budget = count("budget", ppo and 100000 or 20000)
local eval_every = count("eval_every", ppo and 8192 or 2000)
local eval_episodes = count("eval_episodes", 10)
local final_eval = count("final_eval", 100)
local threads = count("threads", 1)
-- Off-policy: one 200-step episode per iteration, then as many updates; PPO: one rollout.
local T = ppo and PPO_STEPS or 200

local env = taskphase.make("pendulum", { n = ppo and PPO_ENVS or 1, seed = seed, threads = threads })
local opts = {}
for k, v in pairs(ZOO[algo]) do opts[k] = v end
opts.seed = seed
local agent = taskphase[algo](env, opts)
local db = taskphase.store.open(args.db or "results.db")
local config = { method = algo, domain = "pendulum", seed = seed, budget = budget, learner = opts,
  reference = "rl-baselines3-zoo benchmark.md, hyperparams/" .. algo .. ".yml Pendulum-v1" }
local run = db:new_run { name = args.name or ("%s-pendulum-s%d"):format(algo, seed), domain = "pendulum",
  algorithm = algo, seed = seed, experiment = args.experiment, config = config }

local function evaluate(episodes, eval_seed)
  local eps = taskphase.evaluate("pendulum", { policy = agent, episodes = episodes, seed = eval_seed })
  local s, ss = 0, 0
  for _, e in ipairs(eps) do s = s + e["return"]; ss = ss + e["return"] * e["return"] end
  local m = s / #eps
  return m, math.sqrt(math.max(0, ss / #eps - m * m))
end

local bar = taskphase.progress { total = budget, label = algo .. " pendulum s" .. seed }
local steps, iter, wall = 0, 0, 0
while steps < budget do
  local st = agent:iterate { steps = T }
  iter, steps, wall = iter + 1, steps + st.env_steps, wall + st.wall_seconds
  local metrics = {}
  for k, v in pairs(st) do if type(v) == "number" then metrics[k] = v end end
  metrics.train_steps_per_s = steps / wall
  if steps % eval_every < T or steps >= budget then
    metrics.eval_return, metrics.eval_return_std = evaluate(eval_episodes, 1000003 + 7919 * iter)
    metrics.eval_score = metrics.eval_return
  end
  run:log(iter, metrics, { env_steps = steps, episodes = st.episode_list })
  bar:update(steps, metrics.eval_return and ("eval=%.1f"):format(metrics.eval_return) or nil)
end
bar:finish()
local m, sd = evaluate(final_eval, 2000003)
run:log(iter, { final_eval_return = m, final_eval_return_std = sd }, { env_steps = steps })
run:finish()
if not args.quiet then
  print(("%s on pendulum, seed %d: %d steps in %.0f s; final evaluation over %d episodes: %.1f ± %.1f (std)"):format(
    algo, seed, steps, wall, final_eval, m, sd))
end
