name: e2
layout: stress
args: {condition: C2, delta_v_budget: e2}
