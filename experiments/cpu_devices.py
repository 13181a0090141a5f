"""Import first (before jax) in scripts that run many independent runs: one XLA CPU device per core.

XLA runs the loop body of one device's program mostly on one core, so a 2-core machine seen as a
single device leaves a core idle. Split into one host device per core (at most 8: the protocol
pads its 5 seeds to a multiple of the device count, and more devices would mostly run padding),
the protocol and the sweep shard their runs over all of them (``jaxlidar.paper.sharding``): the same
numbers, with no core idle (``python -m experiments.bench_sweep`` prints the runs a second). A device count
the user set in XLA_FLAGS wins.
"""

import os

import experiments.xla_flags  # noqa: F401  (the compile-time flag, too)

_flags = os.environ.get("XLA_FLAGS", "")
if "xla_force_host_platform_device_count" not in _flags:
    _n = min(os.cpu_count() or 1, 8)
    os.environ["XLA_FLAGS"] = f"{_flags} --xla_force_host_platform_device_count={_n}".strip()
