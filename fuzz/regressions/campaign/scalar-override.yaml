name: x
matrix: {task: [rendezvous-hold-front]}
overrides: [1]
