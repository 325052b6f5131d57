name: x
matrix: {task: [rendezvous-hold-front]}
groups: [7]
