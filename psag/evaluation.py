"""How every stage's metrics.json says whether it was evaluated: estimation never reads ground
truth; evaluation runs after it, only where the video has ground truth, and says so either way."""

EVALUATED = "against the corpus ground truth"
SKIPPED = "skipped: the video has no ground truth"


def status(has_ground_truth: bool) -> str:
    """The `evaluation` entry of a metrics.json."""
    return EVALUATED if has_ground_truth else SKIPPED
