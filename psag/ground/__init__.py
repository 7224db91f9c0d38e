"""Learning to simulate (paper Sec. III-B, Eq. 1): a digital twin of the PSAG in the MLS-MPM engine,
twists of its actuated nodes optimized per subtask, forces and torques written onto the edges."""
