# The reference's stress phase E (171 runs; its results: shared/reference/data/config/
# phase_e_results.jsonl). Group names are the reference's scenario labels, so the report sets our
# figures beside its. E1/E1R2 rotate the target at 0.5 / 2 deg/s, E1T tumbles it; E2 is a delta-v
# budget of 1.5 x (initial distance - 2 m) at the C2 poses (19.7 m), the reference's preset;
# E3N/E3F are navigation noise and a thruster fault, E4L/E4E LiDAR dropout and an exposure jump.
name: stress
description: "stress scenarios E1-E4 and fly-around (reference phase E; 171 runs)"
layout: stress
args: {tool_profile: hybrid_nav, condition: C1, mode: standard}
groups:
  # base: 110
  - {name: E1, args: {stress: E1}, matrix: {task: [rendezvous-hold-front, inspection-diagnosis], mode: [standard, react, prospective], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: E1R2, args: {stress: E1R2}, matrix: {task: [rendezvous-hold-front, inspection-diagnosis], mode: [standard, react, prospective], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: E2, args: {condition: C2, delta_v_budget: e2}, matrix: {task: [rendezvous-hold-front, search-then-approach], mode: [standard, react, prospective], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: E3F, args: {stress: E3F}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: E3N, args: {stress: E3N}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: E4E, args: {stress: E4E}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: E4L, args: {stress: E4L}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  # stage 2 (CAPSTONE and Huygens): 16
  - {name: E1T, args: {stress: E1T}, matrix: {task: [rendezvous-hold-front], mode: [standard, prospective], satellite: [CAPSTONE, Huygens]}}
  - {name: E3F2, args: {stress: E3F2}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, Huygens]}}
  - {name: E4E2, args: {stress: E4E2}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, Huygens]}}
  - {name: E4L2, args: {stress: E4L2}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, Huygens]}}
  - {name: E1xE2, args: {stress: E1, delta_v_budget: e2}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, Huygens]}}
  - {name: E3NxE4L, args: {stress: "E3N,E4L"}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, Huygens]}}
  - {name: E1xE4E, args: {stress: "E1,E4E"}, matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, Huygens]}}
  # fly-around-above: 45
  - {name: FA, matrix: {task: [fly-around-above], mode: [standard, react, prospective], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: FAxE1, args: {stress: E1}, matrix: {task: [fly-around-above], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: FAxE2, args: {delta_v_budget: e2}, matrix: {task: [fly-around-above], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: FAxE3F, args: {stress: E3F}, matrix: {task: [fly-around-above], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: FAxE3N, args: {stress: E3N}, matrix: {task: [fly-around-above], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: FAxE4E, args: {stress: E4E}, matrix: {task: [fly-around-above], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
  - {name: FAxE4L, args: {stress: E4L}, matrix: {task: [fly-around-above], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens]}}
