"""Logging set-up of the command line and the demos: progress on rank 0, warnings everywhere."""

from __future__ import annotations

import logging
import sys


def setup_logging(quiet: bool, rank: int) -> None:
    """INFO for fenicsgran on rank 0 (WARNING when ``quiet`` and on other ranks), WARNING for the
    rest: the JIT compilers log at INFO through the root logger."""
    level = logging.WARNING if (quiet or rank != 0) else logging.INFO
    logging.basicConfig(
        level=logging.WARNING,
        force=True,
        format="%(asctime)s %(levelname)s %(message)s",
        datefmt="%H:%M:%S",
        stream=sys.stdout,
    )
    logging.getLogger().setLevel(logging.WARNING)
    for handler in logging.getLogger().handlers:
        handler.addFilter(
            lambda rec: rec.levelno >= logging.WARNING or rec.name.startswith("fenicsgran")
        )
    logging.getLogger("fenicsgran").setLevel(level)
