-- Temporal phasing (paper §3.1, V1 random step by default): the agent's share of control β rises
-- from the demonstrator's hands to 1 whenever the agent holds the performance threshold.
--
-- taskphase run scripts/temporal.lua domain=tank|pickplace|slide seed=N preset=quick|paper|paper_batched db=PATH
--   [budget=ENV_STEPS steps=ROLLOUT_STEPS n=INSTANCES threads=T resume=RUN_ID ...]
-- (all arguments: scripts/lib/experiment.lua)

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

require("lib.experiment").main("temporal", arg)
