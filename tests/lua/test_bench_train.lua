-- scripts/bench_train.lua through the real shell: every stage is timed and the stages add up.
local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

local t = require("harness")

local function bench(args)
  arg = args
  return dofile(here .. "/../../scripts/bench_train.lua")
end

t.test("temporal phasing on the tank: stages add up to the loop's wall time", function()
  local r = bench { method = "temporal", domain = "tank", iterations = 4, skip = 1 }
  t.eq(r.env_steps, 3 * 8192, "env steps of the timed iterations")
  local sum = 0
  for name, s in pairs(r.stages) do
    if name ~= "other" and name ~= "collect_rest" then assert(s >= 0, name .. " is negative") end
    sum = sum + s
  end
  t.near(sum, r.wall, 1e-9 * r.wall, "sum of the stages")
  assert(r.stages.env > 0 and r.stages.policy > 0 and r.stages.update > 0, "a stage was not timed")
  assert(r.stages.demonstrator > 0, "temporal phasing asks the demonstrator on every step")
  t.eq(r.stages.reward, 0.0, "no reward hook in temporal phasing")
  assert(r.gflops > 0 and r.steps_per_s > 0)
  -- The limit: env stepping alone plus the products at the BLAS's own rate. Timings on a shared
  -- machine move, so only what holds under any load is asserted.
  local l = r.limit
  assert(l.env_steps_per_s > 0 and l.update_gflops > 0 and l.rollout_gflops > 0, "a limit was not measured")
  assert(l.steps_per_s > 0 and l.steps_per_s < l.env_steps_per_s, "the limit is below stepping alone")
  t.near(l.share, r.steps_per_s / l.steps_per_s, 1e-12, "share of the limit")
end)

t.test("taskphase.bench: the two rates, and bad input by name", function()
  local s = taskphase.bench.stepping("tank", { n = 8, seconds = 0.05 })
  assert(s.env_steps_per_s > 0 and s.steps > 0 and s.steps % 8 == 0, "stepping measured nothing")
  t.eq(s.policy_share, 0.0, "random actions are drawn before the timing")
  local d = taskphase.bench.stepping("tank", { n = 8, seconds = 0.05, policy = "demonstrator" })
  assert(d.policy_share > 0, "the demonstrator acts inside the timing")
  assert(taskphase.bench.blas { nets = { { 8, 16, 2 } }, batch = 64, reps = 2 } > 0)
  t.raises(function() taskphase.bench.stepping("tank", { n = 8, policy = "greedy" }) end, "policy")
  t.raises(function() taskphase.bench.stepping("tank", { n = 8, speed = 2 }) end, "speed")
  t.raises(function() taskphase.bench.stepping("nowhere", { n = 8 }) end, "nowhere")
  t.raises(function() taskphase.bench.blas { nets = { { 8, 16 } }, batch = 0 } end, "batch")
  t.raises(function() taskphase.bench.blas { nets = { { 8 } } } end, "2 widths")
  t.raises(function() taskphase.bench.blas { nets = { { 8, 4 } }, threds = 2 } end, "threds")
  t.raises(function() taskphase.bench.blas { nets = { { 8, 1.5 } } } end, "integer")
end)

t.test("reward phasing times the discriminator as the reward hook", function()
  local r = bench { method = "reward", domain = "pickplace", iterations = 3, skip = 1, n = 4, steps = 256 }
  assert(r.stages.reward > 0, "AIRL's time was not counted")
  -- The discriminator's products are in the limit at the BLAS's rate, so the limit is below the
  -- one without them.
  assert(r.disc_gflops > 0 and r.limit.disc_gflops > 0, "the discriminator's products were not counted")
  assert(r.limit.steps_per_s < r.limit.without_airl, "the discriminator is missing from the limit")
  t.eq(r.stages.demonstrator, 0.0, "reward phasing does not ask the demonstrator while collecting")
end)

t.test("bad arguments are refused by name", function()
  t.raises(function() bench { iterations = 0 } end, "iterations")
  t.raises(function() bench { iterations = 3, skip = 3 } end, "skip")
end)

t.finish()
