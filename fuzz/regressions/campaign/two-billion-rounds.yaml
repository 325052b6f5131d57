name: x
matrix: {task: [rendezvous-hold-front]}
groups: [{name: g, rounds: 2000000000}]
