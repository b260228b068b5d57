"""Standard streams of the command-line tools: a reader that went away (``| head -1``) ends a tool quietly."""

from __future__ import annotations

import os
import sys
from typing import IO

#: Exit status after stdout was closed early: 128 + SIGPIPE, as for tools that SIGPIPE kills.
EXIT_BROKEN_PIPE = 141


def silence_stdout(out: IO[str]) -> None:
    """After a broken pipe: send what is left of stdout to /dev/null, so that the interpreter's final flush
    raises nothing (Python's documented recipe, see the signal module).  Other streams are left alone."""
    if out is not sys.stdout:
        return
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout has no descriptor: nothing will be flushed to a pipe
        pass
