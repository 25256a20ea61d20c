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
