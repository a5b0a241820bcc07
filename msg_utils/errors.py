"""Errors of msg_utils: re-exported from the package's one exception hierarchy."""

from __future__ import annotations

from lipschitz_ctl.errors import BagError, ValidationError


class MalformedMessageError(ValidationError):
    """A message has the wrong names, lengths, labels, NaN/Inf or a bad stamp.

    Nodes catch it, count it and drop the message; it never reaches a step() class.
    """


__all__ = ["BagError", "MalformedMessageError", "ValidationError"]
