# Table 4: three tool profiles x three tasks, standard mode, CAPSTONE, C1 (9 runs).
name: paper-tools
description: "tool profile ablation (paper Table 4, 9 runs)"
layout: tools
args: {satellite: CAPSTONE, mode: standard, condition: C1}
matrix:
  tool_profile: [vision_only, hybrid_nav, hybrid_nav_with_code]
  task: [rendezvous-hold-front, search-then-approach, inspection-diagnosis]
