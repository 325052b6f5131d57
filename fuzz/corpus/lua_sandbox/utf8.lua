local s = 'Δv ≈ 7.75 m'
print(utf8.len(s))
for p, c in utf8.codes(s) do end
return s:gsub('%d', '#')