# Table 5 and Fig. 3: 5 satellites x 3 tasks x 3 reasoning modes x 3 initial conditions (135 runs),
# hybrid_nav; the routing check of section 4.3.3 comes from the same runs.
name: paper-reasoning
description: "reasoning modes across conditions (paper Table 5, Fig. 3; 135 runs)"
layout: reasoning
args: {tool_profile: hybrid_nav}
matrix:
  mode: [standard, react, prospective]
  task: [rendezvous-hold-front, search-then-approach, inspection-diagnosis]
  condition: [C1, C2, C3]
  satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]
