name: x
matrix: {[task]: [rendezvous-hold-front]}
