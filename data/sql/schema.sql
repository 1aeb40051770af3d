-- Schema of a taskphase results database (embedded into the binary; applied on every open).
-- Every statement is idempotent so opening an existing database is harmless. Times are UTC
-- ISO-8601 text; JSON columns hold objects produced by the shell (see docs/architecture.md).

CREATE TABLE IF NOT EXISTS experiments (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE,
  created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

CREATE TABLE IF NOT EXISTS runs (
  id            INTEGER PRIMARY KEY,
  experiment    INTEGER REFERENCES experiments(id),
  name          TEXT NOT NULL,
  domain        TEXT NOT NULL DEFAULT '',
  algorithm     TEXT NOT NULL DEFAULT '',
  seed          INTEGER NOT NULL DEFAULT 0,
  config        TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(config)),
  code_version  TEXT NOT NULL,
  host          TEXT NOT NULL,
  pid           INTEGER NOT NULL,
  -- Start time of the writing process (clock ticks since boot, /proc/PID/stat field 22): tells a
  -- live writer from an unrelated process that reused its pid.
  pid_start     INTEGER NOT NULL DEFAULT 0,
  status        TEXT NOT NULL DEFAULT 'running'
                CHECK (status IN ('running', 'finished', 'failed', 'interrupted')),
  error         TEXT,
  started_at    TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  ended_at      TEXT
);
CREATE INDEX IF NOT EXISTS runs_by_status ON runs(status);

-- Phases of the curriculum: beta of phase idx holds from first_iter to last_iter (NULL while
-- nothing was logged in it yet). last_iter follows the logged iterations.
CREATE TABLE IF NOT EXISTS phases (
  run         INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  idx         INTEGER NOT NULL,
  beta        REAL NOT NULL,
  first_iter  INTEGER NOT NULL,
  last_iter   INTEGER,
  PRIMARY KEY (run, idx)
);

-- One row per (run, iteration, key). env_steps and wall_s describe the iteration and repeat for
-- each key so that a curve is one SELECT.
CREATE TABLE IF NOT EXISTS metrics (
  run         INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  iter        INTEGER NOT NULL,
  env_steps   INTEGER,
  wall_s      REAL,
  key         TEXT NOT NULL,
  value       REAL,
  PRIMARY KEY (run, iter, key)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS metrics_by_key ON metrics(run, key, iter);

-- Finished episodes. score and success are the domain fields every domain has (NULL when a
-- domain does not define them); any other per-episode field goes into the JSON object `info`.
CREATE TABLE IF NOT EXISTS episodes (
  id          INTEGER PRIMARY KEY,
  run         INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  iter        INTEGER NOT NULL,
  instance    INTEGER,
  ret         REAL NOT NULL,
  length      INTEGER NOT NULL,
  score       REAL,
  success     INTEGER CHECK (success IN (0, 1)),
  info        TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(info))
);
CREATE INDEX IF NOT EXISTS episodes_by_run ON episodes(run, iter);

CREATE TABLE IF NOT EXISTS checkpoints (
  run         INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  iter        INTEGER NOT NULL,
  blob        BLOB NOT NULL,
  created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  PRIMARY KEY (run, iter)
);

-- ---------------------------------------------------------------------------------------------
-- Views for the common questions.

-- Runs with their experiment name, last logged iteration and duration in seconds.
CREATE VIEW IF NOT EXISTS v_runs AS
SELECT r.id, e.name AS experiment, r.name, r.domain, r.algorithm, r.seed, r.status,
       (SELECT max(iter) FROM metrics m WHERE m.run = r.id) AS last_iter,
       (SELECT max(env_steps) FROM metrics m WHERE m.run = r.id) AS env_steps,
       round((julianday(coalesce(r.ended_at, strftime('%Y-%m-%dT%H:%M:%fZ', 'now')))
              - julianday(r.started_at)) * 86400.0, 3) AS duration_s,
       r.started_at, r.ended_at, r.error, r.code_version
FROM runs r LEFT JOIN experiments e ON e.id = r.experiment;

-- The most recent value of every key of every run.
CREATE VIEW IF NOT EXISTS v_latest_metrics AS
SELECT m.run, r.name AS run_name, m.key, m.iter, m.env_steps, m.wall_s, m.value
FROM metrics m JOIN runs r ON r.id = m.run
WHERE m.iter = (SELECT max(iter) FROM metrics m2 WHERE m2.run = m.run AND m2.key = m.key);

-- A learning curve: filter with WHERE run = ? AND key = ? ORDER BY iter.
CREATE VIEW IF NOT EXISTS v_curve AS
SELECT m.run, r.name AS run_name, m.iter, m.env_steps, m.wall_s, m.key, m.value
FROM metrics m JOIN runs r ON r.id = m.run;

-- One row per phase: its span, how many iterations and episodes it holds, and episode statistics.
CREATE VIEW IF NOT EXISTS v_phase_summary AS
SELECT p.run, r.name AS run_name, p.idx, p.beta, p.first_iter, p.last_iter,
       coalesce(p.last_iter - p.first_iter + 1, 0) AS iters,
       count(ep.id) AS episodes,
       avg(ep.ret) AS mean_return,
       avg(ep.length) AS mean_length,
       avg(ep.score) AS mean_score,
       avg(ep.success) AS success_rate
FROM phases p
JOIN runs r ON r.id = p.run
LEFT JOIN episodes ep ON ep.run = p.run AND ep.iter BETWEEN p.first_iter AND coalesce(p.last_iter, p.first_iter)
GROUP BY p.run, p.idx;

-- Episode statistics per logged iteration.
CREATE VIEW IF NOT EXISTS v_episode_stats AS
SELECT run, iter, count(*) AS episodes, avg(ret) AS mean_return, min(ret) AS min_return,
       max(ret) AS max_return, avg(length) AS mean_length, avg(score) AS mean_score,
       avg(success) AS success_rate
FROM episodes GROUP BY run, iter;
