"""The error type of bad input, on its own so that every lowest-layer module can raise it.

:class:`ParameterError` is re-exported by :mod:`hoisttwin.params` (its documented home,
``hoisttwin.params.ParameterError``); it lives here so that :mod:`hoisttwin.files` and
:mod:`hoisttwin.params` can both use it without importing each other in a cycle.
"""

from __future__ import annotations

__all__ = ["ParameterError"]


class ParameterError(ValueError):
    """A user-supplied value is invalid; the message names the field, value and range."""
