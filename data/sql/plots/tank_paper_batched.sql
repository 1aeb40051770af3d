-- The tank runs of docs/results.md ("Tank: the paper preset against paper_batched"): one
-- algorithm label per experiment, for `taskphase plot`.
-- usage: sqlite3 pb.db "VACUUM INTO 'plot.db'" && sqlite3 plot.db < data/sql/plots/tank_paper_batched.sql
PRAGMA foreign_keys = ON;
DELETE FROM runs WHERE status != 'finished';
UPDATE runs SET algorithm = (SELECT CASE e.name
    WHEN 'tp-paper' THEN 'temporal phasing, paper (1 x 20480 steps)'
    WHEN 'tp-paper_batched' THEN 'temporal phasing, paper_batched (16 x 1280 steps)'
    ELSE e.name END
  FROM experiments e WHERE e.id = runs.experiment);
