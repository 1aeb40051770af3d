-- The scale of the AIRL dense reward R_d at the start of reward phasing, on every domain.
--
-- taskphase run bench/airl_scale.lua [iters=40] [n=8]
-- For each domain: reward phasing at reward_beta = 0 (R = R_f + R_d), printing R_d per step and the
-- discriminator's accuracy and loss, beside the demonstrator's return (the R_f scale). The numbers
-- in docs/reward_phasing.md come from this script with its defaults.

local args = arg or {}
local iters, n = tonumber(args.iters) or 40, tonumber(args.n) or 8

for _, dom in ipairs { "tank", "pickplace", "slide" } do
  local env_opts = { n = n, seed = 1, threads = 2 }
  if dom == "tank" then env_opts.episode_steps = 1024 end  -- shorter games than the paper's
  local env = taskphase.make(dom, env_opts)
  local agent = taskphase.ppo(env, { seed = 2 })
  local airl = taskphase.airl(env, { demos = 8, demo_transitions = 8192, batch = 1024, seed = 3,
                                     gamma = dom == "tank" and 0.99 or 0.98 })
  for it = 1, iters do
    agent:iterate { steps = n * 128, reward = airl, reward_beta = 0 }
    local s = airl:stats()
    if it == 1 or it % 10 == 0 or it == iters then
      print(("%-9s it %3d  R_d/step %.3f  acc expert %.3f policy %.3f  loss %.3f  " ..
             "logit expert %.2f policy %.2f  demo return %.3f"):format(dom, it,
        s.dense_reward_mean, s.disc_acc_expert, s.disc_acc_policy, s.disc_loss, s.logit_expert,
        s.logit_policy, s.demo_return))
    end
  end
end
