-- Same seed and configuration, same results whatever the thread count and however the arm's
-- instances are split into Bullet worlds: PPO with the demonstrator mixed in (temporal phasing's
-- update) and PPO on an AIRL reward (reward phasing's), on every domain, trained through the
-- real shell and compared by the agent's parameter checksum, every iteration's statistics and
-- the discriminator's saved state, byte for byte; with bf16 products as with fp32.
local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path
local t = require("harness")

local ARM = { pickplace = true, slide = true, reach = true }

local function train(domain, threads, per_world, with_airl, seed, precision)
  local opts = { n = 6, seed = seed or 3, threads = threads }
  if domain == "tank" then opts.episode_steps = 64 end
  if domain == "pendulum" then opts.max_steps = 64 end  -- episodes end within an iteration
  if ARM[domain] then opts.instances_per_world = per_world end
  local env = taskphase.make(domain, opts)
  local agent = taskphase.ppo(env, { hidden = { 32, 32 }, seed = 4, minibatch = 96, epochs = 2, precision = precision })
  local airl = with_airl and taskphase.airl(env, { demos = 2, demo_transitions = 192, batch = 96, seed = 5,
    precision = precision }) or nil
  local out = {}
  for it = 1, 3 do
    local s = agent:iterate { steps = 6 * 64, beta = it == 1 and 0.5 or 1, reward = airl,
      reward_beta = airl and 0.5 or nil }
    out[#out + 1] = ("%.17g %.17g %.17g %.17g %.17g"):format(s.policy_loss, s.value_loss,
      s.entropy, s.mean_return, s.demo_share)
    if airl then out[#out + 1] = ("%.17g %.17g"):format(s.disc_loss, s.dense_reward_mean) end
  end
  out[#out + 1] = agent:checksum()
  if airl then out[#out + 1] = airl:save() end
  return table.concat(out, "\n")
end

for _, domain in ipairs { "tank", "pickplace", "slide", "reach", "pendulum" } do
  for _, with_airl in ipairs { false, true } do
    local what = domain .. (with_airl and ", PPO on an AIRL reward" or ", PPO with the demonstrator mixed in")
    t.test(what .. ": 1, 2 and 4 threads" .. (ARM[domain] and ", 1 and 4 instances per world" or ""), function()
      local want = train(domain, 1, 1, with_airl)
      -- What is compared moves with the seed, so equality below is not trivial.
      if train(domain, 1, 1, with_airl, 4) == want then error("another env seed gave the same results") end
      local worlds = ARM[domain] and { 1, 4 } or { 1 }
      for _, threads in ipairs { 1, 2, 4 } do
        for _, k in ipairs(worlds) do
          if threads ~= 1 or k ~= 1 then
            local got = train(domain, threads, k, with_airl)
            if got ~= want then
              error(("threads=%d instances_per_world=%d differs from threads=1 instances_per_world=1"):format(threads, k))
            end
          end
        end
      end
    end)
  end
end
-- bf16 products (where the CPU has them): the same bits for every thread count, not fp32's.
local ok, err = pcall(taskphase.ppo, taskphase.make("pendulum", { n = 1 }), { precision = "bf16" })
if ok then
  for _, domain in ipairs { "tank", "pickplace" } do
    for _, with_airl in ipairs { false, true } do
      t.test(domain .. (with_airl and ", AIRL" or ", PPO") .. " in bf16: 1, 2 and 4 threads", function()
        local want = train(domain, 1, 1, with_airl, nil, "bf16")
        if want == train(domain, 1, 1, with_airl) then error("bf16 gave fp32's results") end
        for _, threads in ipairs { 2, 4 } do
          if train(domain, threads, 1, with_airl, nil, "bf16") ~= want then
            error(("bf16: threads=%d differs from threads=1"):format(threads))
          end
        end
      end)
    end
  end
else
  print("skipped the bf16 cases: " .. tostring(err))
end
t.finish()
