"""The Python tests' counter: check(cond, what) records a failure by name, finish() reports and exits."""

import sys

failures, count = [], [0]


def check(cond, what):
    count[0] += 1
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def finish():
    print(f"{count[0] - len(failures)} passed, {len(failures)} failed")
    sys.exit(1 if failures else 0)
