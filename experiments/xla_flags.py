"""Import first in experiment scripts: LLVM optimisation level 1 halves XLA's CPU compile time
for our loop-heavy programs at no measurable run-time cost (results are unchanged). Respects an
XLA_FLAGS the user already set."""

import os

os.environ.setdefault("XLA_FLAGS", "--xla_backend_optimization_level=1")
