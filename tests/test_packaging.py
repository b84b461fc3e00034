"""Packaging contracts: namespace mapping, no torch in the simulator, shipped data."""

import configparser
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_simulator_imports_without_torch_or_sb3():
    code = (
        "import sys, gymnasium, sb3_span, sb3_span.envs, sb3_span.envs.span_env, sb3_span.envs.planner; "
        "bad = [m for m in ('torch', 'stable_baselines3', 'sb3_contrib') if m in sys.modules]; "
        "assert not bad, bad; print(sorted(i for i in gymnasium.registry if i.startswith('Span')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "SpanHourglass-Extreme-v0" in out.stdout and "Span-v0" in out.stdout


def test_every_package_folder_is_listed_in_setup_cfg():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    listed = set(cfg["options"]["packages"].split())
    mapping = {"sb3_span": "sb3_span", "envs": "sb3_span.envs", "zoo": "sb3_span.zoo"}
    found = set()
    for top, name in mapping.items():
        for init in (ROOT / top).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / top).parts
            found.add(".".join((name, *rel)))
    # plus the data-only package of the planner's committed designs (no code, so no __init__.py)
    assert cfg["options"]["package_dir"].split().count("docs/planner_results") == 1
    assert found | {"sb3_span.planner_results"} == listed


def test_hyperparameter_files_load():
    for f in (ROOT / "zoo" / "hyperparams").glob("*.yml"):
        assert isinstance(yaml.safe_load(f.read_text()), dict), f


def test_torch_is_pinned_to_the_cpu_build():
    assert "torch==2.13.0" in (ROOT / "constraints.txt").read_text().split()


def test_a_built_wheel_ships_the_agents_and_replays_one_by_setup_and_seed(tmp_path):
    """The shipped agents are package data: the wheel of the checkout, installed alone, holds every indexed
    agent at the path a checkout uses, and ``sb3-span-enjoy --setup/--seed`` replays one without ``-f``; the
    planner's committed designs come with it (``sb3_span/planner_results``)."""
    import json
    import os

    wheels, target = tmp_path / "wheels", tmp_path / "site"
    out = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    (wheel,) = wheels.glob("sb3_span-*.whl")
    out = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    shipped = target / "sb3_span" / "zoo" / "trained_agents"
    index = json.loads((shipped / "index.json").read_text())
    assert index == json.loads((ROOT / "zoo" / "trained_agents" / "index.json").read_text())
    for entry in index.values():
        assert (shipped / entry["path"]).is_dir() and any((shipped / entry["path"]).glob("*.zip")), entry["path"]
    env = {**os.environ, "PYTHONPATH": str(target), "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    code = (
        "import sys, sb3_span.zoo.enjoy as e; print('from', e.__file__); "
        "sys.exit(e.main(['--setup', 'exp2/sacd_explore', '--seed', '0', '--gaps', '19', '--no-render', "
        f"'--out', {str(tmp_path / 'replay')!r}]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"from {target}" in out.stdout  # the wheel's code, not the checkout's
    assert f"{shipped / index['exp2/sacd_explore/seed0']['path']}" in out.stdout
    assert "success per gap: 19: 1/1" in out.stdout
    # the planner's committed designs are package data too: the material table and a recipe's docs/planner_results/...
    # path read the installed copy (outside the checkout, cwd tmp_path)
    code = (
        "from sb3_span.envs.committed_plans import PLANNER_RESULTS, resolve_plans; "
        "from sb3_span.zoo.experiments.material import planner_designs; "
        "print(PLANNER_RESULTS); print(len(planner_designs('SpanHourglass-v0')), len(planner_designs('Span-v0'))); "
        "print(resolve_plans('docs/planner_results/SpanHourglass-v0/plans.json').is_file())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split("\n")[:3] == [str(target / "sb3_span" / "planner_results"), "19 7", "True"]
