"""Stage `evaluate`: the paper's success checks on the robot trials, and Table I (nothing heavy here)."""
