"""PerceptionError: bad input to the perceive stage (names the video and the problem)."""


class PerceptionError(ValueError):
    pass
