"""The graph stage's error: names the video and what is wrong with its input."""


class GraphError(ValueError):
    """Bad input to the graph stage (missing artifact, no hand, malformed masks)."""
