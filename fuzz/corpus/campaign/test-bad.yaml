name: bad
matirx: {mode: [standard]}
args: {satelite: CAPSTONE}
matrix: {satellite: [Capstone, IBEX, IBEX], mode: [fast], stress: ["E1,E9"]}
