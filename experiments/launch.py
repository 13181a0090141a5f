"""Run a sweep as several JAX processes: on one big box, or as one host's share of a cluster.

    python -m experiments.launch --processes 2 -- --method iql --maps paper:4 --ks 4 --seeds 1000 --out sweeps/iql.jsonl

starts 2 processes here, joined by ``jax.distributed`` through a coordinator at 127.0.0.1 (a free
port, or ``--port``; JAX's coordinator listens on every interface), each with ``--devices-per-process`` CPU devices
(default: the cores shared
out), pinned to its share of the cores, and CPU collectives over Gloo; together they run ``experiments.sweep`` with the
arguments
after ``--``, as one sweep over every process's devices (process 0 writes the file). On a cluster,
run one process per host with the same arguments and its own id:

    python -m experiments.launch --coordinator host0:1234 --processes N --process-id I -- <sweep arguments>

The sweep's arguments are checked here before anything starts. If one local process fails or is
killed, the launcher stops the others (they would wait for it forever) and exits with its status;
a rerun resumes from the records already written, as a one-process sweep does. A launcher that
is interrupted (Ctrl-C, SIGTERM) stops its processes first.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import socket
import subprocess
import sys
import time
import traceback

from jaxlidar import cli

MAX_PROCESSES = 64
CORES_ENV = "JAXLIDAR_LAUNCH_CORES"  # the cores a locally launched process keeps to (set by the launcher)


def parse_args(argv):
    """The launcher's arguments (ValueError naming the bad one); ``sweep_args`` holds those after
    ``--``, checked by the sweep itself."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--" not in argv and ("-h" in argv or "--help" in argv):
        argv.append("--")  # the launcher's own help
    if "--" not in argv:
        raise ValueError("give the sweep's arguments after --, e.g. --processes 2 -- --method iql --out runs.jsonl")
    split = argv.index("--")
    ap = cli.Parser(
        prog="experiments.launch", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--processes", type=int, required=True, help=f"number of JAX processes, 1..{MAX_PROCESSES}")
    ap.add_argument(
        "--devices-per-process",
        type=int,
        default=None,
        help="CPU devices per process (default: this machine's cores shared out, at least 1; "
        "with --process-id, every core)",
    )
    ap.add_argument("--port", type=int, default=None, help="coordinator port on 127.0.0.1 (default: a free one)")
    ap.add_argument("--coordinator", default=None, help="HOST:PORT of process 0 (cluster use, with --process-id)")
    ap.add_argument("--process-id", type=int, default=None, help="run only this process of --processes (cluster use)")
    args = ap.parse_args(argv[:split])
    args.sweep_args = argv[split + 1 :]
    ranges = (
        ("--processes", args.processes, 1, MAX_PROCESSES),
        ("--devices-per-process", args.devices_per_process, 1, 1024),
        ("--port", args.port, 1, 65535),
    )
    for name, value, low, high in ranges:
        if value is not None and not low <= value <= high:
            raise ValueError(f"{name} must be in [{low}, {high}], got {value}")
    if (args.coordinator is None) != (args.process_id is None):
        raise ValueError("--coordinator and --process-id go together (one process of a cluster); give both or neither")
    if args.coordinator is not None:
        if args.port is not None:
            raise ValueError("--port is for processes started here; with --coordinator the port is in HOST:PORT")
        if (
            not re.fullmatch(r"[^\s:]+:\d{1,5}", args.coordinator)
            or not 1 <= int(args.coordinator.rsplit(":", 1)[1]) <= 65535
        ):
            raise ValueError(f"--coordinator must be HOST:PORT with a port in [1, 65535], got {args.coordinator!r}")
        if not 0 <= args.process_id < args.processes:
            raise ValueError(
                f"--process-id must be in [0, {args.processes - 1}] (--processes {args.processes}), got "
                f"{args.process_id}"
            )
    if args.devices_per_process is None:  # here: the cores shared out; on a cluster's host: its own cores
        shared = 1 if args.process_id is not None else args.processes
        args.devices_per_process = max(1, (os.cpu_count() or 1) // shared)
    return args


def _free_port(port: int | None) -> int:
    """``port`` (or a free one) after proving it can be bound on every interface, as the
    coordinator binds it: ValueError naming --port if it is taken."""
    with socket.socket(socket.AF_INET6 if socket.has_ipv6 else socket.AF_INET) as s:
        try:
            s.bind(("", port or 0))
        except OSError as exc:
            raise ValueError(
                f"--port {port} cannot be used ({exc.strerror or exc}); give another, or none for a free one"
            ) from None
        return s.getsockname()[1]


def _core_shares(n_processes: int) -> list[set[int]] | None:
    """The cores each local process is pinned to: this process's cores dealt out in equal runs,
    when there are at least as many as processes (else None: no pinning). Pinned, each process's
    XLA threads keep to its own cores: 2 processes x 1 device ran an IQL sweep at 45.4 runs/s
    pinned, 27.1 unpinned (2-core VM, experiments.bench_processes)."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    mine = sorted(os.sched_getaffinity(0))
    if len(mine) < n_processes:
        return None
    per = len(mine) // n_processes
    return [set(mine[i * per : (i + 1) * per]) for i in range(n_processes)]


def _device_flags(n_devices: int) -> str:
    """XLA_FLAGS with the host device count set to ``n_devices`` (any other flag kept)."""
    kept = [
        f for f in os.environ.get("XLA_FLAGS", "").split() if not f.startswith("--xla_force_host_platform_device_count")
    ]
    return " ".join(kept + [f"--xla_force_host_platform_device_count={n_devices}"])


def run_process(args) -> None:
    """One process of the group: join it, then run the sweep (its errors are the sweep's)."""
    os.environ["XLA_FLAGS"] = _device_flags(args.devices_per_process)  # before jax is imported
    if os.environ.get(CORES_ENV):  # set by a local launcher: keep to this process's cores, before XLA's threads start
        os.sched_setaffinity(0, {int(c) for c in os.environ.pop(CORES_ENV).split(",")})
    import jax

    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(args.coordinator, num_processes=args.processes, process_id=args.process_id)  # before any
    # use of a device, which importing the sweep makes (so its arguments are checked after joining)

    from experiments import sweep

    try:
        sweep.main(args.sweep_args)
    except SystemExit:
        raise
    except BaseException as exc:  # noqa: BLE001  (any failure, Ctrl-C included)
        # exit now: a normal exit waits in jax.distributed's shutdown for the other processes,
        # which wait for this one in the sweep's next collective
        if isinstance(exc, ValueError):
            print(f"experiments.sweep: error: {' '.join(str(exc).split())}", file=sys.stderr, flush=True)
        else:
            traceback.print_exc()
        sys.stdout.flush()
        os._exit(2 if isinstance(exc, ValueError) else 1)


def _stop(procs) -> None:
    """SIGKILL every process still running: they are waiting for a lost peer in a collective, and
    JAX's preemption handler catches SIGTERM. A record is either appended whole or cut at the
    rerun (the sweep's resume contract), so nothing finished is lost."""
    for p in procs:
        if p.poll() is None:
            p.kill()
    for p in procs:
        p.wait()


def launch(args) -> int:
    """Start the processes here and wait for them: 0 when all finish, else the first failure's
    exit status (the others stopped)."""
    from experiments import sweep

    sweep.parse_args(args.sweep_args)  # every sweep argument checked before anything starts
    coordinator = f"127.0.0.1:{_free_port(args.port)}"
    env = dict(os.environ, XLA_FLAGS=_device_flags(args.devices_per_process))
    cores = _core_shares(args.processes)
    procs = []

    def on_signal(signum, frame):
        _stop(procs)
        sys.exit(128 + signum)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for i in range(args.processes):
            cmd = [
                sys.executable,
                "-m",
                "experiments.launch",
                "--processes",
                str(args.processes),
                "--devices-per-process",
                str(args.devices_per_process),
                "--coordinator",
                coordinator,
                "--process-id",
                str(i),
                "--",
                *args.sweep_args,
            ]
            pinned = {} if cores is None else {CORES_ENV: ",".join(map(str, sorted(cores[i])))}
            procs.append(subprocess.Popen(cmd, env=env | pinned))
        print(
            f"experiments.launch: {args.processes} processes x {args.devices_per_process} device(s), coordinator "
            f"{coordinator}, "
            f"pids {' '.join(str(p.pid) for p in procs)}",
            file=sys.stderr,
            flush=True,
        )
        while True:
            codes = [p.poll() for p in procs]
            failed = sorted(((i, c) for i, c in enumerate(codes) if c not in (None, 0)), key=lambda f: f[1] > 0)
            if failed:  # a process killed by a signal first: the others fail because they lost it
                why = ", ".join(
                    f"process {i} {f'killed by signal {-c}' if c < 0 else f'exit status {c}'}" for i, c in failed
                )
                resume = "; a rerun of the same command resumes from the records written" if failed[0][1] < 0 else ""
                print(f"experiments.launch: {why}; the others are stopped{resume}", file=sys.stderr, flush=True)
                _stop(procs)
                code = failed[0][1]
                return code if code > 0 else 128 - code
            if all(c == 0 for c in codes):
                return 0
            time.sleep(0.2)
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def main(argv=None) -> None:
    args = parse_args(argv)
    if args.process_id is not None:
        run_process(args)
        return
    code = launch(args)
    if code:
        sys.exit(code)


if __name__ == "__main__":
    cli.run(main, "experiments.launch")
