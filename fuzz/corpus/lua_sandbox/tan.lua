local r = 10
return 2 * r * math.tan(math.rad(25))