-- SAIL (Zhu et al. 2020, self-adaptive imitation learning): TD3 from a teacher buffer that starts
-- as 50 demonstrator episodes and takes in the agent's better ones, on the environment reward plus
-- a discriminator's imitation reward; the paper's baseline "SAIL".
--
-- taskphase run scripts/sail.lua domain=pickplace|slide|reach|tank seed=N preset=quick|paper db=PATH
--   [budget=ENV_STEPS steps=ITERATION_STEPS n=INSTANCES threads=T resume=RUN_ID sail.KEY=VALUE ...]
-- sail.replace=false: the teacher buffer stays the demonstrator's (DAC-like); sail.imitation_coef=1
-- sail.env_coef=0: the imitation reward alone (the reference without 'return'). TD targets are
-- clipped to the returns of sail.reward_low/high (the preset's: the domain's reward range) unless
-- sail.target_low/target_high are given.
-- The tank's paper preset is refused: its 50 whole 20480-step games do not fit the appendix's
-- 600,000-transition teacher buffer (docs/learners.md).
-- (all arguments: scripts/lib/experiment.lua; the learner: docs/learners.md, "Off-policy learners")

local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

require("lib.experiment").main("sail", arg)
