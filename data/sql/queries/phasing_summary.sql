-- One line per run: highest beta and when beta reached 1, the paper's training score at the end,
-- the agent alone (last evaluation and the closing 20480-step games, tank: mean action and the
-- policy's samples) and the wall time.
-- usage: taskphase sql results.db -f data/sql/queries/phasing_summary.sql
SELECT r.id AS run, r.name, r.algorithm, r.seed,
       (SELECT max(value) FROM metrics WHERE run = r.id AND key = 'beta') AS max_beta,
       (SELECT min(env_steps) FROM metrics WHERE run = r.id AND key = 'beta' AND value >= 1) AS steps_to_beta_1,
       (SELECT round(value, 3) FROM metrics WHERE run = r.id AND key = 'train_score_300'
         ORDER BY iter DESC LIMIT 1) AS train_score_300,
       (SELECT round(value, 3) FROM metrics WHERE run = r.id AND key = 'eval_score'
         ORDER BY iter DESC LIMIT 1) AS last_eval,
       (SELECT round(value, 3) FROM metrics WHERE run = r.id AND key = 'final_eval_score') AS final_eval_20480,
       (SELECT round(value, 3) FROM metrics WHERE run = r.id AND key = 'final_eval_se') AS final_eval_se,
       (SELECT round(value, 3) FROM metrics WHERE run = r.id AND key = 'final_eval_sampled_score') AS final_sampled_20480,
       (SELECT round(value, 3) FROM metrics WHERE run = r.id AND key = 'final_eval_sampled_se') AS final_sampled_se,
       (SELECT max(env_steps) FROM metrics WHERE run = r.id) AS env_steps,
       (SELECT round(max(wall_s)) FROM metrics WHERE run = r.id) AS wall_s,
       r.status
FROM runs r
ORDER BY r.algorithm, r.name, r.seed;
