"""A results database as pandas DataFrames (read-only; python3-pandas)."""

import sqlite3
from dataclasses import dataclass


@dataclass
class Results:
    runs: "object"      # one row per run: id, experiment, name, domain, algorithm, seed, config, status, ...
    metrics: "object"   # run, iter, env_steps, wall_s, key, value (long form)
    episodes: "object"  # run, iter, instance, ret, length, score, success, info


def results(db):
    """runs, metrics and episodes of the results database `db`, opened read-only."""
    import pandas as pd

    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        runs = pd.read_sql_query(
            "SELECT r.*, e.name AS experiment_name FROM runs r "
            "LEFT JOIN experiments e ON e.id = r.experiment ORDER BY r.id", con)
        metrics = pd.read_sql_query(
            "SELECT run, iter, env_steps, wall_s, key, value FROM metrics ORDER BY run, iter, key", con)
        episodes = pd.read_sql_query(
            "SELECT run, iter, instance, ret, length, score, success, info FROM episodes "
            "ORDER BY run, id", con)
    finally:
        con.close()
    return Results(runs=runs, metrics=metrics, episodes=episodes)
