-- Golden runs: fixed-seed training and evaluation whose every output is compared bit for bit.
--
--   taskphase run tests/golden/golden.lua case=tp_tank|rp_pickplace|evaluate
--   taskphase run tests/golden/golden.lua case=old_checkpoint dir=tests/golden [write=true]
--
-- Prints one "key value" line per value (doubles with %.17g). tests/golden/test_golden*.cpp
-- compare the output with tests/golden/<case>.txt; see tests/golden/README.md to regenerate.
-- Every learner, mixer and AIRL option is given explicitly, so a change of a preset or of a
-- C++ default cannot move these numbers.

local case = arg.case or error("golden.lua: give case=tp_tank|rp_pickplace|evaluate")

-- Timings differ between runs; everything else must not.
local TIMING = { wall_seconds = true, collect_seconds = true, update_seconds = true,
  samples_per_s = true, collect_steps_per_s = true, update_samples_per_s = true,
  env_seconds = true, policy_seconds = true, demo_seconds = true, reward_seconds = true,
  gae_seconds = true }

local function emit(prefix, v)
  local t = type(v)
  if t == "table" then
    local keys = {}
    for k in pairs(v) do keys[#keys + 1] = k end
    table.sort(keys, function(a, b)
      if type(a) == "number" and type(b) == "number" then return a < b end
      return tostring(a) < tostring(b)
    end)
    for _, k in ipairs(keys) do
      if not TIMING[k] then emit(prefix .. "." .. tostring(k), v[k]) end
    end
  elseif t == "number" then
    if math.type(v) == "integer" then
      print(("%s %d"):format(prefix, v))
    else
      print(("%s %.17g"):format(prefix, v))
    end
  elseif t == "userdata" and v.totable then
    emit(prefix, v:totable())
  else
    print(("%s %s"):format(prefix, tostring(v)))
  end
end

local PPO = { hidden = { 32, 32 }, activation = "tanh", topology = "shared", log_std_init = 0.0,
  norm_obs = true, obs_clip = 10.0, gamma = 0.99, lam = 0.95, lr = 3e-4, adam_eps = 1e-5,
  clip = 0.2, ent_coef = 0.005, vf_coef = 0.5, max_grad_norm = 0.5, epochs = 2, minibatch = 128,
  value_loss = "clipped", vf_clip = 0.2, norm_reward = true, reward_clip = 10.0, norm_adv = true,
  demo_term = "sn_clip", is_norm = "demo_only", logz_weight = 1e-3, rho_bar = 1.0,
  target_kl = 0.0 }

local function with(t, extra)
  local out = {}
  for k, v in pairs(t) do out[k] = v end
  for k, v in pairs(extra) do out[k] = v end
  return out
end

if case == "tp_tank" then
  -- Temporal phasing on the tank: BC warm start, 20 iterations through all three mixers with a
  -- rising beta, a schedule change, and a checkpoint replayed on a fresh env.
  local dom = { episode_steps = 96 }
  local env = taskphase.make("tank", with(dom, { n = 8, seed = 3, threads = 2 }))
  local agent = taskphase.ppo(env, with(PPO, { seed = 3 }))
  emit("bc", agent:bc { steps = 8 * 192, loss = "mse", lr = 1e-3, epochs = 3,
    minibatch = 128, val_frac = 0.2, patience = 5, log_std_floor = -2.0, log_std_after = 0.0,
    fit_normalizer = true, agree_tol = 0.1, seed = 3 })
  local function mixer_opts(iter)
    local beta = math.min(1.0, 0.1 + 0.05 * iter)
    local o = { steps = 8 * 48, beta = beta, block = 4, fixed_rule = "paper",
      demo_random_prob = -1, demo_density = -1, random_density = -1, deterministic = false }
    if iter <= 8 then
      o.mixer = "random_step"
    elseif iter <= 14 then
      o.mixer = "random_block"
    else
      o.mixer = "fixed_step"
      o.fixed_rule = iter >= 18 and "prefix" or "paper"
    end
    if iter == 20 then o.beta = 1.0 end
    return o
  end
  local saved
  for iter = 1, 20 do
    if iter == 11 then agent:set { lr = 1e-4, ent_coef = 0.0, clip = 0.25 } end
    if iter == 13 then saved = { agent = agent:checkpoint(), env = env:save_state() } end
    emit("iter" .. iter, agent:iterate(mixer_opts(iter)))
  end
  emit("info", agent:info())
  emit("checksum", agent:checksum())
  local a, v = agent:act(env:observation(), { deterministic = true })
  emit("act", a)
  emit("act_value", v)
  a = agent:act(env:observation(), { deterministic = false, seed = 9 })
  emit("act_noisy", a)
  for _, det in ipairs({ true, false }) do
    emit("eval_agent_" .. tostring(det), taskphase.evaluate("tank", { policy = agent, episodes = 3,
      seed = 5, threads = 2, deterministic = det, config = dom }))
  end
  -- The checkpoint of iteration 12, resumed on a fresh env: the same iterations again.
  local env2 = taskphase.make("tank", with(dom, { n = 8, seed = 3, threads = 2 }))
  env2:load_state(saved.env)
  local agent2 = taskphase.load(saved.agent, env2)
  for iter = 13, 20 do emit("replay" .. iter, agent2:iterate(mixer_opts(iter))) end
  emit("replay_checksum", agent2:checksum())
  local path = os.tmpname()
  local f = assert(io.open(path, "wb"))
  f:write(saved.agent)
  f:close()
  local ok, eps = pcall(taskphase.evaluate, "tank", { policy = path, episodes = 2, seed = 5,
    threads = 2, deterministic = true, config = dom })
  os.remove(path)
  if not ok then error(eps) end
  emit("eval_checkpoint", eps)
elseif case == "rp_pickplace" then
  -- Reward phasing on pick-and-place: AIRL's reward mixed in with a falling dense weight.
  local env = taskphase.make("pickplace", { n = 4, seed = 2, threads = 2 })
  local agent = taskphase.ppo(env, with(PPO, { gamma = 0.98, minibatch = 100, seed = 2 }))
  local airl = taskphase.airl(env, { hidden = { 32, 32 }, lr = 3e-4, adam_eps = 1e-8, gamma = 0.98,
    batch = 100, steps_per_update = 2, dense_form = "softplus", dense_scale = 1.0,
    mixer = "constant", normalize_obs = true, obs_clip = 10.0, seed = 2, demos = 4,
    demo_transitions = 200, demo_envs = 4, demo_seed = 11 })
  for iter = 1, 10 do
    emit("iter" .. iter, agent:iterate { steps = 4 * 50, reward = airl,
      reward_beta = 0.1 * (iter - 1) })
  end
  emit("checksum", agent:checksum())
  emit("eval_agent", taskphase.evaluate("pickplace", { policy = agent, episodes = 3, seed = 5,
    threads = 2, deterministic = true }))
elseif case == "evaluate" then
  -- Every built-in policy on every domain.
  local domains = { { "tank", { episode_steps = 160 } }, { "pickplace", {} }, { "slide", {} } }
  for _, d in ipairs(domains) do
    for _, p in ipairs({ "demonstrator", "random", "idle" }) do
      emit(d[1] .. "." .. p, taskphase.evaluate(d[1], { policy = p, episodes = 3, seed = 7,
        threads = 2, config = d[2] }))
    end
  end
elseif case == "old_checkpoint" then
  -- A checkpoint written by an earlier build (format of tests/golden/agent_v1.ckpt) must load
  -- and continue exactly. write=true makes the files (only ever with the build that defines the
  -- format).
  local dir = arg.dir or error("golden.lua: old_checkpoint needs dir=tests/golden")
  local function make_env() return taskphase.make("tank", { n = 4, seed = 6, threads = 2, episode_steps = 64 }) end
  if arg.write then
    local env = make_env()
    local agent = taskphase.ppo(env, with(PPO, { hidden = { 8 }, minibatch = 64, seed = 6 }))
    for iter = 1, 3 do
      agent:iterate { steps = 4 * 32, beta = 0.5, mixer = "random_block", block = 4,
        fixed_rule = "paper", demo_random_prob = -1, demo_density = -1, random_density = -1 }
    end
    agent:save(dir .. "/agent_v1.ckpt")
    local f = assert(io.open(dir .. "/env_v1.state", "wb"))
    f:write(env:save_state())
    f:close()
  end
  local env = make_env()
  local f = assert(io.open(dir .. "/env_v1.state", "rb"))
  env:load_state(f:read("a"))
  f:close()
  local agent = taskphase.load(dir .. "/agent_v1.ckpt", env)
  emit("info", agent:info())
  for iter = 4, 5 do
    emit("iter" .. iter, agent:iterate { steps = 4 * 32, beta = 0.5, mixer = "random_block",
      block = 4, fixed_rule = "paper", demo_random_prob = -1, demo_density = -1,
      random_density = -1 })
  end
else
  error("golden.lua: unknown case '" .. tostring(case) .. "'")
end
