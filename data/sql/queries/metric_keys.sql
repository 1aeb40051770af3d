-- Which metrics each run logged, how many iterations each covers and the last value.
-- usage: taskphase sql results.db -f data/sql/queries/metric_keys.sql
SELECT m.run, m.key, count(*) AS iters, min(m.iter) AS first_iter, max(m.iter) AS last_iter,
       (SELECT value FROM v_latest_metrics l WHERE l.run = m.run AND l.key = m.key) AS last_value
FROM metrics m
GROUP BY m.run, m.key
ORDER BY m.run, m.key;
