-- Packing a run's resumable state (loop counters, schedule, arguments, agent, env, AIRL; other ranks') into one blob.
--
-- The blob's framing (its parts, length-prefixed, and the other ranks' states) is the store's
-- (store/run_checkpoint.h, through taskphase.store.pack_run_checkpoint / unpack_run_checkpoint),
-- read by C++ and Lua alike; this file adds the Lua part's form: the script's state, a table of
-- numbers and strings, written as a small Lua literal and parsed back without running it.

local M = {}

local store = taskphase.store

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

-- parts.ranks (data-parallel runs only): the states of ranks 1..K-1, {agent =, env =, airl =}
-- each (airl with reward phasing), after the five parts of rank 0.
function M.pack(parts)
  local lua_part = {}
  serialize({ loop = parts.loop, schedule = parts.schedule, args = parts.args }, lua_part)
  return store.pack_run_checkpoint { lua = table.concat(lua_part), agent = parts.agent, env = parts.env,
    airl = parts.airl, ranks = parts.ranks }
end

-- Reads back exactly what serialize writes (a table of tables, integers, floats as %.17g,
-- %q strings and booleans) without running it: the Lua part of a damaged or hostile file is data
-- to be parsed, never code (a chunk could reach the string metatable, e.g. ('x'):rep(1e10)).
local MAX_DEPTH = 64
local ESCAPES = { n = "\n", r = "\r", t = "\t", a = "\a", b = "\b", f = "\f", v = "\v",
  ["\\"] = "\\", ['"'] = '"', ["'"] = "'", ["\n"] = "\n" }

local function parse(text)
  local pos = 1
  local function fail(what)
    error(("checkpoint: its Lua part is damaged: %s at byte %d"):format(what, pos), 0)
  end
  local function string_literal()
    if text:sub(pos, pos) ~= '"' then fail("a string expected") end
    pos = pos + 1
    local parts = {}
    while true do
      local a, b = text:find('[\\"]', pos)
      if not a then fail("an unterminated string") end
      parts[#parts + 1] = text:sub(pos, a - 1)
      if text:sub(a, a) == '"' then
        pos = b + 1
        return table.concat(parts)
      end
      local c = text:sub(a + 1, a + 1)
      local digits = text:match("^%d%d?%d?", a + 1)
      if digits then
        local code = tonumber(digits)
        if code > 255 then pos = a; fail("a decimal escape above 255") end
        parts[#parts + 1] = string.char(code)
        pos = a + 1 + #digits
      elseif ESCAPES[c] then
        parts[#parts + 1] = ESCAPES[c]
        pos = a + 2
      else
        pos = a
        fail("an unknown escape")
      end
    end
  end
  local function number()
    local word = text:match("^%-?[%w%.%+%-]+", pos)
    if not word then fail("a value expected") end
    local v
    if word:match("^%-?%d+$") then v = math.tointeger(tonumber(word))
    elseif word == "inf" or word == "-inf" then v = word == "inf" and math.huge or -math.huge
    elseif word == "nan" or word == "-nan" then v = 0 / 0
    else v = tonumber(word) end
    if v == nil then fail("a malformed number '" .. word:sub(1, 40) .. "'") end
    pos = pos + #word
    return v
  end
  local value
  local function tbl(depth)
    if depth > MAX_DEPTH then fail("tables nested deeper than " .. MAX_DEPTH) end
    pos = pos + 1  -- the "{"
    local t = {}
    while text:sub(pos, pos) ~= "}" do
      if text:sub(pos, pos) ~= "[" then fail("'[' or '}' expected") end
      pos = pos + 1
      local k
      if text:sub(pos, pos) == '"' then k = string_literal() else
        k = number()
        if math.type(k) ~= "integer" then fail("a key that is neither a string nor an integer") end
      end
      if text:sub(pos, pos + 1) ~= "]=" then fail("']=' expected") end
      pos = pos + 2
      if t[k] ~= nil then fail("a repeated key") end
      t[k] = value(depth + 1)
      if text:sub(pos, pos) ~= "," then fail("',' expected") end
      pos = pos + 1
    end
    pos = pos + 1
    return t
  end
  value = function(depth)
    local c = text:sub(pos, pos)
    if c == "{" then return tbl(depth) end
    if c == '"' then return string_literal() end
    if text:sub(pos, pos + 3) == "true" then pos = pos + 4; return true end
    if text:sub(pos, pos + 4) == "false" then pos = pos + 5; return false end
    return number()
  end
  if text:sub(1, 1) ~= "{" then fail("a table expected") end
  local state = tbl(1)
  if pos <= #text then fail("bytes after the table") end
  return state
end

function M.unpack(blob)
  local parts, why = store.unpack_run_checkpoint(blob)
  if not parts then error(why, 2) end
  local parsed, state = pcall(parse, parts.lua)
  if not parsed then error(tostring(state), 2) end
  local ranks
  if parts.ranks then
    ranks = {}
    for r, p in ipairs(parts.ranks) do ranks[r] = { agent = p.agent, env = p.env, airl = p.airl ~= "" and p.airl or nil } end
  end
  return { loop = state.loop, schedule = state.schedule, args = state.args, agent = parts.agent, env = parts.env,
    airl = parts.airl ~= "" and parts.airl or nil, ranks = ranks }
end

-- A table of tables, numbers, strings and booleans as text, and back (read without running it).
function M.encode(t)
  local out = {}
  serialize(t, out)
  return table.concat(out)
end

function M.decode(text)
  local parsed, state = pcall(parse, text)
  if not parsed then error(tostring(state), 2) end
  return state
end

return M
