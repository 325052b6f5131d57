name: x
matrix: {task: [], mode: [standard]}
