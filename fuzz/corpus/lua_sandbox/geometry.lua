local function norm(v) return math.sqrt(v[1]^2+v[2]^2+v[3]^2) end
local p = {18, -2, 1}
print(string.format('%.3f', norm(p)))
local t = {}
for k, v in ipairs(p) do t[#t+1] = tostring(v) end
table.concat(t, ',')