"""Runs sharded over every device (and host) with JAX's own runtime, in memory-bounded chunks.

A batch of independent runs (seeds x configs) is a vmap; here its leading axis is laid out over a
1-D ``jax.sharding.Mesh`` of all ``jax.devices()`` with ``NamedSharding(mesh, P("runs"))`` and the
jitted function is partitioned by XLA (no code of ours moves data). On several hosts, call
``jax.distributed.initialize()`` first: ``jax.devices()`` then spans every host, each process builds
the same global batch from the same seeds (``make_array_from_callback`` keeps only its own shards),
and :func:`gather` brings the results back to every process.

Results do not depend on the device count: each run is computed by the same vmapped program on
its own slice (the batch is padded to a multiple of the device count with copies of the last run,
which are dropped afterwards).
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from jaxlidar.validation import check_int

AXIS = "runs"


def runs_mesh(devices=None) -> Mesh:
    """A 1-D mesh named ``"runs"`` over ``devices`` (default: every device of every process)."""
    devices = jax.devices() if devices is None else list(devices)
    return Mesh(np.asarray(devices), (AXIS,))


def padded_size(n_runs: int, n_devices: int) -> int:
    """The smallest multiple of ``n_devices`` that holds ``n_runs``."""
    check_int(n_runs, "n_runs", 1)
    check_int(n_devices, "n_devices", 1)
    return -(-n_runs // n_devices) * n_devices


def shard_batch(batch, mesh: Mesh):
    """Host arrays with a leading run axis (a pytree; sizes a multiple of the mesh size) -> global
    jax.Arrays split over the mesh. Works multi-host: every process passes the same full batch."""
    sharding = NamedSharding(mesh, PartitionSpec(AXIS))

    def put(x):
        x = np.asarray(x)
        return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])

    return jax.tree.map(put, batch)


def replicate(tree, mesh: Mesh):
    """Host arrays (a pytree) -> global jax.Arrays with a full copy on every device of the mesh."""
    sharding = NamedSharding(mesh, PartitionSpec())

    def put(x):
        x = np.asarray(x)
        return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])

    return jax.tree.map(put, tree)


def gather(tree):
    """Global (possibly multi-host) arrays -> NumPy on every process."""
    if jax.process_count() == 1:
        return jax.tree.map(np.asarray, tree)
    return multihost_utils.process_allgather(tree, tiled=True)


@dataclasses.dataclass(frozen=True)
class ChunkPlan:
    """How a sweep is cut: ``chunk`` runs per call (a multiple of ``n_devices``), and the bytes
    XLA reports for one call per device (arguments + outputs + temporaries)."""

    chunk: int
    n_devices: int
    bytes_per_device: int
    budget_bytes: int


def compiled_bytes(compiled) -> int:
    """Arguments + outputs + temporaries of a compiled executable, per device (XLA's own count)."""
    m = compiled.memory_analysis()
    if m is None:  # a backend without memory analysis: count nothing rather than guess
        return 0
    return int(m.argument_size_in_bytes + m.output_size_in_bytes + m.temp_size_in_bytes - m.alias_size_in_bytes)


def plan_chunks(
    compile_for, n_runs: int, max_chunk: int, budget_bytes: int, n_devices: int
) -> tuple[ChunkPlan, object]:
    """The largest chunk (<= max_chunk, a multiple of the device count, halving from there) whose
    compiled program fits ``budget_bytes`` per device; ``compile_for(chunk)`` returns the compiled
    executable for ``chunk`` runs. Returns the plan and that executable. Raises ValueError when
    even one run per device does not fit."""
    check_int(max_chunk, "max_chunk", 1)
    check_int(budget_bytes, "budget_bytes", 1)
    chunk = padded_size(min(max_chunk, n_runs), n_devices)
    while True:
        compiled = compile_for(chunk)
        used = compiled_bytes(compiled)
        if used <= budget_bytes:
            return ChunkPlan(chunk, n_devices, used, budget_bytes), compiled
        if chunk == n_devices:
            raise ValueError(
                f"memory budget {budget_bytes / 2**20:.0f} MiB per device is too small: one run per device "
                f"needs {used / 2**20:.0f} MiB; raise --memory-budget-mb"
            )
        chunk = max(n_devices, chunk // 2 // n_devices * n_devices)


def make_sharded(run, params, mesh: Mesh, n_runs: int, max_chunk: int, budget_bytes: int):
    """Compile ``run(key, params)`` (one run) as a batch over the mesh, sized by :func:`plan_chunks`.

    Returns ``(fn, plan)``: ``fn(raw)`` takes raw key data uint32[plan.chunk, 2] (from
    ``jax.random.key_data``; raw so the same host array can be sharded on any process) and returns
    the batched results, still sharded (pass them to :func:`gather`). ``params`` are replicated.
    """
    runs = NamedSharding(mesh, PartitionSpec(AXIS))
    whole = NamedSharding(mesh, PartitionSpec())
    params = replicate(params, mesh)

    def batch(raw, p):
        return jax.vmap(lambda r: run(jax.random.wrap_key_data(r), p))(raw)

    fn = jax.jit(batch, in_shardings=(runs, whole), out_shardings=runs)

    def compile_for(chunk):
        return fn.lower(jax.ShapeDtypeStruct((chunk, 2), np.uint32, sharding=runs), params).compile()

    plan, compiled = plan_chunks(compile_for, n_runs, max_chunk, budget_bytes, mesh.size)
    return (lambda raw: compiled(shard_batch(raw, mesh), params)), plan
