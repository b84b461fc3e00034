"""Scale-out on real engines: the experiment grid on a local Ray head, Optuna studies on a PostgreSQL server.

Both servers are started here, on loopback, as a user would start them (``ray start --head``, ``initdb`` and
``postgres``), and stopped afterwards; nothing is mocked.
"""

from __future__ import annotations

import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------------------------------------- Ray
@pytest.fixture
def ray_head():
    """A Ray head on 127.0.0.1 with two CPUs and its own token and temp folder; yields (address, env)."""
    from sb3_span.zoo.experiments.cluster import local_head

    with local_head(2) as head:
        yield head


def _task_worker(seed: int) -> int | None:
    """PID of the Ray worker (Ray titles it ``ray::_train_task``) whose training command trains ``seed``."""
    rows = [
        line.split(None, 2)
        for line in subprocess.run(["ps", "-eww", "-o", "pid,ppid,args"], capture_output=True, text=True).stdout.splitlines()[
            1:
        ]
    ]
    workers = {int(pid) for pid, _, args in rows if "ray::_train_task" in args}
    for _pid, ppid, args in rows:
        if int(ppid) in workers and "sb3_span.zoo.experiments" in args and f"--seeds {seed} " in args:
            return int(ppid)
    return None


@pytest.mark.timeout(1200)
def test_experiment_grid_on_ray_survives_a_killed_worker(ray_head, tmp_path):
    from sb3_span.zoo.experiments import saved_steps

    address, env = ray_head
    steps = 1000
    cmd = [
        sys.executable,
        "-m",
        "sb3_span.zoo.experiments",
        "exp1",
        "--setups",
        "sacd",
        "--seeds",
        "0",
        "1",
        "-n",
        str(steps),
        "--save-freq",
        "300",
        "-f",
        str(tmp_path / "logs"),
        "--out",
        str(tmp_path / "out"),
        "--ray",
        address,
        "--episodes-per-gap",
        "1",
        "--no-forced-first-action",
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seed_dirs = [tmp_path / "logs" / "sacd" / f"seed{s}" for s in (0, 1)]
    deadline = time.time() + 400
    victim = killed_seed = None
    while time.time() < deadline and proc.poll() is None:
        for seed, d in enumerate(seed_dirs):
            if (
                glob.glob(str(d / "sacd" / "Span-v0_1" / "rl_model_*_steps.zip"))
                and not (d / "sacd" / "Span-v0_1" / "Span-v0.zip").exists()
            ):
                victim, killed_seed = _task_worker(seed), seed
                if victim is not None:
                    os.kill(victim, signal.SIGKILL)  # the worker dies after a checkpoint; Ray runs its task again
                    break
        if victim is not None:
            break
        time.sleep(0.5)
    if victim is None:
        proc.kill()
    assert victim is not None, "no training task seen running on a Ray worker"
    try:
        output, _ = proc.communicate(timeout=900)
    finally:
        if proc.poll() is None:  # never leave the driver behind
            proc.kill()
    assert proc.returncode == 0, output[-4000:]
    for d in seed_dirs:
        runs = sorted((d / "sacd").glob("Span-v0_*"))
        finals = [r / "Span-v0.zip" for r in runs if (r / "Span-v0.zip").exists()]
        assert finals and saved_steps(finals[-1]) == steps, (d, runs)
    # the killed run was continued from its checkpoint (a second sb3-span-train command, with -i)
    commands = (seed_dirs[killed_seed] / "commands.txt").read_text().splitlines()
    assert len(commands) == 2 and " -i " in commands[1] and " -i " not in commands[0], commands
    summary = (tmp_path / "out" / "results.md").read_text()
    assert "| sacd | 0 |" in summary and "| sacd | 1 |" in summary


# ---------------------------------------------------------------------------------------------- PostgreSQL
def _pg_bin(name: str) -> str:
    found = shutil.which(name) or next(iter(sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))), None)
    assert found, f"{name} not found: install Debian's postgresql package (.ci/run does)"
    return found


@pytest.fixture
def postgres_url():
    """A PostgreSQL server of its own on 127.0.0.1 (trust authentication), with a database ``optuna``."""
    tmp = Path(tempfile.mkdtemp(prefix="pg", dir="/tmp"))
    data = tmp / "data"
    as_user: list[str] = []
    if os.geteuid() == 0:  # PostgreSQL refuses to run as root: run it as the package's user
        as_user = ["runuser", "-u", "postgres", "--"]
        shutil.chown(tmp, "postgres")
    port = _free_port()
    run = lambda *c: subprocess.run([*as_user, *c], capture_output=True, text=True, timeout=120)  # noqa: E731
    out = run(_pg_bin("initdb"), "-D", str(data), "-U", "postgres", "--auth=trust", "-E", "UTF8")
    assert out.returncode == 0, out.stderr
    server = subprocess.Popen(
        [*as_user, _pg_bin("postgres"), "-D", str(data), "-p", str(port), "-h", "127.0.0.1", "-k", str(tmp)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        for _ in range(100):
            if run(_pg_bin("pg_isready"), "-h", "127.0.0.1", "-p", str(port)).returncode == 0:
                break
            time.sleep(0.2)
        out = run(_pg_bin("createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", "postgres", "optuna")
        assert out.returncode == 0, out.stderr
        yield f"postgresql://postgres@127.0.0.1:{port}/optuna"
    finally:
        run(_pg_bin("pg_ctl"), "-D", str(data), "-m", "fast", "stop")
        server.wait(timeout=60)
        shutil.rmtree(tmp, ignore_errors=True)


def test_two_optuna_workers_share_one_study_on_postgresql(postgres_url, tmp_path):
    import optuna

    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    common = [
        sys.executable,
        "-m",
        "sb3_span.zoo.train",
        "--algo",
        "sacd",
        "--env",
        "Span-Easy-v0",
        "-f",
        "logs",
        "--storage",
        postgres_url,
        "--study-name",
        "span",
    ]
    optimize = [
        *common,
        "-n",
        "200",
        "-optimize",
        "--n-trials",
        "1",
        "--n-jobs",
        "1",
        "--sampler",
        "random",
        "--pruner",
        "none",
        "--n-evaluations",
        "1",
        "--eval-episodes",
        "1",
        "--no-optim-plots",
        "-params",
        "learning_starts:50",
    ]
    # the study exists before the workers start, as on a cluster where it is created once
    optuna.create_study(study_name="span", storage=postgres_url, direction="maximize")
    workers = [
        subprocess.Popen(optimize, cwd=tmp_path / ".", env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    errors = [w.communicate(timeout=600)[1] for w in workers]
    assert [w.returncode for w in workers] == [0, 0], [e[-2000:] for e in errors]
    study = optuna.load_study(study_name="span", storage=postgres_url)
    trials = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert len(trials) == 2  # one from each worker process, in one study
    best = study.best_trial
    assert best.value == max(t.value for t in trials)
    # train with a stored trial's hyperparameters (rl-zoo's --trial-id; it treats 0 as "not given")
    chosen = next(t for t in trials if t.number > 0)
    out = subprocess.run(
        [*common, "-n", "100", "--trial-id", str(chosen.number), "--eval-freq", "-1", "-params", "learning_starts:50"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    import yaml

    config = yaml.load(
        (tmp_path / "logs" / "sacd" / "Span-Easy-v0_1" / "Span-Easy-v0" / "config.yml").read_text(), Loader=yaml.UnsafeLoader
    )
    saved = dict(config)
    assert saved["learning_rate"] == pytest.approx(chosen.params["learning_rate"])
    assert saved["gamma"] == pytest.approx(1 - chosen.params["one_minus_gamma"])
