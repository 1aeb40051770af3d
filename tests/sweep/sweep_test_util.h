// Test helpers for sweeps: a small resumable writer script and database comparisons.
#pragma once

#include <algorithm>
#include <iterator>
#include <string>
#include <vector>

#include "store/sqlite.h"

namespace tp::test {

// A task that logs arg.iters iterations (value seed * 100 + iter), a checkpoint after every odd
// one, sleeping arg.sleep seconds per iteration; resume=ID goes on from the last checkpoint as
// scripts/lib/experiment.lua does; fail=SEED makes the task of that seed raise an error.
constexpr const char* kSweepWriter = R"(
local db = taskphase.store.open(arg.db)
local run, start
if arg.resume then
  run = db:resume(arg.resume)
  local iter = run:latest_checkpoint()
  run:rewind(iter)
  start = iter + 1
  print("resumed from " .. iter)
else
  run = db:new_run{name = "w" .. arg.seed, seed = arg.seed, experiment = "writers",
                   config = {seed = arg.seed, iters = arg.iters}}
  start = 0
end
if arg.fail == arg.seed then error("task asked to fail") end
for i = start, arg.iters - 1 do
  run:log(i, {v = arg.seed * 100 + i}, {env_steps = i})
  if i % 2 == 1 then run:checkpoint(i, tostring(i)) end
  if (arg.sleep or 0) > 0 then os.execute("sleep " .. arg.sleep) end
end
run:finish()
)";

// Rows of a results database that do not depend on ids, timing or the host, sorted.
inline std::vector<std::string> comparable_rows(const std::string& path) {
  store::Database db(path, true);
  const char* queries[] = {
      "SELECT 'run', r.name, r.domain, r.algorithm, r.seed, r.config, r.status FROM runs r",
      "SELECT 'phase', r.name, r.seed, p.idx, printf('%.17g', p.beta), p.first_iter, "
      "coalesce(p.last_iter, -1) FROM phases p JOIN runs r ON r.id = p.run",
      // Timing keys differ from one run to the next; every other value is deterministic.
      "SELECT 'metric', r.name, r.seed, m.iter, m.key, printf('%.17g', m.value), m.env_steps "
      "FROM metrics m JOIN runs r ON r.id = m.run WHERE m.key NOT LIKE '%seconds%' AND m.key "
      "NOT LIKE '%per_s%' AND m.key NOT LIKE '%wall%' AND m.key NOT LIKE '%time%'",
      "SELECT 'episode', r.name, r.seed, e.iter, e.instance, printf('%.17g', e.ret), e.length, "
      "e.score, e.success, e.info FROM episodes e JOIN runs r ON r.id = e.run"};
  std::vector<std::string> rows;
  for (const char* q : queries) {
    auto st = db.prepare(q);
    while (st.step()) {
      std::string row;
      for (int i = 0; i < st.columns(); ++i) row += store::to_text(st.value(i)) + "|";
      rows.push_back(row);
    }
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

// The rows of one list missing from the other, each side at most `limit` of them: what a failed
// comparison prints.
inline std::string row_difference(const std::vector<std::string>& a, const std::vector<std::string>& b,
                                  size_t limit = 12) {
  std::vector<std::string> only_a, only_b;
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(only_a));
  std::set_difference(b.begin(), b.end(), a.begin(), a.end(), std::back_inserter(only_b));
  std::string out = std::to_string(only_a.size()) + " rows only in the first, " +
                    std::to_string(only_b.size()) + " only in the second\n";
  for (size_t i = 0; i < only_a.size() && i < limit; ++i) out += "  < " + only_a[i] + "\n";
  for (size_t i = 0; i < only_b.size() && i < limit; ++i) out += "  > " + only_b[i] + "\n";
  return out;
}

inline int64_t count_rows(const std::string& path, const std::string& sql) {
  store::Database db(path, true);
  auto st = db.prepare(sql);
  return st.step() ? st.integer(0) : -1;
}

}  // namespace tp::test
