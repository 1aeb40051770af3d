-- Final value of one metric across seeds: mean, standard deviation and count for every
-- (experiment, domain, algorithm) group of finished runs.
-- usage: taskphase sql results.db -f data/sql/queries/final_metric_by_config.sql key=return
WITH final AS (
  SELECT r.experiment, r.domain, r.algorithm, r.seed, l.value
  FROM v_latest_metrics l JOIN runs r ON r.id = l.run
  WHERE l.key = :key AND r.status = 'finished'
)
SELECT e.name AS experiment, f.domain, f.algorithm, count(*) AS seeds,
       avg(f.value) AS mean,
       sqrt(max(avg(f.value * f.value) - avg(f.value) * avg(f.value), 0)) AS std,
       min(f.value) AS min, max(f.value) AS max
FROM final f LEFT JOIN experiments e ON e.id = f.experiment
GROUP BY f.experiment, f.domain, f.algorithm
ORDER BY experiment, f.domain, f.algorithm;
