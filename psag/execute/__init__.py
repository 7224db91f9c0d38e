"""Stage `execute`: every method's robot program run on every trial of the test scenes (Drake + MPM)."""
