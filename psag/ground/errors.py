class GroundError(RuntimeError):
    """A PSAG the grounding stage cannot ground; the message names the video and the problem."""
