# planner G: planner D (the CPU preset) with half the round-1 conversations recoloured
plan_recolour: 0.5
