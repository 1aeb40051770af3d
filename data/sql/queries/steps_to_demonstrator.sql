-- Environment steps each run needed until its evaluation score first reached the demonstrator's
-- level (metric demo_level, measured at the start of the run on the same evaluation episodes).
-- usage: taskphase sql results.db -f data/sql/queries/steps_to_demonstrator.sql
WITH demo AS (
  SELECT run, value AS level FROM metrics WHERE key = 'demo_level' AND iter = 0
)
SELECT r.id AS run, r.domain, r.algorithm, r.seed, round(d.level, 4) AS demonstrator,
       (SELECT min(m.env_steps) FROM metrics m
        WHERE m.run = r.id AND m.key = 'eval_score' AND m.value >= d.level) AS env_steps,
       (SELECT min(m.iter) FROM metrics m
        WHERE m.run = r.id AND m.key = 'eval_score' AND m.value >= d.level) AS iter
FROM runs r JOIN demo d ON d.run = r.id
ORDER BY r.domain, r.algorithm, r.seed;
