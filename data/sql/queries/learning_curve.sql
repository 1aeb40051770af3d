-- The learning curve of one metric of one run.
-- usage: taskphase sql results.db -f data/sql/queries/learning_curve.sql run=1 key=loss
SELECT iter, env_steps, wall_s, value
FROM v_curve
WHERE run = :run AND key = :key
ORDER BY iter;
