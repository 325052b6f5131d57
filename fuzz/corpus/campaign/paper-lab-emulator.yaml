# Table 7's matrix (two 1 m mock-ups x three lab tasks x three repetitions, 18 runs) rehearsed on the
# AGV emulator (deployment/lab-emulator.xml) with a scripted operator that approves every motion and
# measures the final distance from the emulator's truth. A rehearsal of the procedure and the
# software: its numbers say nothing of a real robot, and with the stand-in nothing of a VLM.
name: paper-lab-emulator
description: "lab session rehearsal on the AGV emulator (Table 7's matrix, scripted operator; not a robot)"
layout: lab
deployment: lab-emulator.xml
operator: operators/approve-all.json
args: {mode: standard, tool_profile: lab_nav_minimal, max_wall_s: "600"}
repetitions: 3
matrix:
  satellite: [CAPSTONE, Artemis]
  task: [lab-rendezvous, lab-search, lab-inspection]
