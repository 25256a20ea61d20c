"""The project's exception family.

`BadInput` is the user's mistake (a design file, a CLI argument): the CLI
prints its one-line message and exits with code 2. `InternalError` is ours:
exit code 1.
"""

from __future__ import annotations

__all__ = ["BadInput", "InternalError"]


class BadInput(ValueError):
    """Invalid user input; the message names the key, the value and the rule."""

    def __init__(self, key: str, value: object, rule: str):
        self.key = key
        self.value = value
        self.rule = rule
        super().__init__(f"{key} = {value!r}: {rule}")


class InternalError(RuntimeError):
    """A failure of the tool itself (a bug or an unexpected library failure)."""


def raise_first_error(items: list) -> list:
    """items unchanged if none is an exception; else the first exception among them is raised
    (the strict form of a batch function that returns each row's error in its place)."""
    for item in items:
        if isinstance(item, Exception):
            raise item
    return items
