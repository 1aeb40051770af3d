-- The phase schedules step beta exactly as specified (phasing.md §2.6, §2.7, §3.4).
local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. here .. "/../../scripts/?.lua;" .. package.path

local t = require("harness")
local betalib = require("lib.beta")
local schedules = require("lib.schedules")
local checkpoint = require("lib.checkpoint")

local function episodes(n, score)
  local out = {}
  for i = 1, n do out[i] = { score = score } end
  return out
end

t.test("beta sums are exact: ten steps of 0.1 reach 1", function()
  local b = betalib.new(0)
  for _ = 1, 10 do b:raise(0.1) end
  t.eq(b:value(), 1.0, "beta")
  t.eq(b:done(), true, "done")
  t.eq(b:raise(0.1), false, "capped at 1")
end)

t.test("beta rejects bad values by name", function()
  t.raises(function() betalib.new(1.5) end, "beta0")
  t.raises(function() betalib.new(0):raise(0.0000001) end, "alpha")
end)

t.test("tank threshold: first check passes at once, then every 50 episodes", function()
  local s = schedules.threshold { alpha = 0.1, window = 50, threshold = 0 }
  t.eq(s:update({}, {}), true, "check at E = 0")
  t.near(s:value(), 0.1, 1e-12, "beta after the first check")
  t.eq(s:update(episodes(49, 1), {}), false, "no check before 50 episodes")
  t.eq(s:update(episodes(1, 1), {}), true, "check at 50 passes (mean 1 >= 0)")
  t.near(s:value(), 0.2, 1e-12, "beta")
end)

t.test("tank threshold: a failed check leaves beta and resets the window", function()
  local s = schedules.threshold { alpha = 0.1, window = 10, threshold = 0 }
  s:update({}, {})
  t.eq(s:update(episodes(10, -1), {}), false, "mean -1 < 0 fails")
  t.near(s:value(), 0.1, 1e-12, "beta unchanged")
  -- The window restarted: 9 good episodes are not a check yet, the 10th is.
  t.eq(s:update(episodes(9, 2), {}), false, "window restarted")
  t.eq(s:update(episodes(1, 2), {}), true, "passes")
  t.near(s:value(), 0.2, 1e-12, "beta")
end)

t.test("threshold reaches exactly 1 and stops", function()
  local s = schedules.threshold { alpha = 0.1, window = 1, threshold = 0 }
  s:update({}, {})
  for _ = 1, 20 do s:update(episodes(1, 0), {}) end
  t.eq(s:value(), 1.0, "beta")
end)

t.test("running_mean mode compares with max(threshold, running mean of window means)", function()
  local s = schedules.threshold { alpha = 0.1, window = 2, threshold = 0, mode = "running_mean" }
  s:update({}, {})                                   -- prev = 0, n = 2
  t.eq(s:update(episodes(2, 4), {}), true, "4 >= 0")  -- prev = 0 + (4 - 0)/2 = 2
  t.eq(s:update(episodes(2, 1), {}), false, "1 < 2")  -- prev = 2 + (1 - 2)/3
  t.eq(s:update(episodes(2, 3), {}), true, "3 >= 1.67")
end)

t.test("arm threshold: first raise after 51 rollouts, then a minimum interval of 51", function()
  local s = schedules.threshold { alpha = 0.015, beta0 = 0.1, window = 50, threshold = 0.2,
    unit = "rollouts", metric = "mean_reward" }
  local raised_at = {}
  for k = 0, 200 do
    if s:update({}, { mean_reward = (k < 60) and 0.0 or 0.5 }) then raised_at[#raised_at + 1] = k end
  end
  t.eq(raised_at[1], 50, "unconditional first raise at k = 50")
  t.eq(raised_at[2], 101, "next after more than 50 rollouts, once the mean passes")
  t.eq(raised_at[3], 152, "then every 51")
  t.near(s:value(), 0.1 + 3 * 0.015, 1e-12, "beta: three raises by k = 200")
end)

t.test("arm threshold: mean below threshold holds beta", function()
  local s = schedules.threshold { alpha = 0.015, beta0 = 0.1, window = 50, threshold = 0.2,
    unit = "rollouts", metric = "mean_reward" }
  for _ = 0, 50 do s:update({}, { mean_reward = 0.1 }) end
  t.near(s:value(), 0.115, 1e-12, "first raise")
  for _ = 1, 200 do s:update({}, { mean_reward = 0.1 }) end
  t.near(s:value(), 0.115, 1e-12, "held below threshold")
end)

t.test("fixed clock with a smaller late alpha", function()
  local s = schedules.fixed { alpha = 0.25, every = 3, unit = "iterations", late = { after = 0.75, alpha = 0.125 } }
  local values = {}
  for _ = 1, 15 do
    s:update({})
    values[#values + 1] = s:value()
  end
  t.eq(values[2], 0.0, "no raise before 3 iterations")
  t.eq(values[3], 0.25, "raise at 3")
  t.eq(values[9], 0.75, "raise at 9")
  t.eq(values[12], 0.875, "late alpha after 0.75")
  t.eq(values[15], 1.0, "reaches 1 exactly")
end)

t.test("fixed clock counted in episodes", function()
  local s = schedules.fixed { alpha = 0.05, every = 100, unit = "episodes" }
  s:update(episodes(99, 0))
  t.eq(s:value(), 0.0, "99 episodes")
  s:update(episodes(150, 0))
  t.near(s:value(), 0.1, 1e-12, "249 episodes: two raises")
end)

t.test("schedules reject unknown options by name", function()
  t.raises(function() schedules.threshold { alpah = 0.1 } end, "alpah")
  t.raises(function() schedules.fixed { every = 0 } end, "every")
  t.raises(function() schedules.threshold { unit = "weeks" } end, "unit")
end)

t.test("schedule state survives a checkpoint round trip", function()
  local s = schedules.threshold { alpha = 0.1, window = 5, threshold = 0 }
  s:update({}, {})
  s:update(episodes(3, 1), {})
  local blob = checkpoint.pack { loop = { iter = 7, env_steps = 123 }, schedule = s:state(), agent = "A\0B", env = "E" }
  local back = checkpoint.unpack(blob)
  local s2 = schedules.threshold { alpha = 0.1, window = 5, threshold = 0 }
  s2:restore(back.schedule)
  t.eq(back.loop.iter, 7, "loop state")
  t.eq(back.agent, "A\0B", "binary agent bytes")
  t.eq(s2:update(episodes(2, 1), {}), true, "the restored window completes after 2 more episodes")
  t.near(s2:value(), 0.2, 1e-12, "beta")
  t.raises(function() checkpoint.unpack("garbage") end, "checkpoint")
  -- A damaged or hostile Lua part is refused, neither run forever nor reported as a nil call.
  local function blob_with(text) return string.pack("<s4s4s4s4s4", "TPCK1", text, "A", "E", "") end
  -- The Lua part is parsed as data, never run: code of any kind is refused before it does anything.
  t.raises(function() checkpoint.unpack(blob_with("(function() while true do end end)()")) end,
    "damaged: a table expected")
  t.raises(function() checkpoint.unpack(blob_with("{[\"x\"]=('x'):rep(1e10),}")) end, "damaged")
  t.raises(function() checkpoint.unpack(blob_with("{ loop = ")) end, "damaged")
  t.raises(function() checkpoint.unpack(blob_with("42")) end, "a table expected")
  t.raises(function() checkpoint.unpack(blob_with(("{[1]="):rep(100) .. "1" .. (",}"):rep(100))) end,
    "nested deeper")
  t.raises(function() checkpoint.unpack(blob_with("{[1]=1,[1]=2,}")) end, "repeated key")
  t.raises(function() checkpoint.unpack(blob_with("{[1]=1,}x")) end, "bytes after")
  t.raises(function() checkpoint.unpack(blob_with("{[\"a]=1,}")) end, "damaged")
end)

t.test("the other ranks' states round-trip, and checkpoints from before reward ran on ranks read", function()
  local parts = { loop = { iter = 3 }, schedule = { beta = 0.5 }, agent = "A0", env = "E0", airl = "D0",
    ranks = { { agent = "A1", env = "E1", airl = "D1" }, { agent = "A2", env = "E2" } } }
  local back = checkpoint.unpack(checkpoint.pack(parts))
  t.eq(back.airl, "D0", "rank 0's discriminator")
  t.eq(#back.ranks, 2, "two other ranks")
  t.eq(back.ranks[1].agent .. back.ranks[1].env .. back.ranks[1].airl, "A1E1D1", "rank 1's three parts")
  t.eq(back.ranks[2].airl, nil, "a rank without a discriminator")
  -- TPRANKS1: agent and env per rank, as temporal and ppo runs on ranks wrote them before.
  local one = checkpoint.pack { loop = { iter = 3 }, schedule = {}, agent = "A0", env = "E0" }
  local old = one .. string.pack("<s4I4s4s4", "TPRANKS1", 1, "A1", "E1")
  local r = checkpoint.unpack(old).ranks
  t.eq(#r, 1, "one other rank")
  t.eq(r[1].agent .. r[1].env, "A1E1", "its agent and env")
  t.eq(r[1].airl, nil, "no discriminator")
  t.raises(function() checkpoint.unpack(one .. string.pack("<s4I4s4", "TPRANKS2", 1, "A1")) end,
    "other ranks is damaged")
end)

t.test("the checkpoint's Lua part reads back every value it can hold", function()
  local weird = "q\"\\\n\r\0\0012\255\t end"
  local loop = { i = -9007199254740993, f = 0.1, big = 1e300, tiny = -5e-324, inf = math.huge,
    ninf = -math.huge, yes = true, no = false, s = weird, nested = { [1] = { [2] = "x" }, [3] = 4 } }
  local back = checkpoint.unpack(checkpoint.pack { loop = loop, schedule = { beta = 0.25 } })
  for k, v in pairs(loop) do
    if type(v) ~= "table" then
      t.eq(back.loop[k], v, k)
      t.eq(math.type(back.loop[k]), math.type(v), k .. " keeps its number type")
    end
  end
  t.eq(back.loop.nested[1][2], "x", "nested tables")
  t.eq(back.loop.nested[3], 4, "integer keys")
  t.eq(back.schedule.beta, 0.25, "schedule")
  local nan = checkpoint.unpack(checkpoint.pack { loop = { x = 0 / 0 } }).loop.x
  assert(nan ~= nan, "NaN reads back as NaN")
end)

t.finish()
