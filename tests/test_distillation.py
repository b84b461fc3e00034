"""Decentralised arms distilled from a centralised teacher (``--marl distil``, sb3_span.marl.distillation)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from sb3_span import SACD
from sb3_span.common.masking import masked_action
from sb3_span.envs import span_parallel_v0
from sb3_span.marl import CentralisedTeacher, TeacherDistillation
from sb3_span.marl.independent import AgentSpaceEnv

REPO = Path(__file__).resolve().parents[1]
AGENTS = REPO / "zoo" / "trained_agents"
TEACHER = AGENTS / "sacd" / "Span-v0_5" / "Span-v0.zip"  # exp1/sacd_100k/seed1, shipped: bridges gaps 1-5 greedily
EXP2_AGENT = AGENTS / "sacd" / "SpanHourglass-v0_1" / "SpanHourglass-v0.zip"
EXP1 = {"gap_range": (1, 5), "categories": {"easy": (1, 2), "hard": (3, 5)}}


def run(module, *args, cwd, timeout=600):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", module, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )


@pytest.fixture(scope="module")
def teacher():
    return SACD.load(TEACHER, device="cpu")


def test_turn_arm_is_the_acting_arm_while_arms_alternate():
    env = gym.make("Span-v0")
    rng = np.random.default_rng(0)
    checked = 0
    for episode in range(20):
        obs, _ = env.reset(seed=episode)
        done = False
        while not done:
            task = env.unwrapped.task
            assert task.turn_arm == task.acting_arm
            checked += 1
            obs, _, terminated, truncated, _ = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
            done = terminated or truncated
    assert checked > 40


def test_turn_arm_is_read_off_the_state_when_arms_do_not_alternate():
    env = span_parallel_v0.parallel_env(gap_range=(5, 5))
    obs, _ = env.reset(seed=0)
    task, keep = env.task, env.keep_holding
    first = lambda agent: int(np.flatnonzero(obs[agent]["action_mask"][:-1])[0])  # noqa: E731
    assert task.turn_arm == 0  # nobody holds anything yet
    obs, *_ = env.step({"arm_0": first("arm_0"), "arm_1": keep})
    assert task.asm.held == {0: task.last_piece} and task.turn_arm == 1
    obs, *_ = env.step({"arm_0": first("arm_0"), "arm_1": keep})  # arm 0 again: it still holds the newest block
    assert task.turn_arm == 1 and task.acting_arm == 0  # the step count says otherwise


def test_teacher_labels_replay_the_centralised_episode(teacher):
    """Under its labels the parallel env builds exactly what the teacher builds in the Gymnasium env."""
    central = gym.make("Span-v0", **EXP1)
    parallel = span_parallel_v0.parallel_env(**EXP1)
    labeller = CentralisedTeacher(teacher, parallel.task.n_sub)
    for gap in (3, 5):
        obs, _ = central.reset(options={"gap": gap})
        parallel.reset(options={"gap": gap})
        done = False
        while not done:
            arm = central.unwrapped.task.acting_arm
            action = masked_action(teacher, obs)
            labels = labeller.actions(parallel)
            assert labels == {f"arm_{arm}": action - arm * parallel.task.n_sub, f"arm_{1 - arm}": parallel.keep_holding}
            obs, _, terminated, truncated, info = central.step(action)
            _, _, _, _, infos = parallel.step(labels)
            done = terminated or truncated
        assert info["termination"] == infos["arm_0"]["termination"] == "success"
        assert central.unwrapped.export_structure() == parallel.export_structure()


def test_a_teacher_of_another_task_is_refused():
    env = span_parallel_v0.parallel_env(**EXP1)
    with pytest.raises(ValueError, match=r"the teacher has \d+ actions; a centralised model of this task has 2 \* 924"):
        CentralisedTeacher(SACD.load(EXP2_AGENT, device="cpu"), env.task.n_sub)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"steps_per_iteration": 0}, "steps_per_iteration=0 must be an integer >= 1"),
        ({"batch_size": 2.5}, "batch_size=2.5 must be an integer >= 1"),
        ({"beta_decay": 1.5}, r"beta_decay=1.5 must lie in \[0, 1\]"),
        ({"random_placement": -0.1}, r"random_placement=-0.1 must lie in \[0, 1\]"),
        ({"learning_rate": 0}, "learning_rate=0 must be > 0"),
        ({"teacher_sampling": "no"}, "teacher_sampling='no' must be True or False"),
    ],
)
def test_bad_distillation_settings_are_refused(teacher, kwargs, message):
    env = span_parallel_v0.parallel_env(**EXP1)
    student = SACD(
        "MultiInputPolicy",
        AgentSpaceEnv(env.observation_space("arm_0"), env.action_space("arm_0")),
        buffer_size=1,
        device="cpu",
    )
    with pytest.raises(ValueError, match=message):
        TeacherDistillation(env, student, CentralisedTeacher(teacher, env.task.n_sub), **kwargs)


def test_distil_cli_learns_the_teachers_hand_overs_and_enjoy_replays_them(tmp_path):
    """A student from scratch, 1,500 joint steps: each arm alone, from its own observation, bridges every gap
    the teacher bridges (1-3), and the greedy evaluation of every iteration is saved."""
    out = run(
        "sb3_span.zoo.train",
        "--marl",
        "distil",
        "--teacher",
        TEACHER,
        "-n",
        1500,
        "-f",
        "logs",
        "-tb",
        "",
        "--env-kwargs",
        "gap_range:(1,3)",
        "-params",
        "steps_per_iteration:500",
        "gradient_steps:150",
        "--verbose",
        0,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    run_dir = tmp_path / "logs" / "sacd" / "span_parallel_v0_1"
    manifest = json.loads((run_dir / "marl.json").read_text())
    assert manifest["mode"] == "distil" and manifest["teacher"] == str(TEACHER) and manifest["num_timesteps"] == 1500
    evaluations = json.loads((run_dir / "evaluations.json").read_text())
    assert [e["steps"] for e in evaluations] == [500, 1000, 1500] and [e["beta"] for e in evaluations] == [1.0, 0.5, 0.25]
    assert evaluations[-1]["success"] == {"1": True, "2": True, "3": True}
    episodes = json.loads((run_dir / "episodes.json").read_text())
    assert episodes and episodes[-1]["steps"] <= 1500
    out = run("sb3_span.zoo.enjoy", "--algo", "sacd", "--env", "span_parallel_v0", "-f", "logs", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "success per gap: 1: 1/1, 2: 1/1, 3: 1/1" in out.stdout
    replay = tmp_path / "out" / "enjoy" / "sacd" / run_dir.name
    assert (replay / "gap03_ep0.gif").exists() and (replay / "gap03_ep0.png").exists()
    out = run(
        "sb3_span.zoo.plot", "--algo", "sacd", "--env", "span_parallel_v0", "-f", "logs", "-o", "curves.png", cwd=tmp_path
    )
    assert out.returncode == 0 and (tmp_path / "curves.png").stat().st_size > 10_000, out.stderr[-2000:]


@pytest.mark.parametrize(
    "args,message",
    [
        (["--marl", "distil"], "--marl distil needs --teacher MODEL.zip"),
        (["--marl", "distil", "--teacher", "nowhere.zip"], "--teacher 'nowhere.zip': no such file"),
        (["--marl", "distil", "--teacher", EXP2_AGENT], "its observations Box(0, 1, (22, 20, 30), uint8) are not this task's"),
        (
            ["--marl", "distil", "--teacher", TEACHER, "-params", "beta:0.5"],
            "unknown hyperparameter(s) ['beta'] for --marl distil",
        ),
        (
            ["--marl", "distil", "--teacher", TEACHER, "-params", "init_from_teacher:1"],
            "init_from_teacher=1 must be True or False",
        ),
        (
            ["--marl", "distil", "--teacher", TEACHER, "--algo", "ppo_mask"],
            "--algo 'ppo_mask' with --marl distil; allowed: sacd",
        ),
        (["--marl", "independent", "--teacher", TEACHER], "--teacher is for --marl distil only, not --marl independent"),
    ],
)
def test_distil_cli_errors_name_the_bad_value(tmp_path, args, message):
    out = run("sb3_span.zoo.train", *args, "-f", "logs", cwd=tmp_path, timeout=180)
    assert out.returncode == 2 and message in out.stderr, out.stderr[-2000:]
    assert "Traceback" not in out.stderr and not (tmp_path / "logs").exists()
