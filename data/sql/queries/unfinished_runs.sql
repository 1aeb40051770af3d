-- Runs that did not finish, with how far they got and whether a checkpoint lets them resume.
-- usage: taskphase sql results.db -f data/sql/queries/unfinished_runs.sql
SELECT r.id, r.name, r.status, r.host, r.pid, r.last_iter,
       (SELECT max(iter) FROM checkpoints c WHERE c.run = r.id) AS checkpoint_iter, r.error
FROM (SELECT v.*, runs.host, runs.pid FROM v_runs v JOIN runs ON runs.id = v.id) r
WHERE r.status <> 'finished'
ORDER BY r.id;
