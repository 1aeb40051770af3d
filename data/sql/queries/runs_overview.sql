-- Every run with its status, progress and duration, newest first.
-- usage: taskphase sql results.db -f data/sql/queries/runs_overview.sql
SELECT id, experiment, name, domain, algorithm, seed, status, last_iter, env_steps, duration_s,
       substr(coalesce(error, ''), 1, 60) AS error
FROM v_runs
ORDER BY id DESC;
