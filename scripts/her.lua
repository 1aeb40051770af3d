-- HER with demonstrations (Nair et al. 2018): DDPG with hindsight relabelling, a demonstration
-- buffer, the behaviour-cloning loss and the Q-filter; the paper's baseline "HER with Demos".
--
-- taskphase run scripts/her.lua domain=tank|pickplace|slide|reach seed=N preset=quick|paper db=PATH
--   [budget=ENV_STEPS steps=ITERATION_STEPS n=INSTANCES threads=T resume=RUN_ID her.KEY=VALUE ...]
-- her.demo_episodes=0 her.demo_batch=0 her.bc_coef=0: HER without demonstrations.
-- On the tank the goal is the enemy flag (the env's flag_goal option; scripts/lib/presets.lua).
-- (all arguments: scripts/lib/experiment.lua; the learner: docs/learners.md, "Off-policy learners")

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

require("lib.experiment").main("her", arg)
