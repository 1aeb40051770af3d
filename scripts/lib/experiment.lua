-- One experiment run from command-line arguments: build env, learner and curriculum, log to SQLite.
--
-- Used by scripts/temporal.lua, reward.lua, ppo.lua, rnd.lua, her.lua and sail.lua. The arguments
-- (key=value after the script) are ARGS below; `config=help` lists them and `config=show` prints
-- the run's configuration as its stored config would hold it (the preset with the arguments
-- applied), then exits without running or opening a database.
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

-- What anneal.KEY=VALUE may set and its range: when it acts, and the options of agent:set and
-- airl:set (disc_lr) with the ranges their fields declare (taskphase.live_options), checked here
-- because curriculum.run applies them only when beta gets there, perhaps hours later.
local ANNEAL_KEYS = { after = { 0, 1 }, after_steps = { 0, 2 ^ 53 } }
for key, range in pairs(taskphase.live_options.ppo) do ANNEAL_KEYS[key] = range end
ANNEAL_KEYS.disc_lr = taskphase.live_options.airl.lr

-- The run's arguments, in the order they are checked and applied. Each: name, kind (how it is
-- checked: "count" a positive integer, "integer" >= min, "number" in range, "options" given as
-- NAME.KEY=VALUE, "value" checked by its reader), `only` (the methods it applies to), help text,
-- and where it goes:
--   stored  the run's stored config keeps its resolved value (and config=show prints it);
--   into    the preset table an options argument is merged into (default: its name's);
--   free    where the run is stored and how it runs and reports, none of which changes its
--           results (they do not depend on the thread count): a resume may give it anew, as
--           it may give those marked `renew` (its end and its closing evaluation);
--   ppo_only  refused by name for the off-policy methods (her, sail).
-- A default of "preset" is the preset's value of the same name. The `first` ones are read before
-- the preset, which they choose.
local ARGS = {
  { "domain", "value", default = "tank", stored = true, first = true,
    help = "tank | pickplace | slide | reach (reach: the her and sail methods only)" },
  { "preset", "value", default = "quick", stored = true, first = true, help = "quick | paper | paper_batched (scripts/lib/presets.lua)" },
  { "seed", "integer", min = 0, default = 1, stored = true, first = true, help = "N: the run's seed" },
  { "n", "count", default = "preset", stored = true, help = "INSTANCES" },
  { "steps", "count", default = "preset", stored = true, help = "ROLLOUT_STEPS per iteration, all instances together (a multiple of n)" },
  { "budget", "count", default = "preset", stored = true, renew = true,
    help = "ENV_STEPS; with resume=, moves the run's end (e.g. to extend a finished run)" },
  { "threads", "count", default = 2, free = true, help = "T: threads stepping the instances" },
  { "db", "value", default = "results.db", free = true, help = "PATH of the results database" },
  { "final_eval", "integer", min = 0, renew = true,
    help = "K: episodes of the closing evaluation of the agent alone (tank: 32 games of 20480 steps; arm: 100 episodes; 0: none)" },
  { "demo_random_prob", "number", range = { 0, 1 }, default = "preset", stored = true,
    help = "P: share of the demonstrator's steps replaced by a random action (tank: 0.2)" },
  { "ppo", "options", lists = true, stored = true, ppo_only = true,
    help = "one learner option (e.g. ppo.lr=3e-5; a list with commas: ppo.hidden=256,256,256)" },
  { "env", "options", stored = true, help = "one domain option (e.g. env.episode_steps=2048)" },
  { "pretrain_steps", "integer", min = 0, default = "preset", stored = true, ppo_only = true,
    help = "N: behaviour-clone the demonstrator on N of its steps before the first update (any PPO method; 0: no warm start)" },
  { "init", "value", stored = true,
    help = "PATH:RUN[@ITER]: a new run whose agent starts from the network of run RUN's latest checkpoint (at or "
      .. "before iteration ITER) in the results database PATH (its parameters, observation statistics and reward "
      .. "scale; fresh Adam, this run's own options), e.g. to fine-tune a trained policy with other learner settings "
      .. "(PPO methods; replaces the preset's behaviour-cloning warm start)" },
  { "demos", "value", stored = true,
    help = "PATH: demonstrations from a .npz (the layout of `taskphase demos` and imitation's) instead of the domain's "
      .. "script, for reward phasing's discriminator, the behaviour-cloning warm start (the file's first pretrain_steps "
      .. "transitions when pretrain_steps= is given, else all) and the her method's demonstration buffer; temporal "
      .. "phasing's demonstrator in the loop stays the script (docs/python.md)" },
  { "bc", "options", stored = true, ppo_only = true,
    needs = { "pretrain_steps", "this method and preset have no behaviour-cloning warm start (add pretrain_steps=N)" },
    help = "one behaviour-cloning option of the warm start (e.g. bc.loss=nll)" },
  { "rnd", "options", into = "ppo.rnd", ppo_only = true, needs = { "ppo.rnd", "only the rnd method has intrinsic rewards" },
    help = "one RND option of the rnd method (e.g. rnd.int_coef=0.5; docs/learners.md)" },
  { "her", "options", lists = true, stored = true,
    needs = { "her", "only the her method has an off-policy learner" },
    help = "one option of the her method's off-policy learner (e.g. her.batch=256, her.demo_episodes=0 "
      .. "for HER without demonstrations; docs/learners.md)" },
  { "sail", "options", lists = true, stored = true,
    needs = { "sail", "only the sail method has SAIL's learner" },
    help = "one option of the sail method's learner, TD3's or SAIL's own (e.g. sail.batch=128, "
      .. "sail.disc_lr=3e-4, sail.replace=false; docs/learners.md)" },
  { "airl", "options", lists = true, stored = true, ppo_only = true,
    needs = { "airl", "only reward phasing has a discriminator" },
    help = "one discriminator option of reward phasing (e.g. airl.lr=7e-5)" },
  { "anneal", "options", stored = true,
    help = "once beta reaches anneal.after (default 1) and the run has made anneal.after_steps env "
      .. "steps (default 0), set the learner's lr, ent_coef, clip or guide_coef (and reward phasing's disc_lr) to the "
      .. "values given, once; e.g. anneal.guide_coef=0.01 weakens the tank preset's guide term when the curriculum ends" },
  { "fixed_beta", "number", range = { 0, 1 }, only = "temporal", stored = true,
    help = "B: temporal phasing held at control share B (a learning-health run, no schedule)" },
  { "phase_every", "integer", min = 1, only = "reward", default = "preset", stored = true,
    help = "K: reward phasing raises beta every K units of its schedule (iterations on the arm, episodes on the tank) "
      .. "instead of the preset's; e.g. with larger rollouts" },
  { "phase_window", "integer", min = 1, only = "temporal", excludes = "fixed_beta", default = "preset", stored = true,
    help = "K: temporal phasing checks its threshold over (and raises beta at most once per) K units of its schedule "
      .. "(episodes on the tank, rollouts on the arm)" },
  { "mixer", "value", default = "random_step", stored = true, help = "random_step | random_block | fixed_step" },
  { "block", "value", stored = true, help = "M: the block length of mixer=random_block" },
  { "eval_every", "count", default = "preset", help = "I: iterations between evaluations" },
  { "eval_episodes", "count", default = "preset", help = "K: episodes per evaluation" },
  { "checkpoint_every", "count", default = "preset", help = "I: iterations between checkpoints" },
  { "name", "value", help = "RUN_NAME (default METHOD-DOMAIN-PRESET-sSEED)" },
  { "experiment", "value", help = "NAME: the experiment the run belongs to in the store" },
  { "resume", "value", free = true,
    help = "RUN_ID: continue a killed or interrupted run from its last checkpoint, with the arguments it was started "
      .. "with: only db=, threads=, quiet= and config= may be given besides, budget= to move its end and final_eval=" },
  { "quiet", "value", free = true, help = "true: print nothing but errors" },
  { "config", "value", free = true, help = "show: print the run's configuration and exit; help: this list" },
}
local ARG = {}
for _, a in ipairs(ARGS) do
  a.name, a.kind = a[1], a[2]
  if a.kind == "options" then a.into = a.into or a.name end
  ARG[a.name] = a
end

local function copy(t)
  local out = {}
  for k, v in pairs(t or {}) do out[k] = type(v) == "table" and copy(v) or v end
  return out
end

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

-- t.a.b for the path "a.b" (nil where a part is missing); with `make`, missing tables are created.
local function at(t, path, make)
  for part in path:gmatch("[^.]+") do
    if t[part] == nil and make then t[part] = {} end
    t = t[part]
    if t == nil then return nil end
  end
  return t
end

-- Every error of a run's arguments names the line of the script that called M.main, as
-- error(msg, 2) in M.main would, whichever step below finds it.
local function fail(ctx, fmt, ...)
  error(ctx.where .. fmt:format(...), 0)
end

local function caller_position()
  local info = debug.getinfo(3, "Sl")
  if info and info.currentline > 0 then return ("%s:%d: "):format(info.short_src, info.currentline) end
  return ""
end

-- The checks each kind implies, with the method restriction (`only`) and the argument it
-- cannot go with (`excludes`).
local function check_value(ctx, a, v)
  local ok
  if a.kind == "count" then
    if math.type(v) ~= "integer" or v < 1 then fail(ctx, "argument %s=%s must be a positive integer", a.name, tostring(v)) end
    return
  elseif a.kind == "integer" then
    ok = math.type(v) == "integer" and v >= a.min
  elseif a.kind == "number" then
    ok = type(v) == "number" and not (v < a.range[1] or v > a.range[2])
  else
    return
  end
  local what = a.kind == "integer" and ("an integer >= %d"):format(a.min) or ("a number in [%g, %g]"):format(a.range[1], a.range[2])
  local with = ""
  if a.only then
    ok = ok and ctx.method == a.only
    with = (", with %s phasing"):format(a.only)
  end
  if a.excludes then
    ok = ok and ctx.args[a.excludes] == nil
    with = with .. (" (and no %s)"):format(a.excludes)
  end
  if not ok then fail(ctx, "argument %s must be %s%s", a.name, what, with) end
end

-- The arguments a resumed run goes on with: those it was started with, kept in its checkpoints,
-- so `resume=ID` alone continues it as it was (a default such as budget= is not silently taken
-- from the preset instead). An argument given again must agree with the run's own; budget= may
-- move the run's end and final_eval= change the closing evaluation played there.
-- Returns the arguments and the checkpoint it read (iteration, blob), which the resume loads.
local function resumed_args(ctx, given)
  local method, id = ctx.method, given.resume
  if math.type(id) ~= "integer" or id < 1 then fail(ctx, "argument resume must be a run id (an integer >= 1)") end
  local path = given.db or "results.db"
  if ctx.show then  -- config=show creates no database
    local f = io.open(path, "rb")
    if not f then fail(ctx, "resume=%d: no run with id %d in %s", id, id, path) end
    f:close()
  end
  local db <close> = taskphase.store.open(path)
  local runs = db:query("SELECT algorithm FROM runs WHERE id = ?1", id)
  if #runs == 0 then fail(ctx, "resume=%d: no run with id %d in %s", id, id, path) end
  if runs[1].algorithm ~= method then
    fail(ctx, "resume=%d: run %d is a %s run, not %s (resume it with scripts/%s.lua)", id, id, runs[1].algorithm, method,
      runs[1].algorithm)
  end
  local iter, blob = db:latest_checkpoint(id)
  if not iter then fail(ctx, "run %d has no checkpoint to resume from", id) end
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
    if ARG[k] and (ARG[k].free or ARG[k].renew) then
      out[k] = v
    elseif not same(v, stored[k]) then
      differ[#differ + 1] = ("%s=%s (the run was started %s)"):format(k, show(v),
        stored[k] == nil and ("without " .. k .. "=") or ("with " .. k .. "=" .. show(stored[k])))
    end
  end
  if #differ > 0 then
    table.sort(differ)
    fail(ctx, "resume=%d: a resumed run keeps its own arguments, and these differ: %s; give only resume=, db=, threads=, quiet=, budget= and final_eval=",
      id, table.concat(differ, "; "))
  end
  return out, iter, blob
end

-- init=PATH:RUN[@ITER]: the agent part of that run's latest checkpoint (at or before ITER), and where it came from
-- ("PATH:RUN@ITER"). Read only; refused with a clear error before this run's store changes.
local function init_source(ctx, domain, spec)
  -- PATH:RUN or PATH:RUN@ITER (the run's latest checkpoint at or before iteration ITER).
  local path, id, at_iter = tostring(spec):match("^(.+):(%d+)@(%d+)$")
  if not path then path, id = tostring(spec):match("^(.+):(%d+)$") end
  if not path then
    fail(ctx, "argument init=%s must be PATH:RUN or PATH:RUN@ITER (a results database, the id of a run in it and optionally an iteration)", tostring(spec))
  end
  id, at_iter = math.tointeger(tonumber(id)), at_iter and math.tointeger(tonumber(at_iter))
  local f = io.open(path, "rb")
  if not f then fail(ctx, "init=%s: no results database at %s", spec, path) end
  f:close()
  local src <close> = taskphase.store.open(path)
  local runs = src:query("SELECT algorithm, domain FROM runs WHERE id = ?1", id)
  if #runs == 0 then fail(ctx, "init=%s: no run with id %d in %s", spec, id, path) end
  if runs[1].algorithm == "her" or runs[1].algorithm == "sail" then
    fail(ctx, "init=%s: run %d is a %s run; init= starts a PPO agent from a PPO agent's network", spec, id, runs[1].algorithm)
  end
  if runs[1].domain ~= domain then
    fail(ctx, "init=%s: run %d was trained on %s, this run is on %s", spec, id, runs[1].domain, domain)
  end
  local iter, blob = src:latest_checkpoint(id, at_iter)
  if not iter then
    fail(ctx, "init=%s: run %d has no checkpoint%s", spec, id, at_iter and (" at or before iteration %d"):format(at_iter) or "")
  end
  return checkpoint.unpack(blob).agent, ("%s:%d@%d"):format(path, id, iter)
end

-- The text config=help prints, from ARGS: one entry per argument, wrapped to 100 columns.
function M.help(method)
  local lines = { ("taskphase run scripts/%s.lua [key=value ...]"):format(method or "METHOD") }
  for _, a in ipairs(ARGS) do
    local line = ("  %-18s"):format(a.kind == "options" and (a.name .. ".KEY=VALUE") or (a.name .. "="))
    for word in a.help:gmatch("%S+") do
      if #line + 1 + #word > 100 then
        lines[#lines + 1] = line
        line = (" "):rep(20) .. word
      else
        line = line .. " " .. word
      end
    end
    lines[#lines + 1] = line
  end
  return table.concat(lines, "\n")
end

-- Step 1: the arguments as given: names checked, the data-parallel restriction, a resumed run's
-- own arguments, and the run-defining ones (as given, before any list is parsed) for its checkpoints.
local function parse(method, args, where)
  local ctx = { method = method, args = args, where = where, K = ranks.size, lead = ranks.rank == 0,
    off_policy = method == "her" or method == "sail" }
  for k in pairs(args) do
    if type(k) == "string" and not ARG[k] then
      local names = {}
      for _, a in ipairs(ARGS) do names[#names + 1] = a.name end
      table.sort(names)
      fail(ctx, "unknown argument '%s'; known: %s", k, table.concat(names, ", "))
    end
  end
  if args.config ~= nil and args.config ~= "show" and args.config ~= "help" then
    fail(ctx, "argument config must be show (print the run's configuration and exit) or help (list the arguments)")
  end
  ctx.show, ctx.help = args.config == "show", args.config == "help"
  if ctx.help then return ctx end
  if ctx.K > 1 and method ~= "temporal" and method ~= "ppo" and method ~= "reward" then
    local why = {
      rnd = "RND's predictor and intrinsic statistics are per process",
      her = "the off-policy learners have no data-parallel update",
      sail = "the off-policy learners have no data-parallel update",
    }
    fail(ctx, "data-parallel training (%d MPI ranks) supports the temporal, reward and ppo methods, not %s: %s; run it as one process (docs/scaling.md)",
      ctx.K, method, why[method] or "it has no data-parallel update")
  end
  -- The store is rank 0's alone: it reads the run's own arguments and hands them on.
  if args.resume ~= nil then
    if ctx.lead then args, ctx.resume_iter, ctx.resume_blob = resumed_args(ctx, args) end
    args = ranks.share_table(args)
  end
  ctx.args = args
  ctx.own_args = {}
  for k, v in pairs(args) do
    if not (ARG[k] and ARG[k].free) then ctx.own_args[k] = type(v) == "table" and copy(v) or v end
  end
  return ctx
end

-- A list is written with commas: ppo.hidden=256,256,256.
local function parse_lists(ctx, args)
  for _, a in ipairs(ARGS) do
    local t = a.lists and args[a.name]
    for _, key in ipairs({ "hidden", "disc_hidden" }) do
      if type(t) == "table" and type(t[key]) == "string" then
        local list = {}
        for part in t[key]:gmatch("[^,]+") do
          local v = math.tointeger(tonumber(part))
          if not v or v < 1 then fail(ctx, "argument %s.%s=%s must be positive integers separated by commas", a.name, key, t[key]) end
          list[#list + 1] = v
        end
        t[key] = list
      end
    end
  end
end

-- What an argument does beyond replacing the preset's value of its name (c[name] = v), applied
-- in ARGS order after its checks; c is the preset, becoming the run's resolved configuration.
local APPLY = {}

function APPLY.final_eval(_, c, k)
  if k == 0 then c.final_eval = nil elseif c.final_eval then c.final_eval.episodes = k end
end

function APPLY.pretrain_steps(_, c, k)
  if k == 0 then c.pretrain_steps = nil else
    c.pretrain_steps = k
    c.bc = c.bc or { loss = "nll_clipped" }
  end
end

function APPLY.init(ctx, c)
  if ctx.off_policy then fail(ctx, "argument init= starts a PPO agent; the %s method has none", ctx.method) end
  if ctx.args.pretrain_steps ~= nil or ctx.args.bc ~= nil then
    fail(ctx, "arguments init= and pretrain_steps= (or bc.KEY=) both give the agent its start; give one")
  end
  c.pretrain_steps, c.bc = nil, nil  -- the network comes from the run named, not from cloning
  c.init = nil  -- what the store keeps is the checkpoint read_init finds
end

function APPLY.demos(ctx, c, path)
  if ctx.method == "sail" then fail(ctx, "demos=: SAIL's teacher plays the domain's script; it reads no file") end
  if path:sub(1, 1) ~= "/" and os.getenv("PWD") then path = os.getenv("PWD") .. "/" .. path end
  -- Read and checked before the run exists: a file that cannot serve leaves the store as it was.
  local ok, info = pcall(taskphase.demonstrations, path)
  if not ok then fail(ctx, "demos=: %s", tostring(info)) end
  if info.domain ~= "" and info.domain ~= c.domain then
    fail(ctx, "demos=%s holds demonstrations of %s, the run's domain is %s", path, info.domain, c.domain)
  end
  c.demos = path
end

function APPLY.ppo(_, c, t)
  for k, v in pairs(t) do
    -- ppo.rnd.KEY=VALUE changes one RND option, like rnd.KEY=VALUE; it does not replace the table.
    if k == "rnd" and type(v) == "table" and type(c.ppo.rnd) == "table" then
      for rk, rv in pairs(v) do c.ppo.rnd[rk] = rv end
    else
      c.ppo[k] = v
    end
  end
end

function APPLY.anneal(ctx, c, t)
  if ctx.off_policy then fail(ctx, "anneal.KEY=VALUE sets PPO's options; the %s method has none", ctx.method) end
  c.anneal = copy(c.anneal)
  for k, v in pairs(t) do
    if not ANNEAL_KEYS[k] then
      local names = {}
      for name in pairs(ANNEAL_KEYS) do names[#names + 1] = name end
      table.sort(names)
      fail(ctx, "anneal.%s: unknown; anneal takes %s", tostring(k), table.concat(names, ", "))
    end
    local lo, hi = ANNEAL_KEYS[k][1], ANNEAL_KEYS[k][2]
    if type(v) ~= "number" or not (v >= lo and v <= hi) then
      fail(ctx, "argument anneal.%s must be a number in [%g, %g]", k, lo, hi)
    end
    c.anneal[k] = v
  end
  if c.anneal.after == nil then c.anneal.after = 1 end
  if c.anneal.disc_lr and ctx.method ~= "reward" then fail(ctx, "anneal.disc_lr: only reward phasing has a discriminator") end
end

function APPLY.fixed_beta(_, c, b)
  c.fixed_beta = b
  c.schedule = function() return schedules.constant(b) end
end

-- An options argument: what it needs of the preset, its form, then merged into its table.
local function apply_options(ctx, c, a, t)
  if a.needs and not at(c, a.needs[1]) then fail(ctx, "%s.KEY=VALUE: %s", a.name, a.needs[2]) end
  if type(t) ~= "table" then fail(ctx, "argument %s must be given as %s.KEY=VALUE", a.name, a.name) end
  if APPLY[a.name] then return APPLY[a.name](ctx, c, t) end
  local into = at(c, a.into, true)
  for k, v in pairs(t) do into[k] = v end
end

-- Checks between arguments, made once the first of them is resolved (given or not).
local AFTER = {}

function AFTER.demos(ctx, c)
  if c.demos and ctx.method ~= "reward" and ctx.method ~= "her" and not c.pretrain_steps then
    fail(ctx, "demos=: nothing in this %s run reads demonstrations; add pretrain_steps=N to clone the file's first N "
      .. "transitions (temporal phasing's demonstrator in the loop always plays the domain's script)", ctx.method)
  end
end

function AFTER.steps(ctx, c)
  if c.steps % c.n ~= 0 then
    fail(ctx, "steps=%d must be a multiple of n=%d (each instance runs steps/n per rollout)", c.steps, c.n)
  end
end

function AFTER.budget(ctx, c)
  if ctx.K > 1 and c.n % ctx.K ~= 0 then
    fail(ctx, "n=%d instances cannot be shared by %d ranks: give n= a multiple of %d", c.n, ctx.K, ctx.K)
  end
end

-- Step 2: the preset of (method, domain, preset) with every argument checked and applied: the
-- run's resolved configuration (the preset's keys, and each argument's resolved value by name).
local function resolve(ctx)
  local args, method = ctx.args, ctx.method
  if args.seed ~= nil then check_value(ctx, ARG.seed, args.seed) end
  local c = presets.get(method, args.domain or ARG.domain.default, args.preset or ARG.preset.default)
  for _, a in ipairs(ARGS) do
    if a.first then c[a.name] = args[a.name] == nil and a.default or args[a.name] end
  end
  for _, a in ipairs(ARGS) do
    if ctx.off_policy and a.ppo_only and args[a.name] then
      fail(ctx, "ppo.KEY, rnd.KEY, airl.KEY, pretrain_steps and bc.KEY are PPO's; the %s method takes %s.KEY=VALUE", method, method)
    end
  end
  local lists_read = false
  for _, a in ipairs(ARGS) do
    local v = args[a.name]
    if a.kind == "options" and not lists_read then
      parse_lists(ctx, args)  -- before any options table is applied
      lists_read = true
    end
    if a.first then  -- read above
    elseif v == nil then
      if a.default ~= "preset" and c[a.name] == nil then c[a.name] = a.default end
    else
      check_value(ctx, a, v)
      if a.kind == "options" then apply_options(ctx, c, a, v)
      elseif APPLY[a.name] then APPLY[a.name](ctx, c, v)
      else c[a.name] = v end
    end
    if AFTER[a.name] then AFTER[a.name](ctx, c) end
  end
  if ctx.K > 1 then
    local mb = c.ppo.minibatch
    if math.type(mb) ~= "integer" or mb % ctx.K ~= 0 then
      fail(ctx, "ppo.minibatch=%s must be a multiple of the %d ranks (each takes minibatch/%d rows of it)", tostring(mb), ctx.K, ctx.K)
    end
  end
  return c
end

-- Step 3: what the store keeps of the run (runs.config), from the resolved configuration.
local function stored_config(ctx, c)
  local config = { method = ctx.method, ranks = ctx.K > 1 and ctx.K or nil }
  for _, a in ipairs(ARGS) do
    if a.stored then
      -- An options table the preset lacks is stored empty, which the store keeps as nothing.
      local v = c[a.name]
      config[a.name] = (a.kind == "options" or type(v) == "table") and copy(v) or v
    end
  end
  return config
end

-- config=show: the store's own JSON of the config (flattened keys, sorted), one key per line;
-- made in an in-memory database, so no file is written.
local function print_config(config)
  local db <close> = taskphase.store.open(":memory:")
  local run = db:new_run { name = "config=show", domain = config.domain, algorithm = config.method, seed = config.seed,
    config = config }
  local json = db:query("SELECT config FROM runs WHERE id = ?1", run.id)[1].config
  run:finish()
  -- Split at the commas between keys: outside strings and lists.
  local parts, depth, in_string, escaped, start, colon = {}, 0, false, false, 2, nil
  for i = 2, #json do
    local ch = json:sub(i, i)
    if in_string then
      if escaped then escaped = false elseif ch == "\\" then escaped = true elseif ch == '"' then in_string = false end
    elseif ch == '"' then in_string = true
    elseif ch == "[" then depth = depth + 1
    elseif ch == "]" then depth = depth - 1
    elseif ch == ":" and depth == 0 then colon = colon or i
    elseif (ch == "," and depth == 0) or i == #json then
      if colon then parts[#parts + 1] = "  " .. json:sub(start, colon) .. " " .. json:sub(colon + 1, i - 1) end
      start, colon = i + 1, nil
    end
  end
  print("{\n" .. table.concat(parts, ",\n") .. "\n}")
end

-- Step 4: the environment (this rank's share of the instances) and PPO's options for it.
local function make_env(ctx, c)
  local env_opts = copy(c.env)
  -- Each rank its share of the instances and its own episodes (rank 0: the run's seed itself).
  env_opts.n, env_opts.seed, env_opts.threads = c.n // ctx.K, taskphase.mpi.seed(c.seed), c.threads
  local env = taskphase.make(c.domain, env_opts)
  local ppo_opts = copy(c.ppo)
  ppo_opts.seed = c.seed  -- the same on every rank: one network
  if ctx.K > 1 then ppo_opts.minibatch = ppo_opts.minibatch // ctx.K end
  return env, ppo_opts
end

-- Step 5: init=: read (by rank 0) and tried on a probe agent before the run is created, so a
-- source that is missing or does not fit changes nothing. A resumed run goes on from its own
-- state. Sets c.init, what the stored config keeps: the checkpoint read.
local function read_init(ctx, c)
  if ctx.args.init == nil or ctx.args.resume then return nil end
  local blob
  if ctx.lead then blob, c.init = init_source(ctx, c.domain, ctx.args.init) end
  return blob
end

local function load_init(ctx, c, env, ppo_opts)
  if ctx.args.init == nil or ctx.args.resume then return nil end
  local blob = ranks.share_string(read_init(ctx, c))
  local probe = taskphase.ppo(env, ppo_opts)
  local ok, err = pcall(probe.init_from, probe, blob)
  if not ok then fail(ctx, "init=%s: %s", ctx.args.init, tostring(err)) end
  return blob
end

-- Step 6a: a resumed run: its rows after the checkpoint removed, every rank's agent, env and
-- discriminator restored. Returns the run (rank 0), the checkpoint's state, agent and discriminator.
local function resume_run(ctx, db, env, world)
  -- Read (by resumed_args) before the run is taken over, so a refusal below leaves it as it was.
  local iter, K = ctx.resume_iter, ctx.K
  local state = checkpoint.unpack(ranks.share_string(ctx.resume_blob))
  local stored_ranks = state.ranks and #state.ranks + 1 or 1
  if stored_ranks ~= K then
    fail(ctx, "resume=%d: the run was trained on %d rank%s and this is %d: resume it with mpirun -np %d%s",
      ctx.args.resume, stored_ranks, stored_ranks == 1 and "" or "s", K, stored_ranks,
      stored_ranks == 1 and " (or without mpirun)" or "")
  end
  local run
  if ctx.lead then
    run = db:resume(ctx.args.resume)
    -- Iterations logged after the checkpoint are replayed from it (bit-identically: every
    -- random stream is in the checkpoint), so their rows are removed first and written again.
    run:rewind(iter)
  end
  local mine = ctx.lead and state or state.ranks[ranks.rank]
  local agent, airl
  if ctx.off_policy then
    agent = taskphase.load_off_policy(mine.agent, env)
  else
    agent = taskphase.load(mine.agent, env, world)
  end
  env:load_state(mine.env)
  if ctx.method == "reward" then
    -- Each rank its own discriminator state (the same parameters, its own sampling streams).
    airl = taskphase.load_airl(mine.airl, env, world)
  end
  if ctx.lead then print(("resuming run %d from iteration %d"):format(run.id, iter)) end
  return run, state, agent, airl
end

-- Step 6b: a new run's agent (and discriminator), with the seed of the run.
local function new_agent(ctx, c, env, ppo_opts, world, init_blob)
  local agent, airl
  if ctx.method == "her" or ctx.method == "sail" then
    local opts = copy(c[ctx.method])
    opts.seed = c.seed
    opts.demo_file = c.demos
    agent = taskphase[ctx.method](env, opts)
  else
    agent = taskphase.ppo(env, ppo_opts, world)
    if init_blob then
      agent:init_from(init_blob)
      if ctx.lead and not c.quiet then print(("the agent starts from the network of %s"):format(c.init)) end
    end
  end
  if ctx.method == "reward" then
    local airl_opts = copy(c.airl)
    airl_opts.seed = c.seed
    if c.demos then  -- the file gives the demonstrations the preset's count would collect
      airl_opts.demo_file, airl_opts.demos = c.demos, nil
    end
    airl = taskphase.airl(env, airl_opts, world)  -- the same seed on every rank: one network
  end
  return agent, airl
end

-- Step 7: a new run's start: the warm start, if any, and the demonstrator's level.
local function warm_start(ctx, c, env, agent, run)
  if c.pretrain_steps and ctx.lead then
    -- Training on the initial task K_s (beta = 0): behaviour cloning of the demonstrator
    -- (on rank 0 alone; agent:share_learner below gives the clone to the other ranks).
    local bc_opts = copy(c.bc)
    bc_opts.steps = c.pretrain_steps
    if c.demos then
      bc_opts.demo_file = c.demos
      if ctx.args.pretrain_steps == nil then bc_opts.steps = 0 end  -- the whole file
    end
    local bc = agent:bc(bc_opts)
    -- The cloned agent alone on the evaluation episodes: where the curriculum starts from.
    local bc_eval = curriculum.evaluate(env, agent, c.eval_episodes, 1000003)
    run:log(0, { bc_val_agreement = bc.val_agreement, bc_val_loss = bc.val_loss,
      bc_eval_score = bc_eval.eval_score }, { env_steps = 0 })
    if not c.quiet then
      print(("behaviour cloning on %d demonstrator steps%s: agreement %.3f, agent alone %.3f"):format(
        bc.train_rows + bc.val_rows, c.demos and (" of " .. c.demos) or "", bc.val_agreement, bc_eval.eval_score))
    end
  end
  if c.pretrain_steps then agent:share_learner() end
  if ctx.lead then
    -- The demonstrator's level, measured on the same evaluation episodes as the agent.
    local demo = curriculum.evaluate(env, "demonstrator", c.eval_episodes, 1000003)
    run:log(0, { demo_level = demo.eval_score }, { env_steps = 0 })
  end
end

-- Step 8: the curriculum's loop to the budget. Returns its final metrics and loop state.
local function train(ctx, c, env, agent, airl, run, resume_state)
  local method, K = ctx.method, ctx.K
  local schedule = c.schedule()
  local final, loop = curriculum.run {
    method = method, env = env, agent = agent, airl = airl, schedule = schedule, run = run,
    steps = c.steps // K, budget = c.budget, mixer = c.mixer, block = c.block,
    demo_random_prob = c.demo_random_prob, anneal = c.anneal, eval_every = c.eval_every,
    eval_episodes = c.eval_episodes, eval_seed = 1000003,
    checkpoint_every = c.checkpoint_every, resume = resume_state,
    args = ctx.own_args, replace_checkpoints = c.replace_checkpoints,
    label = ("%s %s s%d"):format(method, c.domain, c.seed),
  }
  if K > 1 and not c.quiet then
    -- One line per rank: what each holds at the end (the ranks were checked to agree); beta is
    -- the schedule's after its last decision (the store's last phase).
    print(("rank %d of %d: %d iterations, %d env steps, beta %.6f, policy checksum %.17g%s"):format(
      ranks.rank, K, loop.iter, loop.env_steps, schedule:value(), agent:checksum(),
      airl and (", discriminator checksum %.17g"):format(airl:checksum()) or ""))
  end
  return final, loop
end

-- Step 9 (rank 0): the headline measurement at the end of the run: the agent alone on fresh
-- episodes of the paper's length (tank: 20480-step games, whatever length the training games had).
local function final_evaluation(ctx, c, env, agent, db, run, final, loop)
  local fe = c.final_eval
  -- Both the mean action and the policy's own samples (what training plays), same episodes.
  local ev = curriculum.evaluate(env, agent, fe.episodes, 2000003, fe.env)
  local es = curriculum.evaluate(env, agent, fe.episodes, 2000003, fe.env, false)
  final.final_eval_score, final.final_eval_se = ev.eval_score, ev.eval_score_se
  final.final_eval_sampled_score, final.final_eval_sampled_se = es.eval_score, es.eval_score_se
  run:log(loop.iter, { final_eval_score = ev.eval_score, final_eval_se = ev.eval_score_se,
    final_eval_return = ev.eval_return,
    final_eval_sampled_score = es.eval_score, final_eval_sampled_se = es.eval_score_se },
    { env_steps = loop.env_steps })
  if not c.quiet then
    print(("final evaluation, %d episodes (%s): mean action %.3f ± %.3f, sampled %.3f ± %.3f (standard errors)"):format(
      fe.episodes, fe.label, ev.eval_score, ev.eval_score_se, es.eval_score, es.eval_score_se))
  end
  -- The agent the run's own evaluations rated best, on the same closing episodes (which it was
  -- not chosen on): on the tank the agent's score swings by points per game between
  -- evaluations once the guide term is released, so the last agent need not be the best one
  -- training found. Where only the last checkpoint is kept, the best is the last agent.
  local best = selection.best(db, run.id)
  if not best then return end
  local bv, bs = ev, es
  if best.iter ~= loop.iter then
    local _, blob = db:latest_checkpoint(run.id, best.iter)
    local chosen = selection.load_agent(blob, env, ctx.method)
    bv = curriculum.evaluate(env, chosen, fe.episodes, 2000003, fe.env)
    bs = curriculum.evaluate(env, chosen, fe.episodes, 2000003, fe.env, false)
  end
  final.final_best_eval_score, final.final_best_eval_sampled_score = bv.eval_score, bs.eval_score
  run:log(loop.iter, { final_best_eval_score = bv.eval_score, final_best_eval_se = bv.eval_score_se,
    final_best_eval_sampled_score = bs.eval_score, final_best_eval_sampled_se = bs.eval_score_se,
    best_iter = best.iter, best_eval_score = best.score, best_candidates = best.candidates },
    { env_steps = loop.env_steps })
  if not c.quiet then
    print(("  the agent of iteration %d (%s): mean action %.3f ± %.3f, sampled %.3f ± %.3f"):format(best.iter,
      best.iter == loop.iter and "the last, also the best evaluated" or ("best of %d evaluations, %.3f there"):format(
        best.candidates, best.score), bv.eval_score, bv.eval_score_se, bs.eval_score, bs.eval_score_se))
  end
end

-- Runs `method` with the script arguments `args`; returns the run id and the final metrics
-- (nothing with config=show or config=help).
function M.main(method, args)
  local ctx = parse(method, args or {}, caller_position())
  if ctx.help then
    if ctx.lead then print(M.help(method)) end
    return nil
  end
  local c = resolve(ctx)
  if ctx.show then
    read_init(ctx, c)
    if ctx.lead then print_config(stored_config(ctx, c)) end
    return nil
  end
  local env, ppo_opts = make_env(ctx, c)
  local init_blob = load_init(ctx, c, env, ppo_opts)
  local config = stored_config(ctx, c)

  -- PPO's agents are given the MPI world (one rank outside mpirun: no collective is made).
  local world = not ctx.off_policy and taskphase.mpi.world or nil
  local db = ctx.lead and taskphase.store.open(c.db) or nil
  local run, resume_state, agent, airl
  if ctx.args.resume then
    run, resume_state, agent, airl = resume_run(ctx, db, env, world)
  else
    -- The agent first: options or demonstrations it refuses leave the store without a run.
    agent, airl = new_agent(ctx, c, env, ppo_opts, world, init_blob)
    if ctx.lead then
      run = db:new_run {
        name = c.name or ("%s-%s-%s-s%d"):format(method, c.domain, c.preset, c.seed),
        domain = c.domain, algorithm = method, seed = c.seed, experiment = c.experiment, config = config,
      }
    end
    warm_start(ctx, c, env, agent, run)
  end

  local final, loop = train(ctx, c, env, agent, airl, run, resume_state)
  if not ctx.lead then return nil, final end
  if c.final_eval then final_evaluation(ctx, c, env, agent, db, run, final, loop) end
  run:finish()
  if not c.quiet then
    print(("run %d finished: %d iterations, %d env steps, final eval_score %s, beta %s"):format(
      run.id, loop.iter, loop.env_steps, tostring(final.eval_score), tostring(final.beta)))
    print(("training throughput %.0f env-steps/s (rollout, AIRL and learner; %.0f s of %s)"):format(
      final.train_steps_per_s or 0, loop.wall_s, "training"))
    print(("results: %s (run id %d)"):format(c.db, run.id))
  end
  return run.id, final
end

return M
