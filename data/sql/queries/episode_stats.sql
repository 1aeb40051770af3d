-- Episode statistics per iteration of one run, with the phase each iteration belongs to.
-- usage: taskphase sql results.db -f data/sql/queries/episode_stats.sql run=1
SELECT s.iter, p.idx AS phase, p.beta, s.episodes, round(s.mean_return, 4) AS mean_return,
       round(s.mean_length, 1) AS mean_length, round(s.success_rate, 4) AS success_rate
FROM v_episode_stats s
LEFT JOIN phases p ON p.run = s.run AND s.iter BETWEEN p.first_iter AND coalesce(p.last_iter, p.first_iter)
WHERE s.run = :run
ORDER BY s.iter;
