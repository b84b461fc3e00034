"""Every console script refuses what a user can mistype with one line ``sb3-span-X: error: ...`` and exit 2.

The table runs each script's ``main`` in this process (what the console script calls), so it is fast; the
console scripts themselves, Ctrl-C and ``-optimize`` are run as subprocesses below.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "zoo" / "trained_agents"
PLANNED = ROOT / "docs" / "planner_results" / "SpanHourglass-v0" / "gap01.json"
GROUND = {"vertices": [[0, 0], [4, 0], [4, 1], [0, 1]], "support": "ground"}


def _files(tmp: Path) -> dict[str, str]:
    """Bad files of every kind the table refers to as {name}."""
    (tmp / "empty.zip").write_bytes(b"")
    good = SHIPPED / "sacd" / "Span-v0_1" / "Span-v0.zip"
    data = bytearray(good.read_bytes())
    (tmp / "truncated.zip").write_bytes(bytes(data[: len(data) // 2]))
    with zipfile.ZipFile(good) as z:  # same size, one stored byte flipped: only the checksum can tell
        info = z.getinfo("policy.pth")
    at = info.header_offset + 30 + len(info.filename) + len(info.extra) + 10
    data[at] ^= 0xFF
    (tmp / "corrupted.zip").write_bytes(bytes(data))
    with zipfile.ZipFile(tmp / "notamodel.zip", "w") as z:
        z.writestr("hello.txt", "hi")
    for name, folder in (("empty_run", "empty.zip"), ("corrupted_run", "corrupted.zip")):
        run = tmp / name / "sacd" / "Span-v0_1"
        run.mkdir(parents=True)
        (run / "Span-v0.zip").write_bytes((tmp / folder).read_bytes())
    (tmp / "noentry.yml").write_text("CartPole-v1:\n  policy: MlpPolicy\n  n_timesteps: 100\n")
    (tmp / "misspelt.yml").write_text("Span-v0:\n  policy: MultiInputPolicy\n  n_timesteps: 100\n  bach_size: 32\n")
    (tmp / "badvalue.yml").write_text("Span-v0:\n  policy: MultiInputPolicy\n  n_timesteps: 100\n  gamma: 2\n")
    (tmp / "broken.yml").write_text("Span-v0: [unclosed\n")
    (tmp / "badjson.json").write_text('{"blocks": [')
    overlap = {"blocks": [GROUND, {"vertices": [[1, 0.5], [2, 0.5], [2, 2], [1, 2]], "support": "free"}]}
    (tmp / "overlap.json").write_text(json.dumps(overlap))
    huge = {"blocks": [GROUND, {"vertices": [[1, 1], [1e300, 1], [1e300, 2], [1, 2]], "support": "free"}]}
    (tmp / "huge.json").write_text(json.dumps(huge))
    (tmp / "badmu.json").write_text(json.dumps({"mu": -1, "blocks": [GROUND]}))
    (tmp / "misspelt.json").write_text(json.dumps({"blocks": [{**GROUND, "support": "free", "suport": "ground"}]}))
    (tmp / "emptylist.json").write_text("[]")
    (tmp / "latin1.json").write_bytes('{"blocks": "caf\u00e9"}'.encode("latin-1"))
    (tmp / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (tmp / "toomany.json").write_text(json.dumps({"blocks": [GROUND] * 2001}))
    (tmp / "adir").mkdir()
    import gymnasium as gym
    from sb3_contrib import MaskablePPO  # another algorithm's model, where a SACD one is expected

    import sb3_span  # noqa: F401  (registers the env ids)

    other = tmp / "otheralgo_run" / "sacd" / "Span-v0_1"
    (other / "Span-v0").mkdir(parents=True)
    MaskablePPO("MultiInputPolicy", gym.make("Span-v0"), n_steps=32, batch_size=32).save(other / "Span-v0.zip")
    (tmp / "otheralgo.zip").write_bytes((other / "Span-v0.zip").read_bytes())
    (tmp / "afile").write_text("a file where a folder is asked for\n")
    (tmp / "latin1.yml").write_bytes("Span-v0:\n  policy: caf\u00e9\n".encode("latin-1"))
    return {p.name.replace(".", "_"): str(p) for p in tmp.iterdir()} | {"shipped": str(SHIPPED), "planned": str(PLANNED)}


ENJOY = ["-f", "{shipped}", "--env", "Span-v0", "--exp-id", "1", "--no-render"]
CASES = [
    # sb3-span-train
    ("train", ["--env", "Span-v9"], "--env 'Span-v9' is not a registered environment id; did you mean Span-v0"),
    ("train", ["--algo", "sacx"], "--algo 'sacx' is unknown; allowed:"),
    ("train", ["--env", "CartPole-v1"], "has no entry for 'CartPole-v1' (nor 'default')"),
    ("train", ["--env", "Span-v0", "-n", "-5"], "-n -5 must be an integer >= 1"),
    ("train", ["--env", "Span-v0", "-n", "0"], "-n 0 must be an integer >= 1"),
    ("train", ["--env", "Span-v0", "--num-threads", "0"], "--num-threads 0 is not allowed; allowed: -1 (torch's default)"),
    ("train", ["--env", "Span-v0", "--num-threads", "-4"], "--num-threads -4 is not allowed"),
    ("train", ["--env", "Span-v0", "--env-kwargs", "foo:1"], "--env-kwargs for Span-v0: unknown keyword arguments ['foo']"),
    ("train", ["--env", "Span-v0", "--env-kwargs", "n_cols:15.7"], "n_cols=15.7 is not allowed"),
    ("train", ["--env", "Span-v0", "--env-kwargs", "gap_range:(1,"], "the value '(1,' is not a Python expression"),
    ("train", ["--env", "Span-v0", "--env-kwargs", "gap_range"], "--env-kwargs 'gap_range': expected KEY:VALUE"),
    (
        "train",
        ["--env", "Span-v0", "-params", "lerning_rate:0.1"],
        "-params: unknown hyperparameter(s) ['lerning_rate'] for SACD",
    ),
    ("train", ["--env", "Span-v0", "-i", "missing.zip"], "-i 'missing.zip': no such file"),
    ("train", ["--env", "Span-v0", "-i", "{empty_zip}"], "is not a model .zip file"),
    ("train", ["--env", "Span-v0", "-i", "{truncated_zip}"], "is not a model .zip file"),
    ("train", ["--env", "Span-v0", "-i", "{corrupted_zip}"], "is damaged"),
    ("train", ["--env", "Span-v0", "-i", "{notamodel_zip}"], "not a saved SB3 model"),
    (
        "train",
        ["--env", "Span-v0", "-i", "{otheralgo_zip}"],
        "was saved with policy MaskableMultiInputActorCriticPolicy "
        "(sb3_contrib.common.maskable.policies), not a SACD policy (SACDPolicy): give the --algo it was trained with",
    ),
    ("train", ["--env", "Span-v0", "-conf", "missing.yml"], "-conf 'missing.yml': no such file"),
    ("train", ["--env", "Span-v0", "-conf", "{noentry_yml}"], "has no entry for 'Span-v0'"),
    ("train", ["--env", "Span-v0", "-conf", "{misspelt_yml}"], "unknown hyperparameter(s) ['bach_size'] for SACD"),
    ("train", ["--env", "Span-v0", "-conf", "{broken_yml}"], "is not valid YAML"),
    (
        "train",
        ["--env", "Span-v0", "-conf", "{badvalue_yml}"],
        "(Span-v0): gamma=2 is not allowed; allowed: a number in (0, 1]",
    ),
    ("train", ["--env", "Span-v0", "-conf", "{adir}"], "is a folder; give a YAML hyperparameter file (.yml)"),
    ("train", ["--env", "Span-v0", "-conf", "no.such.module"], "no such file, and no importable Python module"),
    ("train", ["--env", "Span-v0", "-conf", "{latin1_yml}"], "is not UTF-8 text (invalid continuation byte at byte"),
    ("train", ["--marl", "independent", "--env-kwargs", "n_cols:("], "is not a Python expression"),
    ("train", ["--marl", "independent", "-n", "-5"], "-n -5 must be an integer >= 1"),
    ("train", ["--marl", "independent", "--num-threads", "two"], "argument --num-threads: invalid int value: 'two'"),
    ("train", ["--marl", "independent", "-params", "lerning_rate:1"], "unknown hyperparameter(s) ['lerning_rate']"),
    ("train", ["--marl", "independent", "--env-kwargs", "foo:1"], "unknown keyword arguments ['foo']"),
    # sb3-span-enjoy
    ("enjoy", ["--env", "Spam-v0"], "--env 'Spam-v0' is not a registered environment id"),
    ("enjoy", ["-f", "{empty_run}", "--env", "Span-v0"], "is not a model .zip file (empty, truncated or another format)"),
    ("enjoy", ["-f", "{corrupted_run}", "--env", "Span-v0"], "is damaged"),
    ("enjoy", ["-f", "nowhere", "--env", "Span-v0"], "no trained sacd agent for Span-v0 in 'nowhere'"),
    ("enjoy", ["-f", "{otheralgo_run}", "--env", "Span-v0"], "not a SACD policy (SACDPolicy): give the --algo"),
    ("enjoy", [*ENJOY, "--first-action", "99999"], "--first-action 99999 is outside the action space; allowed: 0..1847"),
    ("enjoy", [*ENJOY, "--env-kwargs", "foo:1"], "unknown keyword arguments ['foo']"),
    ("enjoy", [*ENJOY, "--env-kwargs", "n_cols:("], "is not a Python expression"),
    ("enjoy", [*ENJOY, "--env-kwargs", "n_cols:20", "gap_range:(1,5)"], "reads a grid of fixed size; allowed: the env kwargs"),
    ("enjoy", [*ENJOY, "--gaps", "40"], "--gaps [40]: the grid of Span-v0 holds gaps 1..13"),
    ("enjoy", [*ENJOY, "-n", "0"], "-n 0: must be >= 1"),
    ("enjoy", [*ENJOY, "--episodes-per-gap", "0"], "--episodes-per-gap 0: must be >= 1"),
    ("enjoy", [*ENJOY, "--out", "{afile}/sub"], "lies below the file"),
    # sb3-span-check
    ("check", ["missing.json"], "cannot read 'missing.json'"),
    ("check", ["{badjson_json}"], "is not valid JSON"),
    ("check", ["{overlap_json}"], "blocks 0 and 1 overlap"),
    ("check", ["{huge_json}"], "a vertex coordinate is 1e+300; allowed: |x|, |y| <= 1e+06"),
    ("check", ["check", "{badmu_json}"], "mu=-1 is not allowed"),
    ("check", ["{misspelt_json}"], "block 0: unknown keys ['suport']; allowed: ['vertices', 'support', 'mass',"),
    ("check", ["{emptylist_json}"], "holds an empty list; give one structure object or a list of them"),
    ("check", ["{latin1_json}"], "is not UTF-8 text (invalid continuation byte at byte 15)"),
    ("check", ["{deep_json}"], "nests JSON too deeply to be a structure"),
    ("check", ["{toomany_json}"], "the structure has 2001 blocks; allowed: at most 2000"),
    ("check", ["{adir}"], "is a directory; give a JSON file"),
    # sb3-span-plot
    ("plot", ["--ema", "1.5"], "--ema 1.5 is not allowed; allowed: a weight in (0, 1)"),
    ("plot", ["--ema", "0"], "--ema 0.0 is not allowed"),
    ("plot", ["--exp-ids", "0"], "run ids are integers >= 1"),
    ("plot", ["--env", "Spam-v0"], "Spam"),
    ("plot", ["-o", "x.xyz"], "-o 'x.xyz': unknown extension '.xyz'; allowed: .png, .pdf, .svg"),
    ("plot", ["-o", "{afile}/x.png"], "lies below the file"),
    ("plot", ["-o", "{adir}"], "unknown extension '(none)'"),
    # sb3-span-plan
    ("plan", ["--gaps", "50"], "gap 50 does not fit Span-v0's grid of 15 columns; allowed: 1..13"),
    ("plan", ["--gaps", "1", "--time-limit", "-1"], "time_limit=-1.0 is not allowed; allowed: a finite number of seconds > 0"),
    ("plan", ["--gaps", "1", "--time-limit", "inf"], "time_limit=inf is not allowed; allowed: a finite number"),
    ("plan", ["--gaps", "1", "--env", "Spam"], "unknown env id 'Spam'"),
    ("plan", ["--gaps", "1", "--max-blocks", "0"], "--max-blocks 0 must be >= 1"),
    ("plan", ["--gaps", "1", "--dpi", "100000"], "--dpi 100000 is not allowed; allowed: 10..1000"),
    ("plan", ["--gaps", "1", "--out", "{afile}/sub"], "--out '{afile}/sub' lies below the file '{afile}'"),
    # sb3-span-experiment
    ("experiment", ["exp3"], "invalid choice: 'exp3'"),
    ("experiment", ["exp1", "--seeds", "-1", "--report-only"], "--seeds -1 is not allowed; allowed: distinct integers >= 0"),
    ("experiment", ["exp1", "--seeds", "0", "0", "--report-only"], "--seeds 0 0 is not allowed"),
    ("experiment", ["exp1", "--jobs", "0"], "--jobs 0 is not allowed; allowed: an integer >= 1"),
    ("experiment", ["exp1", "--agents", "nowhere", "--report-only"], "--agents: nowhere is not a trained-agents folder"),
    (
        "experiment",
        ["exp1", "--ray", "local", "--export-agents", "x"],
        "--ray trains: not with --report-only or --export-agents",
    ),
    ("experiment", ["exp1", "--ray", "local", "--report-only"], "--ray trains: not with --report-only or --export-agents"),
    (
        "experiment",
        ["exp1", "--ray", "127.0.0.1:1", "--setups", "sacd", "-n", "10"],
        "--ray 127.0.0.1:1: nothing accepts connections at 127.0.0.1:1",
    ),
    (
        "experiment",
        ["exp1", "--ray", "nonsense", "--setups", "sacd", "-n", "10"],
        "--ray 'nonsense' is not allowed; allowed: local, auto, HOST:PORT or ray://HOST:PORT",
    ),
    ("experiment", ["exp1", "--fabricate", "sacd", "--train-only"], "--fabricate builds the designs of the report"),
    ("experiment", ["exp1", "--report-only", "--out", "{afile}/sub"], "lies below the file"),
    ("experiment", ["exp1", "--export-agents", "{afile}"], "--export-agents '{afile}' is a file; give a folder path"),
    (
        "experiment",
        ["exp2", "--setups", "sacd", "--fabricate", "sacd_demos", "--report-only"],
        "--fabricate sacd_demos: only setups of this report (sacd)",
    ),
    # sb3-span-fabricate
    ("fabricate", ["missing.json"], "structure file 'missing.json' does not exist"),
    ("fabricate", ["{badjson_json}"], "is not valid JSON"),
    ("fabricate", ["{planned}", "--scale", "-1"], "scale = -1.0 is not allowed"),
    ("fabricate", ["{planned}", "--arm-y", "2"], "arm_y = 2.0 is not allowed: it must be in [0.3, 1.5] m"),
    ("fabricate", ["{planned}", "--planner", "foo"], "planner 'foo' is not allowed"),
    ("fabricate", ["{planned}", "--plan-checks", "0"], "plan_checks = 0 is not allowed: it must be an integer >= 1"),
    ("fabricate", ["{planned}", "--size", "10"], "--size '10' is not allowed"),
    ("fabricate", ["{planned}", "--frame-every", "-1"], "--frame-every -1 is not allowed"),
    ("fabricate", ["{planned}", "--density", "0"], "density = 0.0 is not allowed: it must be a positive density in kg/m^3"),
    ("fabricate", ["{planned}", "--settle", "-1"], "settle_s = -1.0 is not allowed: it must be >= 0"),
    ("fabricate", ["{planned}", "--speed", "0"], "joint_speed = 0.0 is not allowed: it must be > 0"),
    ("fabricate", ["{planned}", "--gif", "x.png"], "--gif 'x.png': unknown extension '.png'; allowed: .gif"),
    ("fabricate", ["{planned}", "--repeats", "0"], "--repeats 0 is not allowed; allowed: an integer >= 1"),
    ("fabricate", ["{planned}", "--seed", "-3"], "--seed -3 is not allowed; allowed: an integer >= 0"),
    ("fabricate", ["{planned}", "--frames", "{afile}"], "is a file; give a folder path"),
    ("fabricate", ["{planned}", "--report", "{adir}"], "is a folder; give a file path"),
]
MAINS = {
    "train": "sb3_span.zoo.train",
    "enjoy": "sb3_span.zoo.enjoy",
    "check": "sb3_span.envs.stability_cli",
    "plot": "sb3_span.zoo.plot",
    "plan": "sb3_span.envs.planner_cli",
    "experiment": "sb3_span.zoo.experiments",
    "fabricate": "sb3_span.envs.fabrication.cli",
}


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    return _files(tmp_path_factory.mktemp("bad"))


@pytest.mark.parametrize("script,argv,message", CASES, ids=[f"{s}:{' '.join(a)}" for s, a, _ in CASES])
def test_console_scripts_refuse_bad_input_in_one_line(script, argv, message, bad_files, capsys, tmp_path, monkeypatch):
    import importlib

    monkeypatch.chdir(tmp_path)  # nothing a refused command might write lands in the checkout
    main = importlib.import_module(MAINS[script]).main
    try:
        rc = main([a.format(**bad_files) for a in argv])
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2, err
    assert message.format(**bad_files) in err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"sb3-span-{script}: error: "), last
    assert not list(tmp_path.rglob("*.zip")) and not (tmp_path / "logs").exists()  # no run started


def _script(name: str) -> str:
    return str(Path(sys.executable).parent / f"sb3-span-{name}")


def test_the_documented_check_form_works_as_a_console_script(tmp_path):
    for argv in ([str(PLANNED)], ["check", str(PLANNED), "--margin"]):
        out = subprocess.run([_script("check"), *argv], capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert json.loads(out.stdout.splitlines()[0])["stable"] is True
    out = subprocess.run(
        [_script("train"), "--env", "Span-v0", "-n", "-5"], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert out.returncode == 2 and out.stderr.strip() == (
        "sb3-span-train: error: -n -5 must be an integer >= 1 (number of training steps)"
    )


def test_ctrl_c_saves_the_run_and_exits_130_and_minus_i_continues(tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [
        _script("train"),
        "--env",
        "Span-Easy-v0",
        "-n",
        "100000",
        "-f",
        "logs",
        "--eval-freq",
        "-1",
        "--save-freq",
        "200",
        "-params",
        "learning_starts:50",
        "batch_size:16",
        "buffer_size:2000",
    ]
    # a small replay buffer: SB3 pickles the whole preallocated buffer at every checkpoint (660 MB at the
    # default 100,000 for this grid), which made the save after Ctrl-C take minutes on a loaded machine
    # SIGINT back to its default in the child: a runner that started the tests in the background (SIGINT
    # ignored, as a non-interactive shell does) would pass the ignore on, and Python keeps an inherited ignore
    proc = subprocess.Popen(
        cmd,
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    run = tmp_path / "logs" / "sacd" / "Span-Easy-v0_1"
    deadline = time.time() + 240
    while not (run / "rl_model_400_steps.zip").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.5)
    assert proc.poll() is None, proc.stderr.read()[-3000:]
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=240)
    assert proc.returncode == 130, err[-3000:]
    assert "sb3-span-train: interrupted at" in err and "continue it with -i" in err
    assert (run / "Span-Easy-v0.zip").exists()  # saved as rl-zoo does
    newest = max(run.glob("rl_model_*_steps.zip"), key=lambda p: int(p.stem.split("_")[2]))
    steps = int(newest.stem.split("_")[2])
    assert (run / f"rl_model_replay_buffer_{steps}_steps.pkl").exists()
    out = subprocess.run(
        [
            _script("train"),
            "--env",
            "Span-Easy-v0",
            "-n",
            "100",
            "-f",
            "logs",
            "--eval-freq",
            "-1",
            "-i",
            str(newest),
            "-params",
            "learning_starts:50",
            "batch_size:16",
            "buffer_size:2000",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    from stable_baselines3.common.save_util import load_from_zip_file

    data, _, _ = load_from_zip_file(tmp_path / "logs" / "sacd" / "Span-Easy-v0_2" / "Span-Easy-v0.zip")
    assert data["num_timesteps"] == steps + 100  # -i kept the checkpoint's step count


#: one bad value per value-checked hyperparameter, with the allowed domain the message must name
BAD_VALUES = [
    ("n_timesteps", "0", "a number >= 1"),
    ("n_envs", "0", "an integer >= 1"),
    ("buffer_size", "-5", "an integer >= 1"),
    ("batch_size", "0", "an integer >= 1"),
    ("n_steps", "2.5", "an integer >= 1"),
    ("n_epochs", "0", "an integer >= 1"),
    ("learning_starts", "-1", "an integer >= 0"),
    ("gradient_steps", "0", "an integer >= 1, or -1"),
    ("target_update_interval", "0", "an integer >= 1"),
    ("learning_rate", "-1", "a number > 0 or 'lin_<x>'"),
    ("learning_rate", "'lin_-0.1'", "a number > 0 or 'lin_<x>'"),
    ("clip_range", "0", "a number > 0"),
    ("gamma", "2", "a number in (0, 1]"),
    ("gamma", "0", "a number in (0, 1]"),
    ("gae_lambda", "1.5", "a number in (0, 1]"),
    ("tau", "0", "a number in (0, 1]"),
    ("max_grad_norm", "0", "a number > 0"),
    ("vf_coef", "-1", "a number >= 0"),
    ("ent_coef", "'auto_-1'", "a number >= 0, 'auto' or 'auto_<x>'"),
    ("ent_coef", "1j", "a number >= 0"),
    ("target_entropy", "'auto_x'", "a number, 'auto' or 'auto_<x>'"),
    ("train_freq", "0", "an integer >= 1 or [n,"),
    ("train_freq", "(4,'minute')", "an integer >= 1 or [n, 'step' | 'episode']"),
    ("batch_size", "True", "an integer >= 1"),
    ("gamma", "float('nan')", "a number in (0, 1]"),
]


@pytest.mark.parametrize("key,value,allowed", BAD_VALUES, ids=[f"{k}:{v}" for k, v, _ in BAD_VALUES])
def test_hyperparameter_values_are_checked_before_a_run_starts(key, value, allowed):
    import rl_zoo3

    from sb3_span.zoo.algos import register
    from sb3_span.zoo.cli_checks import VALUE_RULES, UsageError, check_hyperparam_values, parse_store_dict

    register()
    assert key in VALUE_RULES
    algo = rl_zoo3.ALGOS["ppo_mask" if key in ("n_steps", "n_epochs", "clip_range", "gae_lambda", "vf_coef") else "sacd"]
    with pytest.raises(UsageError, match="is not allowed; allowed: " + re.escape(allowed)):
        check_hyperparam_values(algo, parse_store_dict("-params", [f"{key}:{value}"]), "-params")


def test_every_shipped_hyperparameter_file_passes_the_value_checks():
    import rl_zoo3
    import yaml

    from sb3_span.zoo.algos import HYPERPARAMS_DIR, register
    from sb3_span.zoo.cli_checks import check_hyperparam_values

    register()
    for path in sorted(p for p in HYPERPARAMS_DIR.glob("*.yml") if p.stem != "distil"):  # distil: --marl's file
        algo = {"a2c_mask": "a2c_mask", "ppo_mask": "ppo_mask"}.get(path.stem, "sacd")
        for env_id, entry in yaml.safe_load(path.read_text()).items():
            check_hyperparam_values(rl_zoo3.ALGOS[algo], entry, f"{path.name} ({env_id})")


@pytest.mark.parametrize(
    "params,message",
    [
        (["buffer_size:-5"], "-params: buffer_size=-5 is not allowed; allowed: an integer >= 1"),
        (["policy:'NopePolicy'"], "-params: policy='NopePolicy' is not a policy of SACD; allowed: CnnPolicy, MlpPolicy"),
    ],
)
def test_train_refuses_bad_hyperparameter_values_in_one_line(params, message, capsys, tmp_path, monkeypatch):
    from sb3_span.zoo.train import main

    monkeypatch.chdir(tmp_path)
    assert main(["--algo", "sacd", "--env", "Span-Easy-v0", "-n", "100", "-params", *params]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"sb3-span-train: error: {message}" or message in err.strip().splitlines()[-1], err
    assert not (tmp_path / "logs").exists()


def test_the_error_boundary_turns_user_errors_into_one_line_and_keeps_bugs_tracebacks(tmp_path, capsys):
    import numpy as np

    from sb3_span.envs.cli_errors import error_boundary

    def failing(exc_factory):
        @error_boundary("sb3-span-x")
        def main() -> int:
            exc_factory()
            return 0

        return main

    from sb3_span.envs.task import SpanTask

    cases = [  # a ValueError raised by the project's own code is a message to the user
        (lambda: SpanTask(mu=-1), "sb3-span-x: error: mu=-1 is not allowed"),
        (
            lambda: open(tmp_path / "missing.json"),
            f"sb3-span-x: error: {tmp_path / 'missing.json'}: no such file or directory",
        ),
        (
            lambda: (tmp_path / "bad.txt").write_bytes(b"caf\xe9") and (tmp_path / "bad.txt").read_text(encoding="utf-8"),
            "sb3-span-x: error: the input is not UTF-8 text (unexpected end of data at byte 3)",
        ),
        (lambda: json.loads('{"a": '), "sb3-span-x: error: not valid JSON: Expecting value (line 1, column 7)"),
        (lambda: __import__("yaml").safe_load("a: [unclosed"), "sb3-span-x: error: not valid YAML: "),
        (lambda: (_ for _ in ()).throw(MemoryError()), "sb3-span-x: error: out of memory"),
    ]
    for factory, line in cases:
        assert failing(factory)() == 2
        err = capsys.readouterr().err
        assert err.startswith(line) and len(err.strip().splitlines()) == 1, err
    # a ValueError from inside a library (numpy here) is a bug of ours: it keeps its traceback
    with pytest.raises(ValueError, match="could not be broadcast"):
        failing(lambda: np.zeros(2) + np.zeros(3))()
    with pytest.raises(KeyError):
        failing(lambda: {}["x"])()
