-- The curriculum of one run: each phase's beta, its iterations and the episodes it produced.
-- usage: taskphase sql results.db -f data/sql/queries/phase_summary.sql run=1
SELECT idx, beta, first_iter, last_iter, iters, episodes,
       round(mean_return, 4) AS mean_return, round(success_rate, 4) AS success_rate
FROM v_phase_summary
WHERE run = :run
ORDER BY idx;
