-- Hyperparameters per (method, domain, preset): `paper` follows the appendix, `quick` fits a 2-core machine.
--
-- Sources: phasing.md §2.6-2.8 (temporal), §3.4-3.5 (reward), learners.md §1. Where the appendix
-- and the authors' code differ, the appendix value is used (noted inline). `quick` keeps the
-- structure of `paper` (same schedule rules, same losses) and shrinks what costs time: shorter
-- windows, smaller networks, and a larger learning rate to match.

local schedules = require("lib.schedules")

local M = {}

local ARM = { pickplace = true, slide = true }

-- The warm start of the quick phasing presets: behaviour cloning of the demonstrator on `steps`
-- of its steps, fitting sigma with box-edge actions as tail probabilities (nll_clipped); PPO then
-- keeps the observation statistics the clone was fitted with and trains the critic alone for its
-- first 20 updates.
local function warm_start(p, steps)
  p.pretrain_steps = steps
  p.bc = { loss = "nll_clipped" }
  p.ppo.norm_obs_update = false
  p.ppo.critic_warmup = 20
end

-- Each preset returns {env = domain options, n = instances, ppo = learner options, steps = rollout
-- steps per iteration, budget = env steps, schedule = function() -> schedule, eval_every,
-- eval_episodes, checkpoint_every, anneal, airl = AIRL options}.
local function tank(method, preset)
  local p = {}
  if preset == "paper" then
    p.env = {}  -- 20480-step episodes, ±1 per capture
    p.n = 1     -- one environment, one whole episode per rollout, as in the code
    p.steps = 20480
    p.budget = 30000 * 20480  -- the appendix's curves span up to 30,000 episodes
    p.eval_every, p.eval_episodes = 50, 32
  else
    -- Games of the paper's 20480 steps. A flag is dropped where its carrier dies and never goes
    -- home, so a long game is mostly a middle game with the flags about the field, where flags
    -- change hands 2-3x as often as in the opening; trained on 2048-step games (the quick preset
    -- until this was measured) the agent plays the opening only and, evaluated on the paper's
    -- games, scored -0.30 +- 0.02 at 155 M steps, against +0.10 to +0.58 from 60 M steps on
    -- with 20480-step games (docs/results.md, "Tank: training on the paper's 20480-step games").
    -- env.episode_steps=2048 gives the previous preset.
    p.env = {}
    p.n = 16
    p.steps = 16 * 512
    p.budget = 3000000
    -- 32 games of 20480 steps cost 655,360 steps of evaluation, so it runs every 983,040 steps.
    p.eval_every, p.eval_episodes = 120, 32
  end
  p.checkpoint_every = 10
  -- Every tank run ends with the agent alone on 32 games of the paper's 20480 steps.
  p.final_eval = { episodes = 32, env = { episode_steps = 20480 }, label = "20480-step games" }
  if method == "temporal" or method == "ppo" then
    -- Table A.1; shared tanh trunk as in the code; lambda 0.94 and ent 0.005 as stated (the code's
    -- construction order gave 0.95 / 0.01 by accident).
    p.ppo = { hidden = { 512, 512 }, topology = "shared", value_clip = true, gamma = 0.99, lam = 0.94, lr = 3e-5, clip = 0.3,
      ent_coef = 0.005, epochs = 3, minibatch = 2048 }
    if preset ~= "paper" then
      -- Separate actor and critic (docs/phasing.md, "quick preset"): with a shared trunk the
      -- critic's first value-loss gradients reshape the features a warm-started actor relies on.
      p.ppo.hidden, p.ppo.lr, p.ppo.minibatch = { 128, 128 }, 3e-4, 1024
      p.ppo.topology = "separate"
    end
    if method == "temporal" and preset ~= "paper" then
      -- Algorithm 1's line 1, train(pi, K_s) at beta = 0, done as behaviour cloning of the
      -- demonstrator (8192 of its steps per instance, the opening of a game); the paper preset
      -- starts at 0.1 as the code did.
      -- The demonstrator acts without random injection. It was chosen on the game before the red
      -- AI was fixed, where with the injection the mixed-control games of beta = 0.1 scored -0.33
      -- per game, below the threshold of 0 before the agent had done anything; on the released
      -- game the injected demonstrator scores +0.30 +- 0.05 alone (docs/tank.md), so the reason is
      -- gone, but the runs of docs/results.md on the released game use this preset as it is
      -- (demo_random_prob=0.2 gives the paper's behaviour policy).
      warm_start(p, 16 * 2048 * 4)
      p.demo_random_prob = 0
      -- The guide term (not in the paper; docs/phasing.md): every update also fits the
      -- demonstrator's action on every state of the rollout, the agent's own included (DAgger's
      -- labels), at a constant weight of 1. Without it PPO drifts away from the clone once beta
      -- is 1 (20 M steps: the agent alone -13.9 per 20480-step game against the clone's -2.2).
      -- No entropy bonus: it inflates sigma on the dimensions the policy saturates.
      p.ppo.guide_on, p.ppo.guide_coef = "all", 1
      p.ppo.ent_coef = 0
      -- The guide stays at 1 to the end. Releasing it after 60 M steps (anneal.after_steps=60000000
      -- anneal.guide_coef=0.01 anneal.lr=3e-5) raises the training score and gives the best
      -- agents (+2.4 to +2.5 per game), but the agent alone ends anywhere from -0.9 to +2.5
      -- (9 runs; docs/results.md, "Tank: releasing the guide term"), so it is not the default.
    end
    if method == "temporal" then
      p.phase_window = preset == "paper" and 50 or 10  -- phase_window= on the command line overrides it
      p.schedule = function()
        return schedules.threshold { alpha = 0.1, window = p.phase_window, threshold = 0, unit = "episodes", metric = "score" }
      end
    else
      p.schedule = function() return schedules.constant(1) end
    end
  else  -- reward phasing: Table A.2, fixed clock of 100 episodes, alpha 0.05
    p.ppo = { hidden = { 512, 512 }, topology = "shared", value_clip = true, gamma = 0.99, lam = 0.95, lr = 3e-4, clip = 0.2,
      ent_coef = 0.005, epochs = 3, minibatch = 2048 }
    local every = 100
    if preset ~= "paper" then
      p.ppo.hidden, p.ppo.minibatch = { 128, 128 }, 1024
      every = 20
    end
    p.phase_every = every  -- phase_every= on the command line overrides it
    p.schedule = function() return schedules.fixed { alpha = 0.05, every = p.phase_every, unit = "episodes" } end
    -- Table A.3: discriminator batch 20480 on the tank at paper scale.
    p.airl = { hidden = { 128, 128 }, lr = 3e-4, gamma = 0.99, demos = preset == "paper" and 50 or 16,
      batch = preset == "paper" and 20480 or 1024 }
  end
  return p
end

local function arm(domain, method, preset)
  local p = {}
  p.env = {}
  p.n = preset == "paper" and 1 or 16
  p.steps = 1024
  p.budget = preset == "paper" and 20000000 or 300000
  p.eval_every, p.eval_episodes = preset == "paper" and 50 or 15, 50
  p.checkpoint_every = 25
  -- Every arm run ends with the agent alone on 100 fresh episodes (success at the last step).
  p.final_eval = { episodes = 100, label = "episodes" }
  -- Table A.1/A.2: (256,256,256) tanh, gamma 0.98, lambda 0.95, lr 3e-4, clip 0.2, ent 0.005,
  -- 4 minibatches of 256, 3 epochs (code).
  p.ppo = { hidden = { 256, 256, 256 }, topology = "shared", value_clip = true, gamma = 0.98, lam = 0.95, lr = 3e-4, clip = 0.2,
    ent_coef = 0.005, epochs = 3, minibatch = 256 }
  if preset ~= "paper" then p.ppo.hidden = { 128, 128 } end
  if method == "temporal" then
    -- alpha 0.015 for both tasks (appendix; the slide code used 0.05); thresholds 0.2 / 0.1 on the
    -- mean per-step reward of the last 50 rollouts, first raise unconditional, beta0 = 0.1.
    local thr = domain == "pickplace" and 0.2 or 0.1
    p.phase_window = 50  -- phase_window= on the command line overrides it
    p.schedule = function()
      return schedules.threshold { alpha = 0.015, beta0 = 0.1, window = p.phase_window, threshold = thr,
        unit = "rollouts", metric = "mean_reward" }
    end
    if preset ~= "paper" then
      -- As on the tank: Algorithm 1's train(pi, K_s) as behaviour cloning of the demonstrator
      -- (51,200 of its steps), separate actor and critic, the clone's observation statistics
      -- kept and 20 critic-only updates; the budget lets beta reach 1 at the fastest rate the
      -- schedule allows (60 raises, at least 51 rollouts apart: 3.1 M steps).
      warm_start(p, 1024 * 50)
      p.ppo.topology = "separate"
      p.budget = 3500000
      p.eval_every = 50
    end
  elseif method == "reward" then
    -- Every 200 updates; alpha 0.015, then 0.001 after 75 % (appendix text; the code used 0.01);
    -- anneal lr to 7e-5, entropy to 0.001 and the discriminator lr to 7e-5 after 75 %.
    local every = preset == "paper" and 200 or 50
    local alpha = preset == "paper" and 0.015 or 0.05
    local late = preset == "paper" and 0.001 or 0.05
    p.phase_every = every  -- phase_every= on the command line overrides it
    p.schedule = function()
      return schedules.fixed { alpha = alpha, every = p.phase_every, unit = "iterations", late = { after = 0.75, alpha = late } }
    end
    p.anneal = { after = 0.75, lr = 7e-5, ent_coef = 0.001, disc_lr = 7e-5 }
    p.airl = { hidden = { 128, 128 }, lr = 3e-4, gamma = 0.98, demos = preset == "paper" and 1024 or 256 }  -- paper: 51,200 transitions
    if preset ~= "paper" then
      -- quick (docs/reward_phasing.md, "Quick preset"): 20 phases of 50 updates, so beta = 1 after
      -- 1000 updates (1.02 M steps) instead of 200; the budget covers the phasing and 0.5 M steps
      -- on R_f alone.
      p.budget = 1500000
      -- phasing.md §3.5's learner for the arm AIRL runs: separate actor and critic, 4 full-batch
      -- epochs, no value clipping, gradient-norm clip 10.
      p.ppo.topology, p.ppo.epochs, p.ppo.minibatch = "separate", 4, 1024
      p.ppo.value_clip, p.ppo.max_grad_norm = false, 10
      -- The f reward is negative where the discriminator says "not the demonstrator"; an episode
      -- that ends when the cube falls off the table then pays, and the agent learns to knock it
      -- off. The original lets a fallen cube lie until the time limit, as this does.
      p.env.end_on_fall = false
      -- Dense reward f (no -log pi: it does not pay for the sampled noise), and a discriminator
      -- held back from saturating: noise on its inputs, no update while a batch is >= 80 %
      -- right, and the late-stage learning rate from the start.
      p.airl.dense_form = "f"
      p.airl.input_noise = 1
      p.airl.skip_above = 0.8
      p.airl.lr = 7e-5
      -- Warm start (docs/reward_phasing.md, "Warm start"): behaviour cloning of the demonstrator
      -- on 51,200 of its steps (the paper's number of demonstration transitions), fitting sigma as
      -- well; PPO then keeps the clone's observation statistics and trains the critic alone for
      -- its first 20 updates. The authors' runs resumed from pre-trained policy weights (not
      -- published); from a fresh policy the agent stays at the idle policy's success.
      warm_start(p, 1024 * 50)
      -- The discriminator trains on the first 100 rollouts without its R_d reaching the learner:
      -- from random weights it ranks the clone's transitions above the demonstrator's (AUC
      -- 0.3-0.45) and its reward undid the clone (success 0.19 -> 0.06 in 60 updates).
      p.airl.warmup = 100
      if domain == "slide" then
        -- Slide (docs/results.md, "Slide: larger updates"): the push script succeeds in a fifth of
        -- its episodes and a (128, 128) clone in 6-8 %, so an update of 1024 samples holds about
        -- one success and PPO followed noise away from the clone (0.00-0.04 at 1.5 M steps). A clone
        -- of the paper's (256, 256, 256) network on 204,800 demonstrator steps, 16 x 1024 steps per
        -- update in minibatches of 4096 at lr 1e-4; the clock scaled to updates of that size
        -- (a raise every 8: beta = 1 after 160 updates, 2.6 M steps), the discriminator at 16
        -- steps per rollout (pick-and-place's ratio of discriminator samples to rollout samples)
        -- with a 20-rollout warm-up, and R_d at a tenth (at full scale it ranks the agent above
        -- the demonstrator and took seed 1 to 0.07).
        p.ppo.hidden = { 256, 256, 256 }
        p.pretrain_steps = 204800  -- the warm start above, on 4 times as many steps
        p.steps, p.ppo.minibatch, p.ppo.lr = 16384, 4096, 1e-4
        p.phase_every = 8
        p.airl.warmup, p.airl.steps_per_update, p.airl.dense_scale = 20, 16, 0.1
        p.budget = 4000000
        p.eval_every = 10
      end
    end
  else
    p.schedule = function() return schedules.constant(1) end
  end
  return p
end

-- RND (Burda et al. 2018) on PPO, without demonstrations: the plain-PPO run of the same domain
-- and preset (env, instances, rollout, budget, evaluations), with the appendix's table "RND" as
-- the learner: one shared trunk for the actor and both value heads, (512, 512) tank and
-- (256, 256, 256) arm, gamma 0.99 / 0.98, lambda 0.95, lr 3e-4, clip 0.2, ent 0.005, and target
-- and predictor of two tanh layers of 32 with 16 features. The table is silent on epochs,
-- minibatches and value clipping: the plain-PPO preset's values are kept. The RND constants are
-- the reference code's: advantages 2 A_ext + 1 A_int, intrinsic gamma 0.99, a quarter of each
-- minibatch for the predictor, observation statistics from 50 x 128 random steps per instance.
local function rnd(domain, preset)
  local p = ARM[domain] and arm(domain, "ppo", preset) or tank("ppo", preset)
  local paper = preset == "paper"
  local hidden = ARM[domain] and { 256, 256, 256 } or { 512, 512 }
  if not paper then hidden = { 128, 128 } end  -- quick: the plain-PPO preset's widths
  p.ppo = { hidden = hidden, topology = "shared", value_clip = true, gamma = ARM[domain] and 0.98 or 0.99,
    lam = 0.95, lr = 3e-4, clip = 0.2, ent_coef = 0.005, epochs = 3,
    minibatch = ARM[domain] and 256 or (paper and 2048 or 1024),
    rnd = { hidden = { 32, 32 }, features = 16, activation = "tanh", int_coef = 1, ext_coef = 2,
      int_gamma = 0.99, proportion = 0.25, init_steps = 6400 } }
  -- quick: one rollout's worth of random steps per instance instead of 50 x 128.
  if not paper then p.ppo.rnd.init_steps = p.steps // p.n end
  return p
end

-- HER with demonstrations (Nair et al. 2018) as OpenAI baselines' HER package runs it: the
-- learner's options are taskphase.her's defaults (DDPG, (256, 256, 256) ReLU, batch 1024 with 128
-- demonstration rows, 100 demonstrator episodes, relabel_k 4, the cloning loss with the Q-filter;
-- docs/learners.md "Off-policy learners"); the preset gives the collection: 2 instances x 50 steps
-- per iteration (the reference's rollout_batch_size 2 of T = 50), 40 updates each
-- (updates_per_step 0.4) and a target step after them. `paper` is the reference's recommended
-- 2.5 M steps for pick-and-place; `quick` stops at 500 k. The off-policy state holds the replay
-- buffer (up to 1 M transitions, ~260 MB), so checkpoints are rare and each replaces the last.
--
-- Tank: the goal is the enemy flag, as the paper describes. The env's flag_goal option appends the
-- red flag's home (divided by the arena size) to the observation, the achieved goal is blue's
-- position (likewise) and the goal reward is 1 within the game's pickup reach of the flag's home
-- (47.5 px), else 0 (docs/tank.md): every sampled transition's reward is that, not the capture
-- reward, as on the arm. The appendix's table "HER with Demos" for PyFlags: (512, 512), Q and pi
-- learning rates 1e-4, 50 demonstrations of 20480 steps; the rest is the reference's, except
-- gamma 0.99 (the tank's in every other table; this one is silent) with the targets clipped to
-- [0, 1/(1 - gamma)] = [0, 100], the returns the {0, 1} reward allows. The collection keeps the
-- arm's shape, one whole episode per instance per iteration, so each iteration commits two games
-- to the ring and relabelling draws its "future" goals from whole games: 2 instances x one game,
-- 0.4 updates per env step (1638 batches per iteration of 2 x 2048 steps in quick), a target
-- step after them. A tank transition is about 1.13 kB (obs and next obs of 138 floats each), and a
-- checkpoint holds both buffers, which SQLite stores as one value of at most 1 GB. So `quick`
-- (2048-step games, the usual shrinking: (128, 128), learning rates 3e-4) keeps the table's 50
-- demonstration games (102,400 transitions, 116 MB) beside a replay ring of 300,000 (340 MB), and
-- `paper` (20480-step games) keeps 20 of them (409,600 transitions, 464 MB; the table's 50 would
-- be 1.16 GB alone) beside the same ring: about 850 MB with the running games' steps. Budgets
-- and evaluations as the other tank presets: quick 3 M steps, 32 games every 327,680 steps;
-- paper 30,000 games of 20480, 32 games every 1,024,000 steps; both end with the agent alone on
-- 32 games of 20480 steps (the evaluation env keeps flag_goal, so the policy's input matches).
-- The updates dominate the time: quick trains at about 300 env-steps/s on one thread (3 M steps
-- in about 3 h).
local function her_tank(preset)
  local paper = preset == "paper"
  local T = paper and 20480 or 2048
  local p = { n = 2, steps = 2 * T }
  p.env = paper and { flag_goal = true } or { episode_steps = T, flag_goal = true }
  p.her = { hidden = paper and { 512, 512 } or { 128, 128 }, gamma = 0.99, target_low = 0, target_high = 100,
    actor_lr = paper and 1e-4 or 3e-4, critic_lr = paper and 1e-4 or 3e-4,
    demo_episodes = paper and 20 or 50, buffer_size = 300000 }
  p.budget = paper and 30000 * 20480 or 3000000
  p.eval_every, p.eval_episodes = paper and 25 or 80, 32
  p.checkpoint_every = paper and 25 or 100
  p.replace_checkpoints = true
  p.final_eval = { episodes = 32, env = { episode_steps = 20480 }, label = "20480-step games" }
  p.schedule = function() return schedules.constant(1) end
  return p
end

local function her(domain, preset)
  if domain == "tank" then return her_tank(preset) end
  if not ARM[domain] and domain ~= "reach" then
    error(("her: domain '%s' has no goal access; choose tank | pickplace | slide | reach"):format(domain), 3)
  end
  local p = { env = {}, n = 2, steps = 100, her = {} }
  -- reach's rewards are gym's -1/0 (pick-and-place and slide: the paper's 0/1), so its returns
  -- lie in [-1/(1 - gamma), 0], the reference's own clip.
  if domain == "reach" then p.her.target_low, p.her.target_high = -50, 0 end
  p.budget = preset == "paper" and 2500000 or 500000
  p.eval_every, p.eval_episodes = 100, 20
  p.checkpoint_every = 1000
  p.replace_checkpoints = true
  p.final_eval = { episodes = 100, label = "episodes" }
  p.schedule = function() return schedules.constant(1) end
  return p
end

-- SAIL (Zhu et al. 2020) on TD3, the appendix's table "SAIL": the learner's options are
-- taskphase.sail's defaults (TD3, (256, 256, 256) ReLU, gamma 0.98, buffer 1e6, batch 256 of which
-- 128 from the teacher buffer, 50 demonstrations in a teacher buffer of 50,000 transitions, 10,000
-- random steps first, one update per env step, the discriminator of the reference; docs/learners.md
-- "Off-policy learners"); the preset gives the collection. Arm: 2 instances x 512 steps, so an
-- iteration is the table's train frequency of 1024 steps, followed by its 1024 updates; `paper`
-- runs 2.5 M steps, `quick` 500 k (HER's budgets). Tank: the table's (512, 512), gamma 0.99,
-- batch 2048, a 600,000-transition teacher buffer and a train frequency of 20480 steps. Its
-- `paper` preset keeps those numbers and is refused by the learner: 50 whole games of 20480 steps
-- (1,024,000 transitions) do not fit that buffer, and a teacher buffer of whole trajectories
-- cannot be silently cut (the reference's transition ring would keep the last 29 games while
-- ranking all 50). `quick` plays 2048-step games (50 fit, 102,400 transitions), 10 instances x
-- one game per iteration (20480 steps), with quick's usual shrinking: (128, 128), batch 256 (128
-- from the teacher), discriminator batch 256, a quarter update per env step, and a replay buffer
-- of 300,000 transitions (a tank transition is about 1.1 kB: 1e6 would hold 1.1 GB). The TD
-- targets are clipped to the returns the training reward allows (taskphase.sail derives them from
-- sail.reward_low/high, the env's reward range: 0/1 on pick-and-place and slide, -1/0 on reach,
-- -1/1 on the tank). Each checkpoint holds the replay buffer and replaces the last.
local function sail(domain, preset)
  local p = { schedule = function() return schedules.constant(1) end, replace_checkpoints = true }
  if ARM[domain] or domain == "reach" then
    p.env, p.n, p.steps, p.sail = {}, 2, 1024, {}
    if domain == "reach" then p.sail.reward_low, p.sail.reward_high = -1, 0 end
    p.budget = preset == "paper" and 2500000 or 500000
    p.eval_every, p.eval_episodes = 20, 20
    p.checkpoint_every = 100
    p.final_eval = { episodes = 100, label = "episodes" }
    return p
  end
  p.n, p.steps = 10, 20480
  p.sail = { hidden = { 512, 512 }, gamma = 0.99, batch = 2048, demo_batch = 1024, demo_buffer_size = 600000,
    disc_batch = 2048, reward_low = -1, reward_high = 1 }
  p.checkpoint_every = 10
  p.final_eval = { episodes = 32, env = { episode_steps = 20480 }, label = "20480-step games" }
  if preset == "paper" then
    p.env, p.n = {}, 1  -- 20480-step games, one per iteration
    p.budget = 30000 * 20480
    p.eval_every, p.eval_episodes = 50, 32
  else
    p.env = { episode_steps = 2048 }
    p.budget = 3000000
    p.eval_every, p.eval_episodes = 10, 32
    p.sail.hidden, p.sail.batch, p.sail.demo_batch, p.sail.disc_batch = { 128, 128 }, 256, 128, 256
    p.sail.updates_per_step, p.sail.buffer_size = 0.25, 300000
  end
  return p
end

-- `paper_batched`: the paper preset with its samples per update collected from BATCH_INSTANCES
-- instances at once instead of one (tank: 16 x 1280 steps for the 20480 of one game; arm: 16 x 64
-- for 1024), so the policy is evaluated on 16 observations per call and the instances step on
-- every thread. Networks, minibatches, epochs, learning rates, the schedule and the budget are the
-- paper's. What changes: a rollout no longer holds whole episodes (a tank game spans 16 rollouts,
-- so GAE bootstraps from V at each rollout's end where n = 1 saw the game's real end), and the
-- episodes the schedule counts end 16 at a time.
M.BATCH_INSTANCES = 16
function M.batched(p, domain)
  local k = M.BATCH_INSTANCES
  if p.steps % (p.n * k) ~= 0 then
    error(("paper_batched: %d steps per update cannot be split over %d instances"):format(p.steps, p.n * k), 3)
  end
  p.n = p.n * k
  return p
end

function M.get(method, domain, preset)
  if method ~= "temporal" and method ~= "reward" and method ~= "ppo" and method ~= "rnd" and method ~= "her"
      and method ~= "sail" then
    error(("unknown method '%s'; choose temporal | reward | ppo | rnd | her | sail"):format(tostring(method)), 2)
  end
  if preset == "paper_batched" then
    if method == "her" or method == "sail" then
      error(("preset = 'paper_batched' is for the PPO methods (temporal | reward | ppo | rnd); %s's paper preset already collects from its reference's instances: use preset=paper"):format(method), 2)
    end
    return M.batched(M.get(method, domain, "paper"), domain)
  end
  if preset ~= "quick" and preset ~= "paper" then
    error(("preset = '%s' is not allowed; choose quick | paper | paper_batched"):format(tostring(preset)), 2)
  end
  if domain == "reach" and method == "her" then return her(domain, preset) end
  if domain == "reach" and method == "sail" then return sail(domain, preset) end
  if domain ~= "tank" and not ARM[domain] then
    error(("domain = '%s' is not allowed; choose tank | pickplace | slide (reach: the her and sail methods only)"):format(tostring(domain)), 2)
  end
  if method == "rnd" then return rnd(domain, preset) end
  if method == "her" then return her(domain, preset) end
  if method == "sail" then return sail(domain, preset) end
  if domain == "tank" then return tank(method, preset) end
  return arm(domain, method, preset)
end

return M
