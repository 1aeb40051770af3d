-- The 20 M-step comparison of docs/results.md ("Tank: temporal phasing with the guide term"):
-- copies the runs of guide.db (this round) and tank.db (the round before) into one database
-- with one algorithm label per method, for `taskphase plot`.
-- usage: sqlite3 plot.db < data/sql/plots/tank_guide_20M.sql   (plot.db: a copy of guide.db,
--        run from the directory holding tank.db)
PRAGMA foreign_keys = ON;
DELETE FROM runs WHERE status != 'finished' OR id IN (1, 2, 3, 4, 5);  -- the weight sweep
UPDATE runs SET algorithm = 'temporal + guide' WHERE id IN (6, 7, 8);
UPDATE runs SET algorithm = 'temporal + guide, no IS term' WHERE name LIKE 'gign-%';
UPDATE runs SET algorithm = 'guide, beta = 1 after the clone' WHERE name LIKE 'gfix1-%';
ATTACH 'tank.db' AS t;
INSERT INTO runs (id, experiment, name, domain, algorithm, seed, config, code_version, host, pid,
                  pid_start, status, error, started_at, ended_at)
  SELECT id + 1000, NULL, name, domain,
         CASE WHEN algorithm = 'ppo' THEN 'ppo' ELSE 'temporal, no guide (before)' END,
         seed, config, code_version, host, pid, pid_start, status, error, started_at, ended_at
  FROM t.runs WHERE id IN (1, 2, 3, 4, 6, 9);
INSERT INTO phases SELECT run + 1000, idx, beta, first_iter, last_iter FROM t.phases
  WHERE run IN (1, 2, 3, 4, 6, 9);
INSERT INTO metrics SELECT run + 1000, iter, env_steps, wall_s, key, value FROM t.metrics
  WHERE run IN (1, 2, 3, 4, 6, 9) AND env_steps <= 20004864;
