-- Plain PPO on the sparse target task: the baseline every phasing result is compared with.
--
-- taskphase run scripts/ppo.lua domain=tank|pickplace|slide seed=N preset=quick|paper|paper_batched db=PATH
--   [budget=ENV_STEPS steps=ROLLOUT_STEPS n=INSTANCES threads=T resume=RUN_ID ...]
-- (all arguments: scripts/lib/experiment.lua)

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

require("lib.experiment").main("ppo", arg)
