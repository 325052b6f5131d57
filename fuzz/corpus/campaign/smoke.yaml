# A fast subset for CI: each task, each mode and two tool profiles once, with the stand-in
# (a rule-based pilot, not a VLM). About 4 episodes; `spacemind campaign run smoke --jobs 2`.
name: smoke
description: "CI subset: three tasks, three modes, two tool profiles"
layout: reasoning
args:
  tool_profile: hybrid_nav
  max_steps: 30
groups:
  - name: rndz
    matrix: {task: [rendezvous-hold-front], satellite: [CAPSTONE], mode: [standard], condition: [C1]}
  - name: search
    matrix: {task: [search-then-approach], satellite: [IBEX], mode: [react], condition: [C1]}
  - name: insp
    matrix: {task: [inspection-diagnosis], satellite: [BioSentinel], mode: [prospective], condition: [C1]}
  - name: vision
    args: {tool_profile: vision_only}
    matrix: {task: [rendezvous-hold-front], satellite: [Huygens], mode: [standard], condition: [C1]}
