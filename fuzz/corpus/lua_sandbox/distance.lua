local d = math.sqrt(3^2 + 4^2)
print('distance', d)
d * 2