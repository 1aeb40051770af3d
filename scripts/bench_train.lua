-- Training throughput of a preset, stage by stage: real iterations into a scratch database.
--
-- taskphase run scripts/bench_train.lua method=temporal|reward|ppo domain=tank|pickplace|slide
--   preset=quick|paper|paper_batched iterations=K [threads=T n=N steps=S ppo.KEY=VALUE ...]
-- Prints env-steps/s of the training loop (rollout, reward hook, learner, store) and where the
-- time went: env stepping, the policy's forward passes during the rollout, the demonstrator and
-- mixer, the reward hook (AIRL), GAE, PPO's epochs (with their GFLOP/s) and the store. The first
-- `skip` iterations (default 2) are left out (first-touch allocations, critic warm-up is not).
-- Then the preset's limit on this machine and the share of it the training reached (below).

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

local experiment = require("lib.experiment")
local presets = require("lib.presets")

local args = {}
for k, v in pairs(arg or {}) do if type(k) == "string" then args[k] = v end end
local method = args.method or "temporal"
local iterations = args.iterations or 20
local skip = args.skip or 2
args.method, args.iterations, args.skip = nil, nil, nil
if math.type(iterations) ~= "integer" or iterations < 1 then error("iterations must be a positive integer") end
if math.type(skip) ~= "integer" or skip < 0 or skip >= iterations then
  error("skip must be an integer in [0, iterations)")
end

local domain, preset = args.domain or "tank", args.preset or "quick"
local p = presets.get(method, domain, preset)
local steps = args.steps or p.steps
local db_path = os.tmpname()
os.remove(db_path)
args.db, args.budget, args.quiet = db_path, iterations * steps, true
args.eval_every, args.final_eval = iterations + 1, 0
args.domain, args.preset = domain, preset

local id = experiment.main(method, args)
-- Under mpirun (data-parallel training) rank 0 alone holds the store and reports.
if taskphase.mpi.rank ~= 0 then return end
local db = taskphase.store.open(db_path)
local function total(key)
  local r = db:query("SELECT sum(value) AS s FROM metrics WHERE run = ? AND key = ? AND iter > ?", id, key, skip)
  return r[1] and r[1].s or 0
end
local env_steps = total("env_steps")
local wall = total("wall_seconds") + total("store_seconds")
local collect, envs, pol, demo = total("collect_seconds"), total("env_seconds"), total("policy_seconds"), total("demo_seconds")
local reward, gae, update, store = total("reward_seconds"), total("gae_seconds"), total("update_seconds"), total("store_seconds")
local epochs_samples = total("epochs") * steps

-- FLOPs of PPO's epochs: forward 2 and backward 4 multiply-adds per weight and sample (the
-- backward pass also forms the input gradients, except for the first layer; counted anyway).
local probe = taskphase.make(domain, { n = 1 })
local ppo = {}
for k, v in pairs(p.ppo) do ppo[k] = v end
for k, v in pairs(args.ppo or {}) do ppo[k] = v end
local function weights(widths)
  local w, prev = 0, probe.obs_dim
  for _, h in ipairs(widths) do w = w + prev * h + h; prev = h end
  return w, prev
end
local hidden = ppo.hidden or { 64, 64 }
local trunk, last = weights(hidden)
local nets = ppo.topology == "separate" and 2 * trunk or trunk
local per_sample = 6 * (nets + last * (probe.act_dim + 1))
local gflops = update > 0 and per_sample * epochs_samples / update / 1e9 or 0

local n = args.n or p.n
local threads = args.threads or 1

-- The preset's limit on this machine: its environment stepping alone (random actions, the
-- preset's instances and threads: `taskphase bench`'s loop) plus the policy's forward passes
-- during the rollout, PPO's epochs and (reward phasing) AIRL's products (below), each at the
-- rate the BLAS reaches alone on the same products and batch (the networks spread over the
-- threads as the learners' lanes are). The demonstrator, GAE and the store are not in it: a run
-- that spends time there is further from its limit.
local function nets_of(batch)
  local actor, critic = { probe.obs_dim }, { probe.obs_dim }
  for _, h in ipairs(hidden) do actor[#actor + 1], critic[#critic + 1] = h, h end
  if ppo.topology == "separate" then
    actor[#actor + 1], critic[#critic + 1] = probe.act_dim, 1
    return { actor, critic }, batch
  end
  actor[#actor + 1] = probe.act_dim + 1  -- the trunk with its two heads as one product
  if threads > 1 and batch >= 32 then return { actor, actor }, batch // 2 end  -- column halves
  return { actor }, batch
end
local function blas_rate(batch)
  local nets, cols = nets_of(batch)
  return taskphase.bench.blas { nets = nets, batch = cols, threads = threads, reps = 5 }
end
local env_opts = { n = n, threads = threads, seconds = 2 }
for k, v in pairs(p.env or {}) do env_opts[k] = v end
local env_rate = taskphase.bench.stepping(domain, env_opts).env_steps_per_s
local minibatch = ppo.minibatch or 1024
local update_rate, rollout_rate = blas_rate(minibatch), blas_rate(n)
local limit_env = env_steps / env_rate
local limit_policy = (per_sample / 3) * env_steps / (rollout_rate * 1e9)
local limit_update = per_sample * epochs_samples / (update_rate * 1e9)

-- AIRL: the discriminator counts its own products (disc_gflop: its updates, the rollout's R_d and
-- the AUC's expert scores) and the expert rows whose log-probabilities it asked of the policy
-- (one forward pass of the actor each); the BLAS's rate is taken on g's layers at one lane's
-- batch (h has the same layers on twice the rows) and on the actor at a step's expert rows.
local disc_gflop, disc_rate, limit_airl = total("disc_gflop"), 0, 0
local logp_gflop, logp_rate = 0, 0
if p.airl then
  local airl = {}
  for k, v in pairs(p.airl) do airl[k] = v end
  for k, v in pairs(args.airl or {}) do airl[k] = v end
  local g = { probe.obs_dim }
  for _, h in ipairs(airl.hidden or { 128, 128 }) do g[#g + 1] = h end
  g[#g + 1] = 1
  local rows = 2 * math.min(airl.batch or 1024, steps)  -- a step's policy and expert rows
  local lanes = threads > 1 and { g, g } or { g }
  disc_rate = taskphase.bench.blas { nets = lanes, batch = rows // #lanes, threads = threads, reps = 5 }
  local actor = nets_of(1)[1]  -- the separate topology's actor, or the shared trunk with its heads
  logp_gflop = total("disc_logp_rows") * 2 * (trunk + last * (actor[#actor])) / 1e9
  logp_rate = taskphase.bench.blas { nets = { actor }, batch = rows // 2, threads = 1, reps = 5 }
  limit_airl = disc_gflop / disc_rate + logp_gflop / logp_rate
end
local limit = env_steps / (limit_env + limit_policy + limit_update + limit_airl)
local limit_without_airl = env_steps / (limit_env + limit_policy + limit_update)
local limit_without_policy = env_steps / (limit_env + limit_update)  -- stepping and epochs only

local result = { env_steps = env_steps, wall = wall, steps_per_s = env_steps / wall, gflops = gflops,
  stages = { env = envs, policy = pol, demonstrator = demo, collect_rest = collect - envs - pol - demo,
    reward = reward, gae = gae, update = update, store = store,
    other = wall - collect - reward - gae - update - store },
  disc_gflops = reward > 0 and (disc_gflop + logp_gflop) / reward or 0,
  limit = { steps_per_s = limit, without_policy = limit_without_policy, without_airl = limit_without_airl,
    env_steps_per_s = env_rate, update_gflops = update_rate, rollout_gflops = rollout_rate,
    disc_gflops = disc_rate, logp_gflops = logp_rate,
    share = (env_steps / wall) / limit } }
print(("bench train: %s %s preset=%s, %d iterations of %d steps (%d instances), %d thread(s), first %d left out")
  :format(method, domain, preset, iterations, steps, n, args.threads or 1, skip))
print(("training: %.0f env-steps/s (%.2f s for %d steps)"):format(env_steps / wall, wall, math.floor(env_steps)))
local function row(name, s, extra)
  print(("  %-28s %8.3f s %6.1f %%  %s"):format(name, s, 100 * s / wall, extra or ""))
end
row("env stepping", envs, ("%.0f env-steps/s of stepping alone"):format(env_steps / math.max(envs, 1e-9)))
row("policy during rollout", pol, ("%.0f samples/s"):format(env_steps / math.max(pol, 1e-9)))
row("demonstrator and mixer", demo)
row("rest of collection", collect - envs - pol - demo)
row("reward hook (AIRL)", reward, disc_gflop > 0 and
  ("%.1f GFLOP/s in the products (discriminator %.2f, policy's log-probabilities %.2f GFLOP per iteration)")
  :format(result.disc_gflops, disc_gflop / (iterations - skip), logp_gflop / (iterations - skip)) or nil)
row("GAE and batch preparation", gae)
row("PPO epochs", update, ("%.1f GFLOP/s (%.2f MFLOP per sample)"):format(gflops, per_sample / 1e6))
row("store and checkpoints", store)
row("other", wall - collect - reward - gae - update - store)
print(("limit: %.0f env-steps/s; training runs at %.1f %% of it (%.1f %% of %.0f, stepping and epochs alone)")
  :format(limit, 100 * result.limit.share, 100 * env_steps / wall / limit_without_policy, limit_without_policy))
if p.airl then
  print(("  (%.1f %% of %.0f without the discriminator in the limit)"):format(100 * env_steps / wall / limit_without_airl,
    limit_without_airl))
end
print(("  env stepping alone          %8.3f s  %.0f env-steps/s (random actions, %d instances, %d thread(s))")
  :format(limit_env, env_rate, n, threads))
print(("  policy at the BLAS's rate   %8.3f s  %.1f GFLOP/s on batches of %d")
  :format(limit_policy, rollout_rate, n))
print(("  PPO epochs at the BLAS's rate %6.3f s  %.1f GFLOP/s on minibatches of %d (the epochs ran at %.0f %% of it)")
  :format(limit_update, update_rate, minibatch, 100 * gflops / update_rate))
if p.airl then
  print(("  AIRL at the BLAS's rate     %8.3f s  %.1f GFLOP/s on the discriminator's layers, %.1f on the actor's (AIRL ran at %.0f %% of it)")
    :format(limit_airl, disc_rate, logp_rate, 100 * limit_airl / math.max(reward, 1e-12)))
end
db:close()
os.remove(db_path)
return result
