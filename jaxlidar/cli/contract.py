"""The command-line contract every script follows: the experiments and the `jaxlidar` command.

Bad input (an argument out of range, a map spec that does not parse, an output path that cannot
be written, a job that would not fit the memory budget) is found before any compute starts and
reported as one line on stderr, ``<prog>: error: <what is wrong>``, with exit status 2; no
traceback. Inside the script every such check raises ``ValueError``, so ``main(argv)`` stays
callable (and testable) as a function; :func:`run` turns the error into the exit.
"""

from __future__ import annotations

import argparse
import math
import sys


class Parser(argparse.ArgumentParser):
    """argparse whose errors are one line (no usage block) and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def run(main, prog: str, compile_cache: bool = True) -> None:
    """Call ``main()``; a ValueError becomes one line on stderr and exit status 2. With
    ``compile_cache`` (the default) JAX's persistent compilation cache is turned on first
    (:func:`jaxlidar.cli.compile_cache.enable`; ``JAXLIDAR_CACHE=0`` turns it off): a script compiles
    each program once, not once per run."""
    try:
        if compile_cache:
            from jaxlidar.cli import compile_cache as cache

            cache.enable()
        main()
    except ValueError as exc:
        first = " ".join(str(exc).split())
        print(f"{prog}: error: {first}", file=sys.stderr)
        sys.exit(2)


def finite_float(text: str) -> float:
    """argparse type: a finite float (``nan`` and ``inf`` are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def check_unique(values, name: str) -> None:
    """ValueError if ``values`` repeats one (``--ks 1 1`` would run everything twice)."""
    seen = [v for i, v in enumerate(values) if v in values[:i]]
    if seen:
        raise ValueError(f"{name} lists {sorted(set(seen))} more than once")
