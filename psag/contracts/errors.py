"""The one error type of the data contracts."""


class ContractError(ValueError):
    """An artifact that breaks its contract; the message names the file and the array or column."""
