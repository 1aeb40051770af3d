-- What one variant adds over another: per experiment, the mean ± σ over its runs (seeds) of each
-- run's last value of some metrics, and the difference of two experiments' means with its
-- standard error and a 95 % interval (Welch's t).
--
--   taskphase run scripts/effect.lua db=PATH experiments=A,B,C [metrics=K1,K2] [effect=A-B]
--
-- metrics default to sealed_score,sealed_sampled_score,sealed_best_sampled_score,train_score_300
-- (the sealed ones as scripts/evaluate.lua sealed=true record=true stored them). A run that lacks a
-- metric is left out of that column (the count is printed). effect=A-B defaults to the first two
-- experiments. Only reads the database.

local KNOWN = { db = true, experiments = true, metrics = true, effect = true }
for k in pairs(arg) do
  if type(k) == "string" and not KNOWN[k] then
    error(("unknown argument '%s'; known: db, effect, experiments, metrics"):format(k), 0)
  end
end
if type(arg.db) ~= "string" then error("argument db=PATH is required", 0) end
local function list(v, what)
  local out = {}
  for part in tostring(v or ""):gmatch("[^,]+") do out[#out + 1] = part end
  if #out == 0 then error(("argument %s needs at least one name"):format(what), 0) end
  return out
end
local experiments = list(arg.experiments, "experiments")
local metrics = list(arg.metrics or "sealed_score,sealed_sampled_score,sealed_best_sampled_score,train_score_300", "metrics")

local db <close> = taskphase.store.open(arg.db)
local function last_values(experiment, key)
  local known = db:query("SELECT id FROM experiments WHERE name = ?1", experiment)
  if #known == 0 then error(("no experiment named '%s' in %s"):format(experiment, arg.db), 0) end
  local rows = db:query([[SELECT r.id AS run,
      (SELECT m.value FROM metrics m WHERE m.run = r.id AND m.key = ?2 AND m.value IS NOT NULL
       ORDER BY m.iter DESC LIMIT 1) AS v
    FROM runs r JOIN experiments e ON e.id = r.experiment WHERE e.name = ?1 ORDER BY r.id]], experiment, key)
  local vals = {}
  for _, r in ipairs(rows) do if r.v ~= nil then vals[#vals + 1] = r.v end end
  return vals, #rows
end

local function mean_sd(v)
  local n = #v
  if n == 0 then return nil end
  local s = 0
  for _, x in ipairs(v) do s = s + x end
  local m = s / n
  local q = 0
  for _, x in ipairs(v) do q = q + (x - m) ^ 2 end
  return m, n > 1 and math.sqrt(q / (n - 1)) or 0, n
end

-- Student's t quantile at 0.975 for df degrees of freedom (table, linear in 1/df between entries).
local T975 = { { 1, 12.706 }, { 2, 4.303 }, { 3, 3.182 }, { 4, 2.776 }, { 5, 2.571 }, { 6, 2.447 }, { 8, 2.306 },
  { 10, 2.228 }, { 20, 2.086 }, { 30, 2.042 }, { 60, 2.000 }, { math.huge, 1.960 } }
local function t975(df)
  if df <= 1 then return T975[1][2] end
  for i = 2, #T975 do
    local d1, t1, d2, t2 = T975[i - 1][1], T975[i - 1][2], T975[i][1], T975[i][2]
    if df <= d2 then
      if d2 == math.huge then return t2 end
      local w = (1 / d1 - 1 / df) / (1 / d1 - 1 / d2)
      return t1 + w * (t2 - t1)
    end
  end
  return 1.960
end

local header = { ("%-28s"):format("experiment") }
for _, k in ipairs(metrics) do header[#header + 1] = ("%26s"):format(k) end
print(table.concat(header, " "))
local summary = {}
for _, e in ipairs(experiments) do
  local cells = { ("%-28s"):format(e) }
  summary[e] = {}
  for _, k in ipairs(metrics) do
    local v, runs = last_values(e, k)
    local m, sd, n = mean_sd(v)
    summary[e][k] = { m = m, sd = sd, n = n }
    cells[#cells + 1] = m and ("%26s"):format(("%+.3f ± %.3f (%d/%d)"):format(m, sd, n, runs)) or ("%26s"):format(("– (0/%d)"):format(runs))
  end
  print(table.concat(cells, " "))
end

if #experiments >= 2 or arg.effect then
  local a, b = experiments[1], experiments[2]
  if arg.effect then
    a, b = tostring(arg.effect):match("^(.-)%-([^%-]+)$")
    if not a or not summary[a] or not summary[b] then
      error(("argument effect=%s must be A-B with A and B among experiments="):format(tostring(arg.effect)), 0)
    end
  end
  print(("effect %s - %s (difference of means ± its standard error, 95 %% interval, Welch):"):format(a, b))
  for _, k in ipairs(metrics) do
    local x, y = summary[a][k], summary[b][k]
    if x.m and y.m and x.n > 1 and y.n > 1 then
      local va, vb = x.sd ^ 2 / x.n, y.sd ^ 2 / y.n
      local se = math.sqrt(va + vb)
      local df = se > 0 and (va + vb) ^ 2 / (va ^ 2 / (x.n - 1) + vb ^ 2 / (y.n - 1)) or math.huge
      local h = t975(df) * se
      print(("  %-26s %+.3f ± %.3f  [%+.3f, %+.3f]  (df %.1f)"):format(k, x.m - y.m, se, x.m - y.m - h, x.m - y.m + h, df))
    else
      print(("  %-26s needs two runs or more on each side"):format(k))
    end
  end
end
