-- The slide runs of docs/results.md ("Slide: larger updates"): one algorithm label per
-- experiment, for `taskphase plot`.
-- usage: sqlite3 slide.db "VACUUM INTO 'plot.db'" && sqlite3 plot.db < data/sql/plots/slide_large_updates.sql
PRAGMA foreign_keys = ON;
DELETE FROM runs WHERE status != 'finished';
UPDATE runs SET algorithm = (SELECT CASE e.name
    WHEN 'sl-rp-bc-16k-ds01' THEN 'reward phasing (quick preset)'
    WHEN 'sl-rp-bc-16k' THEN 'reward phasing, R_d at full scale'
    WHEN 'sl-ppo-bc-16k' THEN 'PPO on R_f from the clone'
    WHEN 'sl-tp-bc-16k' THEN 'temporal phasing, 16 x 1024 steps per update'
    ELSE e.name END
  FROM experiments e WHERE e.id = runs.experiment);
