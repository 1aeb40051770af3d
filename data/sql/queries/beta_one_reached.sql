-- When each run reached beta = 1 (full agent control / target reward only): iteration, env steps
-- and wall time, or NULLs for runs that have not reached it.
-- usage: taskphase sql results.db -f data/sql/queries/beta_one_reached.sql
SELECT r.id AS run, r.domain, r.algorithm, r.seed,
       p.first_iter AS iter,
       (SELECT m.env_steps FROM metrics m WHERE m.run = r.id AND m.iter = p.first_iter LIMIT 1) AS env_steps,
       (SELECT m.wall_s FROM metrics m WHERE m.run = r.id AND m.iter = p.first_iter LIMIT 1) AS wall_s,
       (SELECT max(beta) FROM phases p2 WHERE p2.run = r.id) AS max_beta
FROM runs r
LEFT JOIN phases p ON p.run = r.id AND p.beta >= 1.0 - 1e-9
  AND p.idx = (SELECT min(idx) FROM phases p3 WHERE p3.run = r.id AND p3.beta >= 1.0 - 1e-9)
ORDER BY r.id;
