"""Packaging contracts: namespace mapping, no torch in the simulator, shipped data."""

import configparser
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_simulator_imports_without_torch_or_sb3():
    code = ("import sys, gymnasium, sb3_span, sb3_span.envs, sb3_span.envs.span_env, sb3_span.envs.planner; "
            "bad = [m for m in ('torch', 'stable_baselines3', 'sb3_contrib') if m in sys.modules]; "
            "assert not bad, bad; print(sorted(i for i in gymnasium.registry if i.startswith('Span')))")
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
    assert found == listed


def test_hyperparameter_files_load():
    for f in (ROOT / "zoo" / "hyperparams").glob("*.yml"):
        assert isinstance(yaml.safe_load(f.read_text()), dict), f


def test_torch_is_pinned_to_the_cpu_build():
    assert "torch==2.13.0" in (ROOT / "constraints.txt").read_text().split()
