-- One experiment run from command-line arguments: build env, learner and curriculum, log to SQLite.
--
-- Used by scripts/temporal.lua, reward.lua, ppo.lua, rnd.lua, her.lua and sail.lua. Arguments
-- (key=value after the script):
--   domain=tank|pickplace|slide|reach (reach: her and sail only)  seed=N  preset=quick|paper|paper_batched  db=PATH
--   budget=ENV_STEPS  steps=ROLLOUT_STEPS  n=INSTANCES  threads=T  eval_every=I  eval_episodes=K
--   mixer=random_step|random_block|fixed_step  block=M  name=RUN_NAME  experiment=NAME
--   checkpoint_every=I  resume=RUN_ID (continue a killed or interrupted run from its last
--     checkpoint, with the arguments it was started with: only db=, threads= and quiet= may be
--     given besides, budget= to move its end (e.g. to extend a finished run) and final_eval=)
--   ppo.KEY=VALUE, env.KEY=VALUE, bc.KEY=VALUE, airl.KEY=VALUE: override one learner, domain,
--     behaviour-cloning or discriminator option (e.g. ppo.lr=3e-5 bc.loss=nll airl.lr=7e-5)
--   rnd.KEY=VALUE: one RND option of the rnd method (e.g. rnd.int_coef=0.5; docs/learners.md)
--   her.KEY=VALUE: one option of the her method's off-policy learner (e.g. her.batch=256,
--     her.demo_episodes=0 for HER without demonstrations; docs/learners.md)
--   sail.KEY=VALUE: one option of the sail method's learner, TD3's or SAIL's own (e.g.
--     sail.batch=128, sail.disc_lr=3e-4, sail.replace=false; docs/learners.md)
--   demo_random_prob=P: share of the demonstrator's steps replaced by a random action (tank: 0.2)
--   final_eval=K: episodes of the closing evaluation of the agent alone (tank: 32 games of 20480
--     steps; arm: 100 episodes; 0: none)
--   pretrain_steps=N: behaviour-clone the demonstrator on N of its steps before the first update
--     (any method; 0: no warm start); bc.KEY=VALUE then sets the cloning options
--   init=PATH:RUN[@ITER]: a new run whose agent starts from the network of run RUN's latest
--     checkpoint (at or before iteration ITER) in the results database PATH (its parameters,
--     observation statistics and reward scale; fresh Adam, this run's own options), e.g. to
--     fine-tune a trained policy with other learner settings (PPO methods; replaces the
--     preset's behaviour-cloning warm start)
--   anneal.KEY=VALUE: once beta reaches anneal.after (default 1) and the run has made
--     anneal.after_steps env steps (default 0), set the learner's lr, ent_coef, clip or
--     guide_coef (and reward phasing's disc_lr) to the values given, once; e.g.
--     anneal.guide_coef=0.01 weakens the tank preset's guide term when the curriculum ends
--   fixed_beta=B: temporal phasing held at control share B (a learning-health run, no schedule)
--   phase_every=K: reward phasing raises beta every K units of its schedule (iterations on the
--     arm, episodes on the tank) instead of the preset's; e.g. with larger rollouts
--   phase_window=K: temporal phasing checks its threshold over (and raises beta at most once
--     per) K units of its schedule (episodes on the tank, rollouts on the arm)
--
-- Data-parallel (mpirun -np K taskphase run scripts/temporal.lua ...; temporal, reward and ppo,
-- docs/scaling.md): n=, steps= and ppo.minibatch= are the run's totals, each rank stepping n/K
-- instances for steps/K steps per iteration with its own seed (taskphase.mpi.seed) and
-- minibatches of ppo.minibatch/K rows. Rank 0 alone writes the store (one run; the episodes of
-- every rank, instance numbers global) and the checkpoints (every rank's state in each), clones
-- the demonstrator (pretrain_steps) and evaluates; a resume restores every rank and needs the
-- same K.

local curriculum = require("lib.curriculum")
local checkpoint = require("lib.checkpoint")
local presets = require("lib.presets")
local schedules = require("lib.schedules")
local ranks = require("lib.ranks")
local selection = require("lib.selection")

local M = {}

local KNOWN = { domain = true, seed = true, preset = true, db = true, budget = true, steps = true,
  n = true, threads = true, eval_every = true, eval_episodes = true, mixer = true, block = true,
  name = true, experiment = true, resume = true, quiet = true, checkpoint_every = true,
  ppo = true, env = true, bc = true, airl = true, rnd = true, her = true, sail = true, fixed_beta = true, demo_random_prob = true,
  final_eval = true, pretrain_steps = true, phase_every = true, phase_window = true, init = true,
  anneal = true }

-- What anneal.KEY=VALUE may set and its range (those of agent:set and airl:set, checked here
-- because curriculum.run applies them only when beta gets there, perhaps hours later).
local ANNEAL_KEYS = { after = { 0, 1 }, after_steps = { 0, 2 ^ 53 }, lr = { 0, 1 }, ent_coef = { -1, 10 }, clip = { 1e-4, 10 },
  guide_coef = { 0, 1e6 }, disc_lr = { 0, 1 } }

local function copy(t)
  local out = {}
  for k, v in pairs(t or {}) do out[k] = type(v) == "table" and copy(v) or v end
  return out
end

local function positive_int(args, key, default)
  local v = args[key]
  if v == nil then return default end
  if math.type(v) ~= "integer" or v < 1 then
    error(("argument %s=%s must be a positive integer"):format(key, tostring(v)), 3)
  end
  return v
end

-- What a resume may set: where the run is stored and how it runs and reports, none of which
-- changes its results (they do not depend on the thread count). Everything else is the run's own.
local RESUME_FREE = { resume = true, db = true, threads = true, quiet = true }

local function same(a, b)
  if type(a) ~= "table" or type(b) ~= "table" then return a == b end
  for k, v in pairs(a) do if not same(v, b[k]) then return false end end
  for k in pairs(b) do if a[k] == nil then return false end end
  return true
end

local function show(v)
  if type(v) ~= "table" then return tostring(v) end
  local keys = {}
  for k in pairs(v) do keys[#keys + 1] = k end
  table.sort(keys, function(a, b) return tostring(a) < tostring(b) end)
  local parts = {}
  for _, k in ipairs(keys) do parts[#parts + 1] = ("%s=%s"):format(tostring(k), show(v[k])) end
  return "{" .. table.concat(parts, ", ") .. "}"
end

-- The arguments a resumed run goes on with: those it was started with, kept in its checkpoints,
-- so `resume=ID` alone continues it as it was (a default such as budget= is not silently taken
-- from the preset instead). An argument given again must agree with the run's own; budget= may
-- move the run's end and final_eval= change the closing evaluation played there.
-- Returns the arguments and the checkpoint it read (iteration, blob), which the resume loads.
local function resumed_args(method, given)
  local id = given.resume
  if math.type(id) ~= "integer" or id < 1 then error("argument resume must be a run id (an integer >= 1)", 3) end
  local db <close> = taskphase.store.open(given.db or "results.db")
  local runs = db:query("SELECT algorithm FROM runs WHERE id = ?1", id)
  if #runs == 0 then error(("resume=%d: no run with id %d in %s"):format(id, id, given.db or "results.db"), 3) end
  if runs[1].algorithm ~= method then
    error(("resume=%d: run %d is a %s run, not %s (resume it with scripts/%s.lua)"):format(id, id,
      runs[1].algorithm, method, runs[1].algorithm), 3)
  end
  local iter, blob = db:latest_checkpoint(id)
  if not iter then error(("run %d has no checkpoint to resume from"):format(id), 3) end
  local stored = checkpoint.unpack(blob).args
  if stored == nil then
    -- Checkpoints written before the arguments were kept: the caller's arguments are all there is.
    if not given.quiet then
      print(("note: run %d's checkpoint does not hold its arguments; it goes on with those given here"):format(id))
    end
    return given, iter, blob
  end
  local out = copy(stored)
  local differ = {}
  for k, v in pairs(given) do
    if RESUME_FREE[k] or k == "budget" or k == "final_eval" then
      out[k] = v
    elseif not same(v, stored[k]) then
      differ[#differ + 1] = ("%s=%s (the run was started %s)"):format(k, show(v),
        stored[k] == nil and ("without " .. k .. "=") or ("with " .. k .. "=" .. show(stored[k])))
    end
  end
  if #differ > 0 then
    table.sort(differ)
    error(("resume=%d: a resumed run keeps its own arguments, and these differ: %s; give only resume=, db=, threads=, quiet=, budget= and final_eval="):format(
      id, table.concat(differ, "; ")), 3)
  end
  return out, iter, blob
end

-- init=PATH:RUN[@ITER]: the agent part of that run's latest checkpoint (at or before ITER), and where it came from
-- ("PATH:RUN@ITER"). Read only; refused with a clear error before this run's store changes.
local function init_source(method, domain, spec)
  -- PATH:RUN or PATH:RUN@ITER (the run's latest checkpoint at or before iteration ITER).
  local path, id, at = tostring(spec):match("^(.+):(%d+)@(%d+)$")
  if not path then path, id = tostring(spec):match("^(.+):(%d+)$") end
  if not path then
    error(("argument init=%s must be PATH:RUN or PATH:RUN@ITER (a results database, the id of a run in it and optionally an iteration)"):format(tostring(spec)), 3)
  end
  id, at = math.tointeger(tonumber(id)), at and math.tointeger(tonumber(at))
  local f = io.open(path, "rb")
  if not f then error(("init=%s: no results database at %s"):format(spec, path), 3) end
  f:close()
  local src <close> = taskphase.store.open(path)
  local runs = src:query("SELECT algorithm, domain FROM runs WHERE id = ?1", id)
  if #runs == 0 then error(("init=%s: no run with id %d in %s"):format(spec, id, path), 3) end
  if runs[1].algorithm == "her" or runs[1].algorithm == "sail" then
    error(("init=%s: run %d is a %s run; init= starts a PPO agent from a PPO agent's network"):format(spec, id, runs[1].algorithm), 3)
  end
  if runs[1].domain ~= domain then
    error(("init=%s: run %d was trained on %s, this run is on %s"):format(spec, id, runs[1].domain, domain), 3)
  end
  local iter, blob = src:latest_checkpoint(id, at)
  if not iter then
    error(("init=%s: run %d has no checkpoint%s"):format(spec, id, at and (" at or before iteration %d"):format(at) or ""), 3)
  end
  return checkpoint.unpack(blob).agent, ("%s:%d@%d"):format(path, id, iter)
end

-- Runs `method` with the script arguments `args`; returns the run id and the final metrics.
function M.main(method, args)
  args = args or {}
  for k in pairs(args) do
    if type(k) == "string" and not KNOWN[k] then
      local names = {}
      for name in pairs(KNOWN) do names[#names + 1] = name end
      table.sort(names)
      error(("unknown argument '%s'; known: %s"):format(k, table.concat(names, ", ")), 2)
    end
  end
  local K, lead = ranks.size, ranks.rank == 0
  if K > 1 and method ~= "temporal" and method ~= "ppo" and method ~= "reward" then
    local why = {
      rnd = "RND's predictor and intrinsic statistics are per process",
      her = "the off-policy learners have no data-parallel update",
      sail = "the off-policy learners have no data-parallel update",
    }
    error(("data-parallel training (%d MPI ranks) supports the temporal, reward and ppo methods, not %s: %s; run it as one process (docs/scaling.md)"):format(
      K, method, why[method] or "it has no data-parallel update"), 2)
  end
  -- The store is rank 0's alone: it reads the run's own arguments and hands them on.
  local resume_iter, resume_blob
  if args.resume ~= nil then
    if lead then args, resume_iter, resume_blob = resumed_args(method, args) end
    args = ranks.share_table(args)
  end
  -- The arguments that define the run, as given (before the lists below are parsed), for its
  -- checkpoints.
  local own_args = {}
  for k, v in pairs(args) do
    if not RESUME_FREE[k] then own_args[k] = type(v) == "table" and copy(v) or v end
  end
  local domain = args.domain or "tank"
  local preset = args.preset or "quick"
  local seed = args.seed or 1
  if math.type(seed) ~= "integer" or seed < 0 then error("argument seed must be an integer >= 0", 2) end
  local p = presets.get(method, domain, preset)
  local off_policy = method == "her" or method == "sail"
  if off_policy and (args.ppo or args.pretrain_steps or args.bc or args.rnd or args.airl) then
    error(("ppo.KEY, rnd.KEY, airl.KEY, pretrain_steps and bc.KEY are PPO's; the %s method takes %s.KEY=VALUE"):format(method, method), 2)
  end
  local n = positive_int(args, "n", p.n)
  local steps = positive_int(args, "steps", p.steps)
  if steps % n ~= 0 then
    error(("steps=%d must be a multiple of n=%d (each instance runs steps/n per rollout)"):format(steps, n), 2)
  end
  local budget = positive_int(args, "budget", p.budget)
  if K > 1 then
    if n % K ~= 0 then
      error(("n=%d instances cannot be shared by %d ranks: give n= a multiple of %d"):format(n, K, K), 2)
    end
  end
  local threads = positive_int(args, "threads", 2)
  local db_path = args.db or "results.db"
  if args.final_eval ~= nil then
    local k = args.final_eval
    if math.type(k) ~= "integer" or k < 0 then error("argument final_eval must be an integer >= 0", 2) end
    if k == 0 then p.final_eval = nil elseif p.final_eval then p.final_eval.episodes = k end
  end
  local demo_random_prob = args.demo_random_prob
  if demo_random_prob == nil then demo_random_prob = p.demo_random_prob end
  if demo_random_prob ~= nil and (type(demo_random_prob) ~= "number" or demo_random_prob < 0 or demo_random_prob > 1) then
    error("argument demo_random_prob must be a number in [0, 1]", 2)
  end

  -- ppo.KEY=VALUE and env.KEY=VALUE override single learner or domain options of the preset.
  -- A list is written with commas: ppo.hidden=256,256,256.
  for _, group in ipairs({ "ppo", "airl", "her", "sail" }) do
    local t = args[group]
    for _, key in ipairs({ "hidden", "disc_hidden" }) do
      if type(t) == "table" and type(t[key]) == "string" then
        local list = {}
        for part in t[key]:gmatch("[^,]+") do
          local v = math.tointeger(tonumber(part))
          if not v or v < 1 then error(("argument %s.%s=%s must be positive integers separated by commas"):format(group, key, t[key]), 2) end
          list[#list + 1] = v
        end
        t[key] = list
      end
    end
  end
  for k, v in pairs(args.ppo or {}) do
    -- ppo.rnd.KEY=VALUE changes one RND option, like rnd.KEY=VALUE; it does not replace the table.
    if k == "rnd" and type(v) == "table" and type(p.ppo.rnd) == "table" then
      for rk, rv in pairs(v) do p.ppo.rnd[rk] = rv end
    else
      p.ppo[k] = v
    end
  end
  for k, v in pairs(args.env or {}) do p.env[k] = v end
  if args.pretrain_steps ~= nil then
    local k = args.pretrain_steps
    if math.type(k) ~= "integer" or k < 0 then error("argument pretrain_steps must be an integer >= 0", 2) end
    if k == 0 then p.pretrain_steps = nil else
      p.pretrain_steps = k
      p.bc = p.bc or { loss = "nll_clipped" }
    end
  end
  if args.init ~= nil then
    if off_policy then error(("argument init= starts a PPO agent; the %s method has none"):format(method), 2) end
    if args.pretrain_steps ~= nil or args.bc ~= nil then
      error("arguments init= and pretrain_steps= (or bc.KEY=) both give the agent its start; give one", 2)
    end
    p.pretrain_steps, p.bc = nil, nil  -- the network comes from the run named, not from cloning
  end
  if args.bc then
    if not p.pretrain_steps then error("bc.KEY=VALUE: this method and preset have no behaviour-cloning warm start (add pretrain_steps=N)", 2) end
    p.bc = p.bc or {}
    for k, v in pairs(args.bc) do p.bc[k] = v end
  end
  if args.rnd then
    if not (p.ppo.rnd) then error("rnd.KEY=VALUE: only the rnd method has intrinsic rewards", 2) end
    if type(args.rnd) ~= "table" then error("argument rnd must be given as rnd.KEY=VALUE", 2) end
    for k, v in pairs(args.rnd) do p.ppo.rnd[k] = v end
  end
  if args.her then
    if not p.her then error("her.KEY=VALUE: only the her method has an off-policy learner", 2) end
    if type(args.her) ~= "table" then error("argument her must be given as her.KEY=VALUE", 2) end
    for k, v in pairs(args.her) do p.her[k] = v end
  end
  if args.sail then
    if not p.sail then error("sail.KEY=VALUE: only the sail method has SAIL's learner", 2) end
    if type(args.sail) ~= "table" then error("argument sail must be given as sail.KEY=VALUE", 2) end
    for k, v in pairs(args.sail) do p.sail[k] = v end
  end
  if args.airl then
    if not p.airl then error("airl.KEY=VALUE: only reward phasing has a discriminator", 2) end
    for k, v in pairs(args.airl) do p.airl[k] = v end
  end
  if args.anneal ~= nil then
    if type(args.anneal) ~= "table" then error("argument anneal must be given as anneal.KEY=VALUE", 2) end
    if off_policy then error(("anneal.KEY=VALUE sets PPO's options; the %s method has none"):format(method), 2) end
    p.anneal = copy(p.anneal)
    for k, v in pairs(args.anneal) do
      if not ANNEAL_KEYS[k] then
        local names = {}
        for name in pairs(ANNEAL_KEYS) do names[#names + 1] = name end
        table.sort(names)
        error(("anneal.%s: unknown; anneal takes %s"):format(tostring(k), table.concat(names, ", ")), 2)
      end
      local lo, hi = ANNEAL_KEYS[k][1], ANNEAL_KEYS[k][2]
      if type(v) ~= "number" or not (v >= lo and v <= hi) then
        error(("argument anneal.%s must be a number in [%g, %g]"):format(k, lo, hi), 2)
      end
      p.anneal[k] = v
    end
    if p.anneal.after == nil then p.anneal.after = 1 end
    if p.anneal.disc_lr and method ~= "reward" then error("anneal.disc_lr: only reward phasing has a discriminator", 2) end
  end
  if args.fixed_beta ~= nil then
    local b = args.fixed_beta
    if method ~= "temporal" or type(b) ~= "number" or b < 0 or b > 1 then
      error("argument fixed_beta must be a number in [0, 1], with temporal phasing", 2)
    end
    p.schedule = function() return schedules.constant(b) end
  end
  if args.phase_every ~= nil then
    local k = args.phase_every
    if method ~= "reward" or math.type(k) ~= "integer" or k < 1 then
      error("argument phase_every must be an integer >= 1, with reward phasing", 2)
    end
    p.phase_every = k
  end
  if args.phase_window ~= nil then
    local k = args.phase_window
    if method ~= "temporal" or math.type(k) ~= "integer" or k < 1 or args.fixed_beta ~= nil then
      error("argument phase_window must be an integer >= 1, with temporal phasing (and no fixed_beta)", 2)
    end
    p.phase_window = k
  end
  local env_opts = copy(p.env)
  -- Each rank its share of the instances and its own episodes (rank 0: the run's seed itself).
  env_opts.n, env_opts.seed, env_opts.threads = n // K, taskphase.mpi.seed(seed), threads
  local env = taskphase.make(domain, env_opts)
  local ppo_opts = copy(p.ppo)
  ppo_opts.seed = seed  -- the same on every rank: one network
  if K > 1 then
    local mb = ppo_opts.minibatch
    if math.type(mb) ~= "integer" or mb % K ~= 0 then
      error(("ppo.minibatch=%s must be a multiple of the %d ranks (each takes minibatch/%d rows of it)"):format(
        tostring(mb), K, K), 2)
    end
    ppo_opts.minibatch = mb // K
  end
  local config = { method = method, domain = domain, preset = preset, seed = seed, n = n,
    steps = steps, budget = budget, env = copy(p.env), ppo = copy(p.ppo), airl = copy(p.airl), her = copy(p.her), sail = copy(p.sail),
    mixer = args.mixer or "random_step", block = args.block, bc = copy(p.bc), demo_random_prob = demo_random_prob,
    fixed_beta = args.fixed_beta, pretrain_steps = p.pretrain_steps, phase_every = p.phase_every,
    phase_window = p.phase_window, anneal = copy(p.anneal), ranks = K > 1 and K or nil }

  -- init=: read (by rank 0) and tried on a probe agent before the run is created, so a source
  -- that is missing or does not fit changes nothing. A resumed run goes on from its own state.
  local init_blob
  if args.init ~= nil and not args.resume then
    local from
    if lead then init_blob, from = init_source(method, domain, args.init) end
    init_blob = ranks.share_string(init_blob)
    local probe = taskphase.ppo(env, ppo_opts)
    local ok, err = pcall(probe.init_from, probe, init_blob)
    if not ok then error(("init=%s: %s"):format(args.init, tostring(err)), 2) end
    config.init = from
  end

  -- PPO's agents are given the MPI world (one rank outside mpirun: no collective is made).
  local world = not off_policy and taskphase.mpi.world or nil
  local db = lead and taskphase.store.open(db_path) or nil
  local run, resume_state, agent, airl
  if args.resume then
    -- Read (by resumed_args) before the run is taken over, so a refusal below leaves it as it was.
    local iter, blob = resume_iter, resume_blob
    resume_state = checkpoint.unpack(ranks.share_string(blob))
    local stored_ranks = resume_state.ranks and #resume_state.ranks + 1 or 1
    if stored_ranks ~= K then
      error(("resume=%d: the run was trained on %d rank%s and this is %d: resume it with mpirun -np %d%s"):format(
        args.resume, stored_ranks, stored_ranks == 1 and "" or "s", K, stored_ranks,
        stored_ranks == 1 and " (or without mpirun)" or ""), 2)
    end
    if lead then
      run = db:resume(args.resume)
      -- Iterations logged after the checkpoint are replayed from it (bit-identically: every
      -- random stream is in the checkpoint), so their rows are removed first and written again.
      run:rewind(iter)
    end
    local mine = lead and resume_state or resume_state.ranks[ranks.rank]
    if off_policy then
      agent = taskphase.load_off_policy(mine.agent, env)
    else
      agent = taskphase.load(mine.agent, env, world)
    end
    env:load_state(mine.env)
    if method == "reward" then
      -- Each rank its own discriminator state (the same parameters, its own sampling streams).
      airl = taskphase.load_airl(mine.airl, env, world)
    end
    if lead then print(("resuming run %d from iteration %d"):format(run.id, iter)) end
  elseif lead then
    run = db:new_run {
      name = args.name or ("%s-%s-%s-s%d"):format(method, domain, preset, seed),
      domain = domain, algorithm = method, seed = seed, experiment = args.experiment, config = config,
    }
  end
  if not args.resume then
    if method == "her" then
      local her_opts = copy(p.her)
      her_opts.seed = seed
      agent = taskphase.her(env, her_opts)
    elseif method == "sail" then
      local sail_opts = copy(p.sail)
      sail_opts.seed = seed
      agent = taskphase.sail(env, sail_opts)
    else
      agent = taskphase.ppo(env, ppo_opts, world)
      if init_blob then
        agent:init_from(init_blob)
        if lead and not args.quiet then print(("the agent starts from the network of %s"):format(config.init)) end
      end
    end
    if method == "reward" then
      local airl_opts = copy(p.airl)
      airl_opts.seed = seed
      airl = taskphase.airl(env, airl_opts, world)  -- the same seed on every rank: one network
    end
    if p.pretrain_steps and lead then
      -- Training on the initial task K_s (beta = 0): behaviour cloning of the demonstrator
      -- (on rank 0 alone; agent:share_learner below gives the clone to the other ranks).
      local bc_opts = copy(p.bc)
      bc_opts.steps = p.pretrain_steps
      local bc = agent:bc(bc_opts)
      -- The cloned agent alone on the evaluation episodes: where the curriculum starts from.
      local bc_eval = curriculum.evaluate(env, agent, args.eval_episodes or p.eval_episodes, 1000003)
      run:log(0, { bc_val_agreement = bc.val_agreement, bc_val_loss = bc.val_loss,
        bc_eval_score = bc_eval.eval_score }, { env_steps = 0 })
      if not args.quiet then
        print(("behaviour cloning on %d demonstrator steps: agreement %.3f, agent alone %.3f"):format(
          p.pretrain_steps, bc.val_agreement, bc_eval.eval_score))
      end
    end
    if p.pretrain_steps then agent:share_learner() end
    if lead then
      -- The demonstrator's level, measured on the same evaluation episodes as the agent.
      local demo = curriculum.evaluate(env, "demonstrator", args.eval_episodes or p.eval_episodes, 1000003)
      run:log(0, { demo_level = demo.eval_score }, { env_steps = 0 })
    end
  end

  local schedule = p.schedule()
  local final, loop = curriculum.run {
    method = method, env = env, agent = agent, airl = airl, schedule = schedule, run = run,
    steps = steps // K, budget = budget, mixer = args.mixer or "random_step", block = args.block,
    demo_random_prob = demo_random_prob, anneal = p.anneal, eval_every = positive_int(args, "eval_every", p.eval_every),
    eval_episodes = positive_int(args, "eval_episodes", p.eval_episodes), eval_seed = 1000003,
    checkpoint_every = positive_int(args, "checkpoint_every", p.checkpoint_every), resume = resume_state,
    args = own_args, replace_checkpoints = p.replace_checkpoints,
    label = ("%s %s s%d"):format(method, domain, seed),
  }
  if K > 1 and not args.quiet then
    -- One line per rank: what each holds at the end (the ranks were checked to agree); beta is
    -- the schedule's after its last decision (the store's last phase).
    print(("rank %d of %d: %d iterations, %d env steps, beta %.6f, policy checksum %.17g%s"):format(
      ranks.rank, K, loop.iter, loop.env_steps, schedule:value(), agent:checksum(),
      airl and (", discriminator checksum %.17g"):format(airl:checksum()) or ""))
  end
  if not lead then return nil, final end
  if p.final_eval then
    -- The headline measurement at the end of the run: the agent alone on fresh episodes of the
    -- paper's length (tank: 20480-step games, whatever length the training games had).
    local fe = p.final_eval
    -- Both the mean action and the policy's own samples (what training plays), same episodes.
    local ev = curriculum.evaluate(env, agent, fe.episodes, 2000003, fe.env)
    local es = curriculum.evaluate(env, agent, fe.episodes, 2000003, fe.env, false)
    final.final_eval_score, final.final_eval_se = ev.eval_score, ev.eval_score_se
    final.final_eval_sampled_score, final.final_eval_sampled_se = es.eval_score, es.eval_score_se
    run:log(loop.iter, { final_eval_score = ev.eval_score, final_eval_se = ev.eval_score_se,
      final_eval_return = ev.eval_return,
      final_eval_sampled_score = es.eval_score, final_eval_sampled_se = es.eval_score_se },
      { env_steps = loop.env_steps })
    if not args.quiet then
      print(("final evaluation, %d episodes (%s): mean action %.3f ± %.3f, sampled %.3f ± %.3f (standard errors)"):format(
        fe.episodes, fe.label, ev.eval_score, ev.eval_score_se, es.eval_score, es.eval_score_se))
    end
    -- The agent the run's own evaluations rated best, on the same closing episodes (which it was
    -- not chosen on): on the tank the agent's score swings by points per game between
    -- evaluations once the guide term is released, so the last agent need not be the best one
    -- training found. Where only the last checkpoint is kept, the best is the last agent.
    local best = selection.best(db, run.id)
    if best then
      local bv, bs = ev, es
      if best.iter ~= loop.iter then
        local _, blob = db:latest_checkpoint(run.id, best.iter)
        local chosen = selection.load_agent(blob, env, method)
        bv = curriculum.evaluate(env, chosen, fe.episodes, 2000003, fe.env)
        bs = curriculum.evaluate(env, chosen, fe.episodes, 2000003, fe.env, false)
      end
      final.final_best_eval_score, final.final_best_eval_sampled_score = bv.eval_score, bs.eval_score
      run:log(loop.iter, { final_best_eval_score = bv.eval_score, final_best_eval_se = bv.eval_score_se,
        final_best_eval_sampled_score = bs.eval_score, final_best_eval_sampled_se = bs.eval_score_se,
        best_iter = best.iter, best_eval_score = best.score, best_candidates = best.candidates },
        { env_steps = loop.env_steps })
      if not args.quiet then
        print(("  the agent of iteration %d (%s): mean action %.3f ± %.3f, sampled %.3f ± %.3f"):format(best.iter,
          best.iter == loop.iter and "the last, also the best evaluated" or ("best of %d evaluations, %.3f there"):format(
            best.candidates, best.score), bv.eval_score, bv.eval_score_se, bs.eval_score, bs.eval_score_se))
      end
    end
  end
  run:finish()
  if not args.quiet then
    print(("run %d finished: %d iterations, %d env steps, final eval_score %s, beta %s"):format(
      run.id, loop.iter, loop.env_steps, tostring(final.eval_score), tostring(final.beta)))
    print(("training throughput %.0f env-steps/s (rollout, AIRL and learner; %.0f s of %s)"):format(
      final.train_steps_per_s or 0, loop.wall_s, "training"))
    print(("results: %s (run id %d)"):format(db_path, run.id))
  end
  return run.id, final
end

return M
