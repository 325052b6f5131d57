# Table 7: two satellite mock-ups x three tasks x three repetitions (18 runs) on the lab robot
# (3-DoF, image only); needs the lab deployment (deployment/lab.xml), a robot and a person at the
# console or `spacemind operator` (approvals, e-stop, the verdict). Rehearsal: paper-lab-emulator.
name: paper-lab
description: "hardware-in-the-loop lab (paper Table 7; 18 runs)"
layout: lab
deployment: lab.xml
args: {mode: standard, tool_profile: lab_nav_minimal}
repetitions: 3
matrix:
  satellite: [CAPSTONE, Artemis]
  task: [lab-rendezvous, lab-search, lab-inspection]
