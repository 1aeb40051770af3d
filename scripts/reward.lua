-- Reward phasing (paper §3.2, V1 constant): a dense AIRL reward learned from 50 demonstrations is
-- faded out, R = (1 - β)·R_d + R_f, on a fixed clock.
--
-- taskphase run scripts/reward.lua domain=tank|pickplace|slide seed=N preset=quick|paper|paper_batched db=PATH
--   [budget=ENV_STEPS steps=ROLLOUT_STEPS n=INSTANCES threads=T resume=RUN_ID ...]
-- (all arguments: scripts/lib/experiment.lua)

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

require("lib.experiment").main("reward", arg)
