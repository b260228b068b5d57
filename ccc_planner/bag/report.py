"""What ``ccc-bag`` prints: progress on stdout, warnings and errors on stderr, one line each; ``BagError``."""

from __future__ import annotations

import sys

PROG = "ccc-bag"


class BagError(Exception):
    """A bag, topic or option ``ccc-bag`` cannot work with; the message names it and says why (exit status 1)."""


def log(text: str) -> None:
    """One progress line on stdout."""
    print(f"{PROG}: {text}", flush=True)


def warn(text: str) -> None:
    """One warning line on stderr."""
    print(f"{PROG}: warning: {text}", file=sys.stderr, flush=True)


def error(text: str) -> None:
    """One error line on stderr."""
    print(f"{PROG}: error: {text}", file=sys.stderr, flush=True)
