"""The experiment grid on a Ray cluster (``sb3-span-experiment ... --ray ADDRESS``).

Every (setup, seed) becomes one Ray task asking for one CPU. A task runs the same resumable command as
``--jobs`` does locally (``sb3-span-experiment EXP --setups S --seeds K --train-only``, output appended to
``<log-folder>/<setup>/seed<K>/train.log``) in the driver's working directory, so the log folder must be on a
file system every node sees. The command dies with its worker (Linux ``PR_SET_PDEATHSIG``); when a worker
dies, Ray runs the task again and the command continues from the run's newest checkpoint. Ray is optional:
``pip install sb3-span[distributed]``; without ``--ray`` it is not imported.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from sb3_span.zoo.experiments.training import run_logged, seed_command

#: how many times Ray re-runs a task whose worker died
MAX_RETRIES = 3


def _train_task(cmd: list[str], seed_dir: str, cwd: str) -> int:
    # this worker's interpreter: on a cluster the driver's path may not exist here
    return run_logged([sys.executable, *cmd[1:]], Path(seed_dir), cwd=cwd, die_with_parent=True)


def connect(address: str) -> None:
    """``ray.init`` for ``--ray``: ``local`` starts a private instance, ``auto`` finds the running cluster,
    anything else is a cluster address (``host:port`` or ``ray://host:port``)."""
    try:
        import ray  # lazy: Ray is the optional distributed extra
    except ImportError:
        raise ValueError("--ray needs Ray: pip install 'sb3-span[distributed]'") from None
    if address not in ("local", "auto"):
        check_listening(address)
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
    ray.init(address=None if address == "local" else address, **kwargs)


def check_listening(address: str, timeout: float = 3.0) -> None:
    """Refuse a ``host:port`` (or ``ray://host:port``) at which nothing accepts connections: Ray's own error for
    it talks about authentication tokens instead."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--ray {address!r} is not allowed; allowed: local, auto, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise ValueError(
            f"--ray {address}: nothing accepts connections at {host}:{port} ({exc.strerror or exc}); "
            f"start a Ray head there (ray start --head --port {port}) or use --ray local"
        ) from None


def train_on_ray(
    exp_name: str,
    setups: list[str],
    seeds: list[int],
    steps: int,
    log_folder: Path,
    save_freq: int,
    address: str,
    max_retries: int = MAX_RETRIES,
) -> int:
    """Train every (setup, seed) as a Ray task; :return: 0, or 1 when a task failed (its train.log says why)."""
    import ray  # lazy: Ray is the optional distributed extra

    connect(address)
    try:
        task = ray.remote(num_cpus=1, max_retries=max_retries)(_train_task)
        log_folder = log_folder.resolve()
        refs = {}
        for name in setups:
            for seed in seeds:
                seed_dir = log_folder / name / f"seed{seed}"
                cmd = seed_command(exp_name, name, seed, steps, save_freq, log_folder)
                refs[task.remote(cmd, str(seed_dir), os.getcwd())] = (name, seed, seed_dir)
                print(f"== {name} seed {seed}: submitted to Ray, output in {seed_dir / 'train.log'} ==", flush=True)
        failed = 0
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            name, seed, seed_dir = refs[done[0]]
            try:
                rc = ray.get(done[0])
            except ray.exceptions.RayError as exc:  # the task failed more often than Ray retries
                rc = f"failed after {max_retries} retries ({type(exc).__name__})"
            print(f"== {name} seed {seed}: {'done' if rc == 0 else f'exit status {rc}'} ==", flush=True)
            failed += rc != 0
        return 1 if failed else 0
    finally:
        ray.shutdown()


@contextlib.contextmanager
def local_head(num_cpus: int, token: bool = True):
    """Start a Ray head on 127.0.0.1 with ``num_cpus`` CPUs, its own temp folder and (Ray >= 2.52 asks for one)
    its own authentication token; yields ``(address, env)``, ``env`` being the environment to run clients in.
    Stops it (``ray stop --force``: every Ray process of this machine) on exit. For tests and benchmarks."""
    tmp = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))  # short: Ray's socket paths have a length limit
    env = {**os.environ, "OMP_NUM_THREADS": "1", "RAY_USAGE_STATS_ENABLED": "0"}
    if token:
        (tmp / "token").write_text(secrets.token_hex(32))
        env["RAY_AUTH_TOKEN_PATH"] = str(tmp / "token")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ray = str(Path(sys.executable).parent / "ray")
    out = subprocess.run(
        [
            ray,
            "start",
            "--head",
            "--num-cpus",
            str(num_cpus),
            "--node-ip-address",
            "127.0.0.1",
            "--port",
            str(port),
            "--include-dashboard",
            "false",
            "--disable-usage-stats",
            "--temp-dir",
            str(tmp / "t"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    if out.returncode:
        raise RuntimeError(f"ray start failed: {out.stdout[-2000:]}{out.stderr[-2000:]}")
    try:
        yield f"127.0.0.1:{port}", env
    finally:
        subprocess.run([ray, "stop", "--force"], env=env, capture_output=True, timeout=120)
        shutil.rmtree(tmp, ignore_errors=True)
