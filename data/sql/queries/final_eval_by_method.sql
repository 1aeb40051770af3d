-- Final evaluation score (agent alone, target reward) per method and domain, with the sample
-- standard deviation over seeds, next to the demonstrator's level on the same evaluation episodes.
-- usage: taskphase sql results.db -f data/sql/queries/final_eval_by_method.sql
WITH final AS (
  SELECT r.id, r.domain, r.algorithm, r.seed,
         (SELECT value FROM metrics m WHERE m.run = r.id AND m.key = 'eval_score'
          ORDER BY m.iter DESC LIMIT 1) AS score,
         (SELECT value FROM metrics m WHERE m.run = r.id AND m.key = 'demo_level'
          ORDER BY m.iter LIMIT 1) AS demo,
         (SELECT max(env_steps) FROM metrics m WHERE m.run = r.id) AS env_steps
  FROM runs r
),
grouped AS (
  SELECT domain, algorithm, count(score) AS n, avg(score) AS mean,
         sum(score * score) AS sq, avg(demo) AS demo, max(env_steps) AS env_steps
  FROM final GROUP BY domain, algorithm
)
SELECT domain, algorithm, n AS seeds, round(mean, 4) AS eval_mean,
       round(CASE WHEN n > 1 THEN sqrt(max((sq - n * mean * mean) / (n - 1), 0)) ELSE 0 END, 4)
         AS eval_std,
       round(demo, 4) AS demonstrator, env_steps
FROM grouped
ORDER BY domain, algorithm;
