# The soak (issue 16): 200 consecutive warm episodes on two workers (`scripts/soak.sh`), with the
# stand-in (a rule-based pilot, not a VLM). Three tasks, three modes, five satellites, every
# episode warm on its worker's deployment; what it measures is the deployment (memory,
# descriptors, shared memory, processes), not a model.
name: soak
description: "Soak: 200 warm episodes (scripts/soak.sh), stand-in, not a VLM"
layout: reasoning
args:
  tool_profile: hybrid_nav
  max_steps: 30
  condition: C1
  standin_latency: 0.3   # a model's pace, roughly: the soak lasts minutes, and is sampled throughout
repetitions: 5
groups:
  - name: rndz
    matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens], mode: [standard, react]}
  - name: search
    matrix: {task: [search-then-approach], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens], mode: [standard, react]}
  - name: insp
    matrix: {task: [inspection-diagnosis], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens], mode: [standard, prospective]}
  - name: rndz-c2
    args: {condition: C2}
    matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens], mode: [standard, prospective]}
