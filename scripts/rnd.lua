-- RND (random network distillation) on PPO: exploration by intrinsic reward, no demonstrations.
--
-- taskphase run scripts/rnd.lua domain=tank|pickplace|slide seed=N preset=quick|paper|paper_batched db=PATH
--   [budget=ENV_STEPS steps=ROLLOUT_STEPS n=INSTANCES threads=T resume=RUN_ID rnd.KEY=VALUE ...]
-- (all arguments: scripts/lib/experiment.lua; the learner: docs/learners.md, "RND")

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

require("lib.experiment").main("rnd", arg)
