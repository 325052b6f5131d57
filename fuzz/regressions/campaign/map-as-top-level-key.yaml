{a: 1}: 2
name: x
