-- Phase schedules of Algorithm 1: when beta rises, and by how much (phasing.md §2.6, §2.7, §3.4).
--
-- A schedule sees every finished training episode and every finished iteration and answers, after
-- each iteration, whether beta advanced. Its whole state is a plain table (state()/restore()), so
-- a checkpointed run resumes the schedule exactly.

local betalib = require("lib.beta")

local M = {}

local function check_keys(opts, allowed, what)
  for k in pairs(opts) do
    if allowed[k] == nil then
      local names = {}
      for name in pairs(allowed) do names[#names + 1] = name end
      table.sort(names)
      error(("unknown option '%s' for %s; known: %s"):format(tostring(k), what, table.concat(names, ", ")), 3)
    end
  end
end

local function number_in(opts, key, default, lo, hi, what)
  local v = opts[key]
  if v == nil then return default end
  if type(v) ~= "number" or v ~= v or v < lo or v > hi then
    error(("%s option '%s' = %s is out of range; allowed [%s, %s]"):format(what, key, tostring(v), lo, hi), 3)
  end
  return v
end

-- alpha may shrink late in the continuum: {alpha = 0.015, late = {after = 0.75, alpha = 0.001}}.
local function alpha_at(self, beta)
  if self.late and beta >= self.late.after - 1e-12 then return self.late.alpha end
  return self.alpha
end

local function late_opts(opts, what)
  if opts.late == nil then return nil end
  if type(opts.late) ~= "table" then error(what .. " option 'late' must be a table {after=, alpha=}", 3) end
  check_keys(opts.late, { after = true, alpha = true }, what .. ".late")
  return {
    after = number_in(opts.late, "after", 0.75, 0, 1, what .. ".late"),
    alpha = number_in(opts.late, "alpha", 0.001, 0, 1, what .. ".late"),
  }
end

-- Dynamic threshold (temporal phasing): beta rises by alpha when the mean of the last `window`
-- observations reaches `threshold`, checked once per `window` observations.
--   unit = "episodes": one observation per finished episode, its `metric` field (tank: score).
--     The window resets at every check, pass or fail (the code's cadence). With
--     first_check_passes (the code's behaviour) the check at 0 episodes passes at once, so
--     training effectively starts at beta0 + alpha.
--   unit = "rollouts": one observation per iteration, its stats[metric] (arm: mean per-step
--     reward). A check happens after every rollout once more than `window` rollouts have passed
--     since the last increase (a minimum interval, not a grid); the first increase, after
--     window + 1 rollouts, is unconditional when first_check_passes is set.
--   mode = "fixed" compares with `threshold`; "running_mean" with max(threshold, running mean of
--     the previous window means) as the released tank code did.
function M.threshold(opts)
  opts = opts or {}
  local what = "schedules.threshold"
  check_keys(opts, { alpha = true, beta0 = true, window = true, threshold = true, unit = true,
    metric = true, first_check_passes = true, mode = true, late = true }, what)
  local self = {
    kind = "threshold",
    alpha = number_in(opts, "alpha", 0.1, 0, 1, what),
    window = math.floor(number_in(opts, "window", 50, 1, 1e9, what)),
    threshold = number_in(opts, "threshold", 0, -1e300, 1e300, what),
    unit = opts.unit or "episodes",
    metric = opts.metric or "score",
    first_check_passes = opts.first_check_passes ~= false,
    mode = opts.mode or "fixed",
    late = late_opts(opts, what),
    beta = betalib.new(opts.beta0 or 0),
    -- progress state (all plain numbers, saved in checkpoints)
    window_sum = 0, window_n = 0, episodes = 0, last_check = -1,
    prev = 0, n = 1, rollouts = 0, last_raise = -1, history = {},
  }
  if self.unit ~= "episodes" and self.unit ~= "rollouts" then
    error(what .. " option 'unit' must be episodes | rollouts", 2)
  end
  if self.mode ~= "fixed" and self.mode ~= "running_mean" then
    error(what .. " option 'mode' must be fixed | running_mean", 2)
  end
  setmetatable(self, { __index = M._threshold })
  return self
end

M._threshold = {}
local T = M._threshold

function T:value() return self.beta:value() end

function T:target()
  if self.mode == "running_mean" then return math.max(self.threshold, self.prev) end
  return self.threshold
end

-- Runs one check on the window mean `cur`; returns true when beta rose.
function T:check(cur, unconditional)
  local raised = false
  if unconditional or cur >= self:target() then
    raised = self.beta:raise(alpha_at(self, self.beta:value()))
  end
  self.prev = math.max(0, self.prev + (cur - self.prev) / self.n)
  self.n = self.n + 1
  return raised
end

-- Feeds the episodes finished during an iteration and that iteration's stats; returns true when
-- beta advanced (at most once per call, as in the code: one check per cadence point).
function T:update(episodes, stats)
  local raised = false
  if self.unit == "episodes" then
    if self.last_check < 0 and self.first_check_passes then
      -- The code checks at E = 0 before any episode: an unconditional first raise.
      raised = self:check(0, true) or raised
      self.last_check = 0
    end
    for _, ep in ipairs(episodes or {}) do
      local v = ep[self.metric]
      if type(v) ~= "number" then
        error(("episode has no numeric field '%s' for the threshold schedule"):format(self.metric), 2)
      end
      self.window_sum = self.window_sum + v
      self.window_n = self.window_n + 1
      self.episodes = self.episodes + 1
      if self.window_n == self.window then
        raised = self:check(self.window_sum / self.window, false) or raised
        self.window_sum, self.window_n = 0, 0
        self.last_check = self.episodes
      end
    end
  else
    local v = stats and stats[self.metric]
    if type(v) ~= "number" then
      error(("iteration stats have no numeric field '%s' for the threshold schedule"):format(self.metric), 2)
    end
    local h = self.history
    h[#h + 1] = v
    local k = self.rollouts
    self.rollouts = k + 1
    -- The code's rule: a check when more than `window` rollouts passed since the last raise
    -- (last_raise starts at -1, so the first check comes after window + 1 rollouts).
    if k - self.last_raise > self.window then
      local first = math.max(1, #h - self.window + 1)
      local s = 0
      for j = first, #h do s = s + h[j] end
      local m = s / (#h - first + 1)
      local unconditional = self.last_raise < 0 and self.first_check_passes
      if unconditional or m >= self:target() then
        raised = self.beta:raise(alpha_at(self, self.beta:value()))
        self.last_raise = k
        self.history = {}
      end
    end
  end
  return raised
end

function T:state()
  local h = {}
  for i, v in ipairs(self.history) do h[i] = v end
  return { beta_units = self.beta.units, window_sum = self.window_sum, window_n = self.window_n,
    episodes = self.episodes, last_check = self.last_check, prev = self.prev, n = self.n,
    rollouts = self.rollouts, last_raise = self.last_raise, history = h }
end

function T:restore(s)
  self.beta.units = s.beta_units
  for _, k in ipairs({ "window_sum", "window_n", "episodes", "last_check", "prev", "n", "rollouts", "last_raise" }) do
    self[k] = s[k]
  end
  self.history = {}
  for i, v in ipairs(s.history or {}) do self.history[i] = v end
end

-- Fixed interval (reward phasing): beta rises by alpha every `every` iterations or episodes,
-- regardless of performance.
function M.fixed(opts)
  opts = opts or {}
  local what = "schedules.fixed"
  check_keys(opts, { alpha = true, beta0 = true, every = true, unit = true, late = true }, what)
  local self = {
    kind = "fixed",
    alpha = number_in(opts, "alpha", 0.05, 0, 1, what),
    every = math.floor(number_in(opts, "every", 200, 1, 1e12, what)),
    unit = opts.unit or "iterations",
    late = late_opts(opts, what),
    beta = betalib.new(opts.beta0 or 0),
    count = 0,
  }
  if self.unit ~= "episodes" and self.unit ~= "iterations" then
    error(what .. " option 'unit' must be iterations | episodes", 2)
  end
  setmetatable(self, { __index = M._fixed })
  return self
end

M._fixed = {}
local F = M._fixed

function F:value() return self.beta:value() end

function F:update(episodes)
  local add = self.unit == "iterations" and 1 or #(episodes or {})
  local raised = false
  for _ = 1, add do
    self.count = self.count + 1
    if self.count % self.every == 0 then
      raised = self.beta:raise(alpha_at(self, self.beta:value())) or raised
    end
  end
  return raised
end

function F:state() return { beta_units = self.beta.units, count = self.count } end
function F:restore(s)
  self.beta.units = s.beta_units
  self.count = s.count
end

-- No curriculum: beta is fixed (plain PPO at beta = 1, or a pure-demonstrator stage at 0).
function M.constant(beta)
  local self = { kind = "constant", beta = betalib.new(beta or 1) }
  function self:value() return self.beta:value() end
  function self:update() return false end
  function self:state() return { beta_units = self.beta.units } end
  function self:restore(s) self.beta.units = s.beta_units end
  return self
end

return M
