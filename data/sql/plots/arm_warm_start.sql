-- The arm runs of docs/results.md ("Arm: phasing from a warm start"): one algorithm label per
-- experiment (method and options), for `taskphase plot`.
-- usage: sqlite3 arm.db "VACUUM INTO 'plot.db'" && sqlite3 plot.db < data/sql/plots/arm_warm_start.sql
PRAGMA foreign_keys = ON;
DELETE FROM runs WHERE status != 'finished';
UPDATE runs SET algorithm = (SELECT CASE e.name
    WHEN 'pp-rp-bc-warmup100' THEN 'reward phasing (quick preset)'
    WHEN 'pp-rp-bc' THEN 'reward phasing, no discriminator warm-up'
    WHEN 'pp-ppo-bc' THEN 'PPO on R_f from the clone'
    WHEN 'pp-tp-bc' THEN 'temporal phasing (quick preset)'
    ELSE e.name END
  FROM experiments e WHERE e.id = runs.experiment);
