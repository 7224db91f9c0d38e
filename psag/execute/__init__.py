"""Stage `execute`: the dual-arm robot runs every method's program on the test scenes (issue 16)."""
