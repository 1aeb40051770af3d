-- Packing a run's resumable state (loop counters, schedule, agent, env, AIRL) into one blob.
--
-- The Lua-side state is a table of numbers and strings, written as a small Lua literal; the C++
-- states are byte strings. string.pack keeps each part length-prefixed, so no part can bleed into
-- another and a truncated blob is detected.

local M = {}

local MAGIC = "TPCK1"

local function serialize(v, out)
  local t = type(v)
  if t == "number" then
    if math.type(v) == "integer" then out[#out + 1] = string.format("%d", v)
    else out[#out + 1] = string.format("%.17g", v) end
  elseif t == "string" then
    out[#out + 1] = string.format("%q", v)
  elseif t == "boolean" then
    out[#out + 1] = tostring(v)
  elseif t == "table" then
    out[#out + 1] = "{"
    local keys = {}
    for k in pairs(v) do keys[#keys + 1] = k end
    table.sort(keys, function(a, b) return tostring(a) < tostring(b) end)
    for _, k in ipairs(keys) do
      if type(k) == "string" then out[#out + 1] = string.format("[%q]=", k)
      else out[#out + 1] = string.format("[%d]=", k) end
      serialize(v[k], out)
      out[#out + 1] = ","
    end
    out[#out + 1] = "}"
  else
    error("checkpoint: cannot store a " .. t, 3)
  end
end

function M.pack(parts)
  local lua_part = {}
  serialize({ loop = parts.loop, schedule = parts.schedule }, lua_part)
  return string.pack("<s4s4s4s4s4", MAGIC, table.concat(lua_part), parts.agent or "",
    parts.env or "", parts.airl or "")
end

function M.unpack(blob)
  local ok, magic, lua_text, agent, env, airl = pcall(string.unpack, "<s4s4s4s4s4", blob)
  if not ok or magic ~= MAGIC then error("checkpoint: not a taskphase run checkpoint (or truncated)", 2) end
  -- The Lua part is data written by pack: a table constructor. A damaged or hostile one is
  -- refused with load's own message, and stopped if it runs more instructions than any written
  -- state needs (a constructor runs a few per value).
  local chunk, err = load("return " .. lua_text, "checkpoint", "t", {})
  if not chunk then error("checkpoint: its Lua part is damaged: " .. tostring(err), 2) end
  local limit = 100 * #lua_text + 1000
  local hook, mask, count = debug.gethook()
  debug.sethook(function() error("checkpoint: its Lua part does not finish (damaged?)") end, "", limit)
  local ran, state = pcall(chunk)
  debug.sethook(hook, mask, count)
  if not ran then error("checkpoint: " .. tostring(state), 2) end
  if type(state) ~= "table" then error("checkpoint: its Lua part is not a table (damaged?)", 2) end
  return { loop = state.loop, schedule = state.schedule, agent = agent, env = env,
    airl = airl ~= "" and airl or nil }
end

return M
