"""The transfer stage's error: names the scene and what is wrong."""


class TransferError(RuntimeError):
    pass


class UnreachableKey(TransferError):
    """A key pose of the program has no IK solution; `solved` of `total` key poses had one."""

    def __init__(self, message: str, solved: int, total: int):
        super().__init__(message)
        self.solved, self.total = solved, total
