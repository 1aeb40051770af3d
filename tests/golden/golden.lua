-- Golden runs: fixed-seed training and evaluation whose every output is compared bit for bit.
--
--   taskphase run tests/golden/golden.lua case=tp_tank|rp_pickplace|evaluate
--   taskphase run tests/golden/golden.lua case=old_checkpoint|old_formats dir=tests/golden [write=true]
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
  local domains = { { "tank", { episode_steps = 160 } }, { "pickplace", {} }, { "slide", {} },
    { "reach", {} } }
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
elseif case == "old_formats" then
  -- Checkpoints in the layouts before the field lists (PPO versions 2 and 3, AIRL states 1 and
  -- 2), written by the build that recorded old_formats.txt, must load and continue exactly.
  -- write=true makes the files; only a build that still writes PPO version 3 and AIRL state 2
  -- can (the version-2 and AIRL version-1 files are cut out of those, byte by byte).
  local dir = arg.dir or error("golden.lua: old_formats needs dir=tests/golden")
  local function read(name)
    local f = assert(io.open(dir .. "/" .. name, "rb"))
    local s = f:read("a")
    f:close()
    return s
  end
  local function write(name, s)
    local f = assert(io.open(dir .. "/" .. name, "wb"))
    f:write(s)
    f:close()
  end
  local TANK = { n = 4, seed = 7, threads = 2, episode_steps = 64 }
  -- Every option the later versions added, away from its default (guide term only in v3).
  local V2 = with(PPO, { hidden = { 8 }, minibatch = 64, seed = 7, activation = "relu",
    topology = "separate", value_loss = "clipped_only", vf_clip = 0.3, demo_term = "truncated",
    rho_bar = 0.8, demo_likelihood = "clipped", demo_injected = "out", norm_obs_update = false,
    critic_warmup = 1, demo_logp = "policy" })
  local V3 = with(V2, { demo_term = "sn_clip", is_norm = "code", guide_coef = 0.5,
    guide_decay = 0.9, guide_on = "demo", guide_loss = "mse" })
  local function tank_iter()
    return { steps = 4 * 32, beta = 0.5, mixer = "random_step", block = 4, fixed_rule = "paper",
      demo_random_prob = -1, demo_density = -1, random_density = -1 }
  end
  local PICK = { n = 4, seed = 8, threads = 2 }
  local RP = with(PPO, { hidden = { 16 }, gamma = 0.98, minibatch = 100, seed = 8 })
  local AIRL1 = { hidden = { 16 }, lr = 3e-4, adam_eps = 1e-8, gamma = 0.98, batch = 100,
    steps_per_update = 2, dense_form = "logit", dense_scale = 2.0, mixer = "random",
    normalize_obs = true, obs_clip = 10.0, seed = 8, demos = 4, demo_transitions = 200,
    demo_envs = 4, demo_seed = 12 }
  local AIRL2 = with(AIRL1, { dense_form = "f", label_smoothing = 0.05, input_noise = 0.1,
    skip_above = 0.95, update_every = 2, grad_penalty = 0.5, gp_eps = 0.2,
    dense_norm = "running", auc_expert = 64 })
  local function rp_iter(iter)
    return { steps = 4 * 50, reward_beta = 0.1 * iter }
  end
  if arg.write then
    for _, v in ipairs({ { "v2", V2 }, { "v3", V3 } }) do
      local env = taskphase.make("tank", TANK)
      local agent = taskphase.ppo(env, v[2])
      for _ = 1, 3 do agent:iterate(tank_iter()) end
      local bytes = agent:checkpoint()
      if v[1] == "v2" then
        -- Version 3 appended the guide term's 24 bytes to the definition: magic, version, the
        -- network (46 bytes with one hidden width), 13 doubles, 30 bytes, version 2's 17 bytes.
        local cut = 8 + 46 + 4 * #v[2].hidden + 104 + 30 + 17
        bytes = bytes:sub(1, 4) .. string.pack("<I4", 2) .. bytes:sub(9, cut) ..
          bytes:sub(cut + 24 + 1)
      end
      write("agent_" .. v[1] .. ".ckpt", bytes)
      write("env_" .. v[1] .. ".state", env:save_state())
    end
    for _, v in ipairs({ { "v1", AIRL1 }, { "v2", AIRL2 } }) do
      local env = taskphase.make("pickplace", PICK)
      local agent = taskphase.ppo(env, RP)
      local airl = taskphase.airl(env, v[2])
      for iter = 1, 3 do agent:iterate(with(rp_iter(iter), { reward = airl })) end
      local state = airl:save()
      if v[1] == "v1" then
        -- Version 2 added 52 bytes of options after the seed and 64 bytes at the end (rollout
        -- counter, noise stream, R_d statistics); version 1's header is "taskphase-airl-1".
        local magic, name, demos, envs, n, seed, inner = string.unpack("<s8s8i4i4i8I8s8", state)
        local H = #v[2].hidden
        local seed_end = 24 + 12 + 8 + 4 * H + 24 + 12 + 8 + 8 + #v[2].mixer + 1 + 8 + 8
        inner = string.pack("<s8", "taskphase-airl-1") .. inner:sub(25, seed_end) ..
          inner:sub(seed_end + 52 + 1, #inner - 64)
        state = string.pack("<s8s8i4i4i8I8s8", magic, name, demos, envs, n, seed, inner)
      end
      write("airl_" .. v[1] .. ".state", state)
      write("airl_agent_" .. v[1] .. ".ckpt", agent:checkpoint())
      write("airl_env_" .. v[1] .. ".state", env:save_state())
    end
  end
  for _, v in ipairs({ "v2", "v3" }) do
    local env = taskphase.make("tank", TANK)
    env:load_state(read("env_" .. v .. ".state"))
    local agent = taskphase.load(read("agent_" .. v .. ".ckpt"), env)
    emit("ppo_" .. v .. ".info", agent:info())
    for iter = 4, 5 do emit("ppo_" .. v .. ".iter" .. iter, agent:iterate(tank_iter())) end
    emit("ppo_" .. v .. ".checksum", agent:checksum())
  end
  for _, v in ipairs({ "v1", "v2" }) do
    local env = taskphase.make("pickplace", PICK)
    env:load_state(read("airl_env_" .. v .. ".state"))
    local agent = taskphase.load(read("airl_agent_" .. v .. ".ckpt"), env)
    local airl = taskphase.load_airl(read("airl_" .. v .. ".state"), env)
    emit("airl_" .. v .. ".config", airl:config())
    for iter = 4, 5 do
      emit("airl_" .. v .. ".iter" .. iter, agent:iterate(with(rp_iter(iter), { reward = airl })))
      emit("airl_" .. v .. ".stats" .. iter, airl:stats())
    end
    emit("airl_" .. v .. ".checksum", agent:checksum())
  end
else
  error("golden.lua: unknown case '" .. tostring(case) .. "'")
end
