"""The transfer stage's error: names the scene and what is wrong."""


class TransferError(RuntimeError):
    pass
