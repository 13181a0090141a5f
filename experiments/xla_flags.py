"""Import first in experiment scripts: LLVM optimisation level 1 halves XLA's CPU compile time
for our loop-heavy programs at no measurable run-time cost (results are unchanged). Added to any
XLA_FLAGS the user set (e.g. --xla_force_host_platform_device_count), unless they chose a level."""

import os

_flags = os.environ.get("XLA_FLAGS", "")
if "xla_backend_optimization_level" not in _flags:
    os.environ["XLA_FLAGS"] = (_flags + " --xla_backend_optimization_level=1").strip()
