"""Episode recording and reading, keyframes, dataset builders for planner and actor."""
