name: t
layout: reasoning
args: {tool_profile: hybrid_nav}
matrix: {mode: [standard, react], condition: [C1, C2]}
repetitions: 2
seed: 7
overrides:
  - match: {mode: react, condition: C2}
    args: {max_steps: 20}
groups:
  - {name: budget, args: {condition: C2, delta_v_budget: e2}, matrix: {task: [rendezvous-hold-front]}}
  - {name: chain, rounds: 3, matrix: {satellite: [IBEX]}}
