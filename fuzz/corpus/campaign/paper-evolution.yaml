# Table 6 and Fig. 4: six groups x five rounds (30 runs), standard mode, hybrid_nav; each group's
# rounds run in order and share one learned-skill workspace (self-evolution).
name: paper-evolution
description: "skill self-evolution, six groups x five rounds (paper Table 6, Fig. 4; 30 runs)"
layout: evolution
evolution: true
args: {mode: standard, tool_profile: hybrid_nav}
groups:
  - {name: G1, rounds: 5, matrix: {satellite: [CAPSTONE], task: [search-then-approach], condition: [C1]}}
  - {name: G2, rounds: 5, matrix: {satellite: [CAPSTONE], task: [inspection-diagnosis], condition: [C2]}}
  - {name: G3, rounds: 5, matrix: {satellite: [New_Horizons], task: [search-then-approach], condition: [C1]}}
  - {name: G4, rounds: 5, matrix: {satellite: [New_Horizons], task: [rendezvous-hold-front], condition: [C3]}}
  - {name: G5, rounds: 5, matrix: {satellite: [Huygens], task: [rendezvous-hold-front], condition: [C2]}}
  - {name: G6, rounds: 5, matrix: {satellite: [Huygens], task: [inspection-diagnosis], condition: [C1]}}
