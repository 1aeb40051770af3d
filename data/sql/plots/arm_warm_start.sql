-- The arm runs of docs/results.md ("Arm: reward phasing from a warm start"): one algorithm label
-- per experiment (method and options), for `taskphase plot`.
-- usage: cp arm.db plot.db && sqlite3 plot.db < data/sql/plots/arm_warm_start.sql
PRAGMA foreign_keys = ON;
DELETE FROM runs WHERE status != 'finished';
UPDATE runs SET algorithm = (SELECT e.name FROM experiments e WHERE e.id = runs.experiment);
