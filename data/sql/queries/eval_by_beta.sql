-- Evaluation score at each value of beta: mean of the evaluations taken while that phase ran.
-- usage: taskphase sql results.db -f data/sql/queries/eval_by_beta.sql
SELECT p.run, r.domain, r.algorithm, r.seed, p.idx AS phase, p.beta,
       p.first_iter, p.last_iter,
       count(m.value) AS evaluations, round(avg(m.value), 4) AS eval_mean,
       round(max(m.value), 4) AS eval_best
FROM phases p
JOIN runs r ON r.id = p.run
LEFT JOIN metrics m ON m.run = p.run AND m.key = 'eval_score'
  AND m.iter BETWEEN p.first_iter AND coalesce(p.last_iter, p.first_iter)
GROUP BY p.run, p.idx
ORDER BY p.run, p.idx;
