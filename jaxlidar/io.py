"""Files written whole: atomic writes (a temporary file in the same folder, fsync, then rename, so a
reader, or a rerun after a crash, sees either the old file or the whole new one), and the checks
that an output path takes a file, made before any compute."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _umask() -> int:
    """The process's umask, read without changing it where Linux tells (/proc), else by setting and restoring it."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically; ValueError if ``path`` is a folder or its parent
    cannot be made a folder."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path} is a folder; give a file path")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise ValueError(f"cannot write {path}: a part of its folder path is a file") from None
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            os.fchmod(f.fileno(), 0o666 & ~_umask())  # what open() would give, not mkstemp's private 0600
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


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
