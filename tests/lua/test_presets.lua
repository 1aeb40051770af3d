-- The presets' derived forms: paper_batched is the paper preset with only its instance count changed.
local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. here .. "/../../scripts/?.lua;" .. package.path

local t = require("harness")
local presets = require("lib.presets")

-- Every difference between two preset tables, as "path: a ~= b" lines. The schedule is compared by
-- what it builds (its fields); the schedule's own methods are the library's, the same in both.
local function diff(a, b, path, out)
  if type(a) == "function" and type(b) == "function" then
    if path:match("%.schedule$") then return diff(a(), b(), path .. "()", out) end
    return out
  end
  if type(a) ~= "table" or type(b) ~= "table" then
    if a ~= b then out[#out + 1] = ("%s: %s ~= %s"):format(path, tostring(a), tostring(b)) end
    return out
  end
  local keys = {}
  for k in pairs(a) do keys[k] = true end
  for k in pairs(b) do keys[k] = true end
  for k in pairs(keys) do diff(a[k], b[k], path .. "." .. tostring(k), out) end
  return out
end

t.test("paper_batched changes the paper preset's instance count and nothing else", function()
  for _, method in ipairs { "temporal", "reward", "ppo", "rnd" } do
    for _, domain in ipairs { "tank", "pickplace", "slide" } do
      local paper = presets.get(method, domain, "paper")
      local batched = presets.get(method, domain, "paper_batched")
      local where = method .. " on " .. domain
      t.eq(batched.n, paper.n * presets.BATCH_INSTANCES, where .. ": instances")
      t.eq(batched.steps, paper.steps, where .. ": samples per update")
      t.eq(batched.steps % batched.n, 0, where .. ": steps split evenly over the instances")
      batched.n = paper.n
      local d = diff(paper, batched, where, {})
      t.eq(#d, 0, table.concat(d, "; "))
    end
  end
  t.eq(presets.get("temporal", "tank", "paper_batched").steps // 16, 1280, "tank: 16 x 1280 steps")
end)

t.test("paper_batched is refused for the off-policy methods, unknown presets name it", function()
  t.raises(function() presets.get("her", "pickplace", "paper_batched") end, "preset=paper")
  t.raises(function() presets.get("sail", "tank", "paper_batched") end, "PPO methods")
  t.raises(function() presets.get("temporal", "tank", "fast") end, "quick | paper | paper_batched")
end)

t.test("her on the tank: the flag goal, whole games per iteration, checkpoints SQLite can hold", function()
  for _, preset in ipairs { "quick", "paper" } do
    local p = presets.get("her", "tank", preset)
    local T = p.env.episode_steps or 20480
    t.eq(p.env.flag_goal, true, preset .. ": flag_goal")
    t.eq(T, preset == "paper" and 20480 or 2048, preset .. ": game length")
    t.eq(p.steps, p.n * T, preset .. ": one whole game per instance per iteration")
    t.near(p.her.target_high, 1 / (1 - p.her.gamma), 1e-9, preset .. ": targets clipped to the {0, 1} returns")
    t.eq(p.her.target_low, 0, preset .. ": target_low")
    t.eq(p.final_eval.env.episode_steps, 20480, preset .. ": final evaluation on 20480-step games")
    -- Both buffers (filled parts and the running games' steps) in one checkpoint value: 138 floats
    -- of obs and of next obs, 3 of action, reward, achieved goal (2), terminal and `left`.
    local bytes_per = 2 * 138 * 4 + 3 * 4 + 4 + 2 * 4 + 1 + 4
    local transitions = p.her.buffer_size + p.her.demo_episodes * T + 2 * p.n * T
    t.eq(transitions * bytes_per < 1e9, true, ("%s: checkpoint of %.0f MB"):format(preset, transitions * bytes_per / 1e6))
  end
  t.eq(presets.get("her", "pickplace", "quick").env.flag_goal, nil, "the arm has no flag goal")
end)

t.test("no preset anneals the tank's temporal phasing (the release is an option, measured)", function()
  for _, preset in ipairs { "quick", "paper", "paper_batched" } do
    t.eq(presets.get("temporal", "tank", preset).anneal, nil, preset)
  end
  t.eq(presets.get("temporal", "tank", "quick").ppo.guide_coef, 1, "the guide at 1 to the end")
end)

t.test("each preset is a fresh table; the schedule reads phase_window and phase_every when built", function()
  local p = presets.get("reward", "slide", "quick")
  p.ppo.hidden[1], p.env.end_on_fall, p.airl.warmup = 1, true, 0
  local again = presets.get("reward", "slide", "quick")
  t.eq(again.ppo.hidden[1], 256, "slide's quick network")
  t.eq(again.env.end_on_fall, false, "end_on_fall")
  t.eq(again.airl.warmup, 20, "slide's warm-up overrides pick-and-place's")
  t.eq(presets.get("reward", "pickplace", "quick").airl.warmup, 100, "pick-and-place's warm-up")
  again.phase_every = 3
  t.eq(again.schedule().every, 3, "fixed schedule: phase_every")
  local tp = presets.get("temporal", "pickplace", "paper")
  tp.phase_window = 7
  local s = tp.schedule()
  t.eq(s.window, 7, "threshold schedule: phase_window")
  t.eq(s.threshold, 0.2, "pick-and-place's threshold")
  t.eq(presets.get("temporal", "slide", "paper").schedule().threshold, 0.1, "slide's threshold")
  t.eq(presets.get("rnd", "tank", "quick").ppo.rnd.init_steps, 8192 // 16, "rnd quick: one rollout per instance")
  t.eq(presets.get("rnd", "tank", "paper").ppo.rnd.init_steps, 6400, "rnd paper: 50 x 128")
end)

t.test("unknown methods and domains are named with what is allowed", function()
  t.raises(function() presets.get("td3", "tank", "quick") end, "choose temporal | reward | ppo | rnd | her | sail")
  t.raises(function() presets.get("temporal", "reach", "quick") end, "reach: the her and sail methods only")
  t.raises(function() presets.get("ppo", "chess", "paper_batched") end, "domain = 'chess'")
  t.eq(presets.get("sail", "reach", "quick").sail.reward_low, -1, "reach's rewards")
end)

t.finish()
