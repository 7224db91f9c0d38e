"""The corpus stage's error type."""


class CorpusError(ValueError):
    """A bad scene spec or a failed demonstration; the message names the video and the problem."""
