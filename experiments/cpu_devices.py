"""Import first (before jax) in scripts that run many independent runs: one XLA CPU device per core.

XLA runs the loop body of one device's program mostly on one core, so a 2-core machine seen as a
single device leaves a core idle. Split into ``os.cpu_count()`` host devices, the protocol and the
sweep shard their runs over all of them (``jaxlidar.sharding``): IQL's grid runs 2.6x faster on
the 2-core VM with the same numbers. A device count the user set in XLA_FLAGS wins.
"""

import os

import experiments.xla_flags  # noqa: F401  (the compile-time flag, too)

_flags = os.environ.get("XLA_FLAGS", "")
if "xla_force_host_platform_device_count" not in _flags:
    os.environ["XLA_FLAGS"] = f"{_flags} --xla_force_host_platform_device_count={os.cpu_count() or 1}".strip()
