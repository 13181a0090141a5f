"""Safe checkpoints for Q-tables and network parameters: ``.npz`` without pickle, written atomically.

A checkpoint holds every leaf of a pytree under its key path plus a JSON ``meta`` record (the
config it was trained with, and anything else the caller wants to check). :func:`load` rebuilds
the tree from a template of the same structure and refuses files whose leaves, shapes, dtypes or
metadata differ.
"""

from __future__ import annotations

import io
import json
import zipfile
import zlib
from pathlib import Path

import jax
import numpy as np

from jaxlidar.io import atomic_write_bytes

_META_KEY = "__meta__"


def _flatten(tree) -> dict[str, np.ndarray]:
    leaves, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {jax.tree_util.keystr(path): np.asarray(leaf) for path, leaf in leaves}


def save(path, tree, meta: dict | None = None) -> None:
    """Write ``tree`` (arrays only) and JSON-serialisable ``meta`` to ``path`` (.npz, any case) atomically."""
    path = Path(path)
    _check_suffix(path)
    arrays = _flatten(tree)
    if _META_KEY in arrays:
        raise ValueError(f"tree may not contain a leaf named {_META_KEY!r}")
    for name, arr in arrays.items():
        if arr.dtype == object:
            raise ValueError(f"leaf {name} has dtype object; only numeric arrays can be saved")
    try:
        arrays[_META_KEY] = np.array(json.dumps(meta or {}, sort_keys=True, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"meta must be JSON-serialisable (plain numbers, strings, lists, dicts): {exc}") from None
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def _check_suffix(path: Path) -> None:
    if path.suffix.lower() != ".npz":
        raise ValueError(f"checkpoint {path} must end in .npz (the format written), got {path.suffix!r}")


def read_meta(path) -> dict:
    """The metadata record of the checkpoint at ``path`` (to learn what to load it into);
    ValueError as :func:`load` for a file that is not a checkpoint."""
    return _read(Path(path))[1]


def load(path, like, meta: dict | None = None):
    """Read a checkpoint into the structure of ``like``; ValueError on any mismatch.

    ``meta``: if given, the stored metadata must equal it exactly (e.g. the training config).
    Returns ``(tree, stored_meta)``.
    """
    path = Path(path)
    stored, stored_meta = _read(path)
    if meta is not None and json.loads(json.dumps(meta, sort_keys=True)) != stored_meta:
        raise ValueError(f"checkpoint {path} was written with meta {stored_meta}, expected {meta}")
    want = _flatten(like)
    if set(want) != set(stored):
        missing, extra = sorted(set(want) - set(stored)), sorted(set(stored) - set(want))
        raise ValueError(
            f"checkpoint {path} lacks the leaves {missing[:4]}{' ...' if len(missing) > 4 else ''} and has "
            f"{extra[:4]}{' ...' if len(extra) > 4 else ''} besides ({len(stored)} leaves, {len(want)} expected)"
        )
    for name, ref in want.items():
        got = stored[name]
        if got.shape != ref.shape or got.dtype != ref.dtype:
            raise ValueError(
                f"checkpoint {path} leaf {name} is {got.dtype}{got.shape}, expected {ref.dtype}{ref.shape}"
            )
    leaves_with_path, treedef = jax.tree_util.tree_flatten_with_path(like)
    leaves = [stored[jax.tree_util.keystr(p)] for p, _ in leaves_with_path]
    return jax.tree_util.tree_unflatten(treedef, leaves), stored_meta


def _read(path: Path) -> tuple[dict, dict]:
    """(the stored arrays but the metadata, the metadata) of the checkpoint at ``path``."""
    _check_suffix(path)
    if not path.is_file():
        raise ValueError(f"checkpoint {path} {'is a folder' if path.is_dir() else 'does not exist'}")
    try:
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise ValueError("it holds one array (a .npy), not a checkpoint archive")
        with archive as f:
            stored = {k: f[k] for k in f.files}
    except (
        ValueError,
        OSError,
        EOFError,
        KeyError,
        zipfile.BadZipFile,
        zlib.error,
        NotImplementedError,
        RuntimeError,
        MemoryError,
    ) as exc:
        # zipfile raises NotImplementedError / RuntimeError for flag bits a damaged header may set, and
        # NumPy allocates the shape an array's header claims (MemoryError when a damaged one is huge)
        raise ValueError(
            f"checkpoint {path} is not a readable .npz file (truncated or corrupt?): {exc or type(exc).__name__}"
        ) from None
    if _META_KEY not in stored:
        raise ValueError(f"checkpoint {path} has no metadata record; not written by jaxlidar.checkpoint.save")
    try:
        stored_meta = json.loads(str(stored.pop(_META_KEY)))
    except json.JSONDecodeError as exc:
        raise ValueError(f"checkpoint {path} has a corrupt metadata record (not JSON: {exc})") from None
    if not isinstance(stored_meta, dict):
        raise ValueError(
            f"checkpoint {path} has a metadata record that is not a JSON object (got {type(stored_meta).__name__})"
        )
    return stored, stored_meta
