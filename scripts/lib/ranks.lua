-- The ranks of one data-parallel run (mpirun -np K): what they exchange to stay one run.
--
-- Every rank steps its own instances (its own seed, taskphase.mpi.seed) and holds the same
-- learner (PPO averages each minibatch's gradient over the ranks). What the scripts add here:
-- each iteration's episodes and per-rank statistics gathered to every rank in rank order, so the
-- schedule decides on all ranks' episodes and every rank holds the same beta; a check that the
-- ranks agree; every rank's resumable state gathered for rank 0's checkpoint; and tables that
-- rank 0 alone can read (the store) passed to the others. With one rank every function returns
-- its input unchanged and exchanges nothing, so a run of one rank is a run without MPI.

local mpi = taskphase.mpi

local M = { size = mpi.size, rank = mpi.rank, world = mpi.world }

-- ---- exact encodings (string.pack keeps every number's type and bits) ----

local function encode_flat(t)
  local keys = {}
  for k, v in pairs(t) do
    if type(k) ~= "string" then error("ranks: only string keys can be sent, got " .. tostring(k), 3) end
    if type(v) == "number" or type(v) == "boolean" or type(v) == "string" then keys[#keys + 1] = k end
  end
  table.sort(keys)
  local parts = { string.pack("<I4", #keys) }
  for _, k in ipairs(keys) do
    local v = t[k]
    if math.type(v) == "integer" then parts[#parts + 1] = string.pack("<s1c1j", k, "i", v)
    elseif type(v) == "number" then parts[#parts + 1] = string.pack("<s1c1d", k, "n", v)
    elseif type(v) == "boolean" then parts[#parts + 1] = string.pack("<s1c1B", k, "b", v and 1 or 0)
    else parts[#parts + 1] = string.pack("<s1c1s4", k, "s", v) end
  end
  return table.concat(parts)
end

local function decode_flat(s, pos)
  local n
  n, pos = string.unpack("<I4", s, pos)
  local t = {}
  for _ = 1, n do
    local k, tag
    k, tag, pos = string.unpack("<s1c1", s, pos)
    local v
    if tag == "i" then v, pos = string.unpack("<j", s, pos)
    elseif tag == "n" then v, pos = string.unpack("<d", s, pos)
    elseif tag == "b" then v, pos = string.unpack("<B", s, pos); v = v == 1
    else v, pos = string.unpack("<s4", s, pos) end
    t[k] = v
  end
  return t, pos
end

local function encode_list(list)
  local parts = { string.pack("<I4", #list) }
  for _, t in ipairs(list) do parts[#parts + 1] = encode_flat(t) end
  return table.concat(parts)
end

local function decode_list(s, pos)
  local n
  n, pos = string.unpack("<I4", s, pos)
  local list = {}
  for i = 1, n do list[i], pos = decode_flat(s, pos) end
  return list, pos
end

-- ---- one iteration's statistics over all ranks ----

-- Fields of an episode table that are not the domain's statistics (agent:iterate's episodes).
local EPISODE_OWN = { instance = true, episode = true, ["return"] = true, length = true, terminated = true }

-- The statistics of agent:iterate on every rank merged into those of the whole run, the same on
-- every rank: the episodes of all ranks in rank order (instance numbers made global: rank r's
-- instance i is r * n_local + i), env steps and counts summed, the mean reward averaged (every
-- rank steps as many instances for as long), the means over episodes taken over all of them,
-- timings the slowest rank's (`*seconds*`) and rates summed (`*per_s*`). PPO's own statistics
-- are already the ranks' (learners/ppo.h) and are rank 0's here.
function M.merge_iteration(stats, n_local)
  if M.size == 1 then return stats end
  local numbers = {}
  for k, v in pairs(stats) do
    if type(v) == "number" then numbers[k] = v end
  end
  local all = mpi.allgather(encode_flat(numbers) .. encode_list(stats.episode_list or {}))
  local merged = {}
  for k, v in pairs(stats) do merged[k] = v end
  local episodes = {}
  local per_rank = {}
  for r, blob in ipairs(all) do
    local nums, pos = decode_flat(blob, 1)
    local eps = decode_list(blob, pos)
    per_rank[r] = nums
    for _, ep in ipairs(eps) do
      ep.instance = (r - 1) * n_local + ep.instance
      episodes[#episodes + 1] = ep
    end
  end
  for k in pairs(numbers) do
    local v = per_rank[1][k]
    if k == "env_steps" or k == "total_env_steps" or k == "episodes" or k:find("per_s", 1, true) then
      for r = 2, M.size do v = v + per_rank[r][k] end
    elseif k:find("seconds", 1, true) then
      for r = 2, M.size do v = math.max(v, per_rank[r][k]) end
    elseif k == "mean_reward" then
      for r = 2, M.size do v = v + per_rank[r][k] end
      v = v / M.size
    end
    merged[k] = v
  end
  merged.episode_list = episodes
  merged.episodes = #episodes
  merged.mean_return, merged.score, merged.info = nil, nil, nil
  if #episodes > 0 then
    local sums = {}
    for _, ep in ipairs(episodes) do
      for k, v in pairs(ep) do
        if type(v) == "number" and (k == "return" or not EPISODE_OWN[k]) then sums[k] = (sums[k] or 0) + v end
      end
    end
    merged.info = {}
    for k, s in pairs(sums) do
      if k == "return" then merged.mean_return = s / #episodes else merged.info[k] = s / #episodes end
    end
    merged.score = merged.info.score
  end
  return merged
end

-- ---- agreement and exchange ----

-- Raises an error on every rank when the ranks' `values` (a flat table of numbers) differ:
-- diverged ranks would go on training different runs under one name.
function M.check_same(what, values)
  if M.size == 1 then return end
  local all = mpi.allgather(encode_flat(values))
  for r = 2, M.size do
    if all[r] ~= all[1] then
      local mine, theirs = decode_flat(all[1], 1), decode_flat(all[r], 1)
      local diff = {}
      for k, v in pairs(mine) do
        if theirs[k] ~= v then diff[#diff + 1] = ("%s %s against %s"):format(k, tostring(theirs[k]), tostring(v)) end
      end
      table.sort(diff)
      error(("data-parallel ranks disagree on %s: rank %d has %s on rank 0"):format(what, r - 1,
        table.concat(diff, ", ")), 2)
    end
  end
end

-- Every rank's resumable state (its agent's checkpoint, its env's and, with reward phasing, its
-- discriminator's, whose sampling streams are its own), for rank 0's checkpoint; nil on the
-- other ranks and with one rank (whose state is the checkpoint's own).
function M.gather_states(agent, env, airl)
  if M.size == 1 then return nil end
  local all = mpi.allgather(string.pack("<s4s4s4", agent:checkpoint(), env:save_state(),
    airl and airl:save() or ""))
  if M.rank ~= 0 then return nil end
  local states = {}
  for r = 2, M.size do
    local a, e, d = string.unpack("<s4s4s4", all[r])
    states[r - 1] = { agent = a, env = e, airl = d ~= "" and d or nil }
  end
  return states
end

-- Rank 0's string on every rank (the others pass nil).
function M.share_string(s)
  if M.size == 1 then return s end
  return mpi.broadcast(M.rank == 0 and s or nil)
end

-- Rank 0's table (strings, numbers, booleans and such tables) on every rank.
function M.share_table(t)
  if M.size == 1 then return t end
  local checkpoint = require("lib.checkpoint")
  return checkpoint.decode(M.share_string(M.rank == 0 and checkpoint.encode(t) or nil))
end

return M
