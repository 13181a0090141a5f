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
import os
import sys
import tempfile
from pathlib import Path


class Parser(argparse.ArgumentParser):
    """argparse whose errors are one line (no usage block) and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def run(main, prog: str, compile_cache: bool = True) -> None:
    """Call ``main()``; a ValueError becomes one line on stderr and exit status 2. With
    ``compile_cache`` (the default) JAX's persistent compilation cache is turned on first
    (:func:`jaxlidar.compile_cache.enable`; ``JAXLIDAR_CACHE=0`` turns it off): a script compiles
    each program once, not once per run."""
    try:
        if compile_cache:
            from jaxlidar import compile_cache as cache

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


def _writable_folder(folder: Path, path: Path, name: str) -> None:
    """Make ``folder`` (and its parents) and prove it takes a file, by writing and removing one:
    permission bits alone do not tell (root, read-only mounts, /proc)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-"):
            pass
    except (FileExistsError, NotADirectoryError):
        raise ValueError(f"{name} {path}: a part of its folder path is a file") from None
    except OSError as exc:
        raise ValueError(f"{name} {path}: cannot write into {folder} ({exc.strerror or exc})") from None


def check_output_file(path: Path, name: str = "--out") -> None:
    """``path`` can be created or appended to: not a folder, in a folder that exists (or is made
    now) and takes a file. Checked before any compute, so no finished work is thrown away."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{name} {path} is a folder; give a file path")
    _writable_folder(path.parent, path, name)
    if path.exists() and not os.access(path, os.W_OK):
        raise ValueError(f"{name} {path} is not writable")


def check_output_dir(path: Path, name: str = "--out") -> None:
    """``path`` is, or is made now, a folder that takes files."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{name} {path} is a file; give a folder")
    _writable_folder(path, path, name)
