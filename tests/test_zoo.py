"""The rl-zoo layer, through its console entry points in subprocesses (as users run it)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from sb3_span.algorithms import ALGORITHMS
from sb3_span.envs import ENV_IDS

ZOO = Path(__file__).resolve().parents[1] / "zoo" / "hyperparams"


def run(module, *args, cwd, timeout=600, omp_threads=1):
    env = {**os.environ, "OMP_NUM_THREADS": str(omp_threads), "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", module, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )


def test_every_hyperparameter_file_has_every_env_id():
    for algo in ALGORITHMS:  # the one table: a new algorithm needs its file
        data = yaml.safe_load((ZOO / f"{algo}.yml").read_text())
        assert set(ENV_IDS) <= set(data), algo
        for env_id, entry in data.items():
            assert {"n_timesteps", "policy"} <= set(entry), (algo, env_id)


HYPERPARAM_ENTRIES = [
    (f.name, env_id)
    for f in sorted(ZOO.glob("*.yml"))
    for env_id in yaml.safe_load(f.read_text())
    if env_id != "span_parallel_v0"
]


@pytest.mark.parametrize("file,env_id", HYPERPARAM_ENTRIES, ids=[f"{f}:{e}" for f, e in HYPERPARAM_ENTRIES])
def test_every_hyperparameter_entry_builds_its_model(file, env_id):
    """Every key is one the algorithm or rl-zoo takes, and the entry builds a model on its env (a misspelt key
    would otherwise surface only when a run starts)."""
    import gymnasium as gym
    import rl_zoo3.exp_manager

    from sb3_span.zoo.algos import algorithm_classes, register
    from sb3_span.zoo.cli_checks import ZOO_KEYS, check_hyperparam_keys

    register()
    algo = "sacd" if "sacd" in file else file[: -len(".yml")]
    cls = algorithm_classes()[algo]
    entry = yaml.load((ZOO / file).read_text(), Loader=yaml.UnsafeLoader)[env_id]
    check_hyperparam_keys(cls, entry, f"{file}:{env_id}")
    kwargs = {k: v for k, v in entry.items() if k not in ZOO_KEYS or k == "policy"}
    if isinstance(kwargs.get("policy_kwargs"), str):  # evaluated in rl-zoo's namespace, as rl-zoo does
        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"], vars(rl_zoo3.exp_manager))
    if "buffer_size" in kwargs:
        kwargs["buffer_size"] = 100  # the model is only built here: no GB-sized replay buffer
    env = gym.make(env_id, **(entry.get("env_kwargs") or {}))
    model = cls(env=env, **kwargs)
    assert model.action_space == env.action_space


def test_train_enjoy_plot_ppo_mask(tmp_path):
    out = run(
        "sb3_span.zoo.train",
        "--algo",
        "ppo_mask",
        "--env",
        "Span-Easy-v0",
        "-n",
        512,
        "--seed",
        0,
        "-f",
        "logs",
        "--eval-freq",
        256,
        "--eval-episodes",
        2,
        "--save-freq",
        256,
        "-params",
        "n_steps:64",
        "batch_size:64",
        "callback:[{'sb3_span.common.callbacks.SpanMetricsCallback': dict(image_freq=32, eval_freq=64)}]",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    run_dir = tmp_path / "logs" / "ppo_mask" / "Span-Easy-v0_1"
    assert (run_dir / "Span-Easy-v0.zip").exists() and (run_dir / "best_model.zip").exists()
    assert list(run_dir.glob("rl_model_*_steps.zip"))
    assert (run_dir / "Span-Easy-v0" / "config.yml").exists()
    events = list((tmp_path / "tensorboard" / "Span-Easy-v0").rglob("events.out.tfevents.*"))
    assert events, "TensorBoard logs go to tensorboard/ by default"
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(events[0].parent)).Reload()
    assert any(tag.startswith("span/success_rate_") for tag in acc.Tags()["scalars"])
    assert "rollout/ep_rew_mean" in acc.Tags()["scalars"]  # SB3's standard keys stay
    assert "eval/greedy_success_easy" in acc.Tags()["scalars"]
    assert "span/last_structure" in acc.Tags()["images"]  # a picture of the last finished structure

    out = run(
        "sb3_span.zoo.enjoy",
        "--algo",
        "ppo_mask",
        "--env",
        "Span-Easy-v0",
        "-f",
        "logs",
        "--load-best",
        "--first-action",
        first_legal_action(),
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "success per gap: 1:" in out.stdout and "warning" not in out.stderr
    enjoy_dir = tmp_path / "out" / "enjoy" / "ppo_mask" / "Span-Easy-v0_1"  # not into the run folder
    assert not (run_dir / "enjoy").exists()
    results = json.loads((enjoy_dir / "results.json").read_text())
    assert [r["gap"] for r in results] == [1, 2]
    assert (enjoy_dir / "gap01_ep0.png").exists() and (enjoy_dir / "gap01_ep0.gif").exists()
    structure = json.loads((enjoy_dir / "gap01_ep0.json").read_text())
    assert structure["blocks"] and structure["gap"] == 1

    # a question outside training is answered, with one warning line that names it
    out = run(
        "sb3_span.zoo.enjoy",
        "--algo",
        "ppo_mask",
        "--env",
        "Span-Easy-v0",
        "-f",
        "logs",
        "--gaps",
        3,
        "--env-kwargs",
        "gap_range:(1,5)",
        "--no-render",
        "--out",
        "asked",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stderr.strip().splitlines() == [
        "sb3-span-enjoy: warning: outside the agent's training: gaps [3] (trained on gaps 1-2); "
        "gap_range=(1, 5) (trained with (1, 2))"
    ]

    out = run("sb3_span.zoo.plot", "--algo", "ppo_mask", "--env", "Span-Easy-v0", "-f", "logs", "-o", "sr.png", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert (tmp_path / "sr.png").stat().st_size > 1000


def first_legal_action():
    import gymnasium as gym
    import numpy as np

    env = gym.make("Span-Easy-v0")
    obs, _ = env.reset(seed=0, options={"gap": 1})
    return int(np.flatnonzero(obs["action_mask"])[0])


@pytest.mark.parametrize("algo,extra", [("sacd", ["learning_starts:64", "batch_size:32"]), ("a2c_mask", ["n_steps:8"])])
def test_train_and_continue_our_algorithms(tmp_path, algo, extra):
    out = run(
        "sb3_span.zoo.train",
        "--algo",
        algo,
        "--env",
        "Span-Easy-v0",
        "-n",
        200,
        "--seed",
        1,
        "-f",
        "logs",
        "--eval-freq",
        -1,
        "-params",
        *extra,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    first = tmp_path / "logs" / algo / "Span-Easy-v0_1" / "Span-Easy-v0.zip"
    assert first.exists()
    out = run(
        "sb3_span.zoo.train",
        "--algo",
        algo,
        "--env",
        "Span-Easy-v0",
        "-n",
        100,
        "-f",
        "logs",
        "--eval-freq",
        -1,
        "-i",
        first,
        "-params",
        *extra,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert (tmp_path / "logs" / algo / "Span-Easy-v0_2" / "Span-Easy-v0.zip").exists()


def test_optimize_with_shared_sqlite_storage(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    out = run(
        "sb3_span.zoo.train",
        "--algo",
        "sacd",
        "--env",
        "Span-Easy-v0",
        "-n",
        200,
        "-optimize",
        "--n-trials",
        2,
        "--n-jobs",
        1,
        "--sampler",
        "random",
        "--pruner",
        "none",
        "--n-evaluations",
        1,
        "--eval-episodes",
        1,
        "--storage",
        storage,
        "--study-name",
        "span",
        "-f",
        "logs",
        "--no-optim-plots",
        "-params",
        "learning_starts:50",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    import optuna

    study = optuna.load_study(study_name="span", storage=storage)
    assert len(study.trials) == 2 and all(t.state.name in ("COMPLETE", "PRUNED") for t in study.trials)
    # no empty run folder for sb3-span-enjoy to trip over ("No model found")
    assert not list((tmp_path / "logs" / "sacd").glob("Span-Easy-v0_*"))


def test_marl_independent_and_shared(tmp_path):
    out = run(
        "sb3_span.zoo.train",
        "--marl",
        "independent",
        "-n",
        300,
        "-f",
        "logs",
        "--env-kwargs",
        "gap_range:(1,2)",
        "-params",
        "learning_starts:100",
        "batch_size:32",
        cwd=tmp_path,
        omp_threads=2,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    run_dir = tmp_path / "logs" / "sacd" / "span_parallel_v0_1"
    manifest = json.loads((run_dir / "marl.json").read_text())
    assert manifest["mode"] == "independent" and (run_dir / "arm_0.zip").exists() and (run_dir / "arm_1.zip").exists()
    assert manifest["num_threads"] == 1  # torch would take 2 here (OMP_NUM_THREADS=2): --marl sets one, as rl-zoo's path
    assert list((tmp_path / "tensorboard" / "span_parallel_v0").rglob("events.out.tfevents.*"))
    out = run("sb3_span.zoo.enjoy", "--algo", "sacd", "--env", "span_parallel_v0", "-f", "logs", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "success per gap: 1:" in out.stdout
    assert (tmp_path / "out" / "enjoy" / "sacd" / run_dir.name / "gap01_ep0.png").exists()
    out = run(
        "sb3_span.zoo.enjoy",
        "--algo",
        "sacd",
        "--env",
        "span_parallel_v0",
        "-f",
        "logs",
        "--first-action",
        3,
        "--load-best",
        cwd=tmp_path,
    )
    assert out.returncode == 2
    assert "--first-action, --load-best not supported with --env span_parallel_v0" in out.stderr
    out = run(
        "sb3_span.zoo.enjoy",
        "--algo",
        "sacd",
        "--env",
        "span_parallel_v0",
        "-f",
        "logs",
        "--stochastic",
        "--episodes-per-gap",
        2,
        "--no-render",
        cwd=tmp_path,
    )
    assert out.returncode == 0 and "success per gap: 1:" in out.stdout and "/2" in out.stdout, out.stderr[-3000:]

    checkpoint = "callback:[{'stable_baselines3.common.callbacks.CheckpointCallback':dict(save_freq=32,save_path='ckpt')}]"
    out = run(
        "sb3_span.zoo.train",
        "--marl",
        "shared",
        "--algo",
        "ppo_mask",
        "-n",
        256,
        "-f",
        "logs",
        "--env-kwargs",
        "gap_range:(1,2)",
        "-params",
        "n_steps:64",
        "batch_size:64",
        checkpoint,
        "--seed",
        3,
        "--num-threads",
        2,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert list((tmp_path / "ckpt").glob("rl_model_*_steps.zip"))  # the YAML callback ran (rl-zoo's get_callback_list)
    out = run("sb3_span.zoo.train", "--marl", "independent", "-n", 10, "-f", "logs", "-params", checkpoint, cwd=tmp_path)
    assert out.returncode == 2 and "--marl independent runs its own loop, not SB3's learn()" in out.stderr
    shared = tmp_path / "logs" / "ppo_mask" / "span_parallel_v0_1"
    assert json.loads((shared / "marl.json").read_text())["mode"] == "shared"
    assert json.loads((shared / "marl.json").read_text())["num_threads"] == 2
    out = run(
        "sb3_span.zoo.enjoy", "--algo", "ppo_mask", "--env", "span_parallel_v0", "-f", "logs", "--no-render", cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr[-3000:]


@pytest.mark.parametrize(
    "module,args,message",
    [
        ("sb3_span.zoo.train", ["--algo", "dqn_masked"], "--algo 'dqn_masked' is unknown; allowed:"),
        ("sb3_span.zoo.train", ["--marl", "central"], "--marl 'central' is not allowed"),
        ("sb3_span.zoo.train", ["--marl", "independent", "--algo", "ppo_mask"], "allowed: sacd"),
        ("sb3_span.zoo.enjoy", ["--algo", "sacd", "--env", "Span-Easy-v0", "-f", "nowhere"], "no trained sacd agent"),
        ("sb3_span.zoo.enjoy", ["--algo", "sacd", "--episodes-per-gap", "0"], "--episodes-per-gap 0"),
        ("sb3_span.zoo.plot", ["--algo", "sacd", "-f", "nowhere"], "error"),
    ],
)
def test_bad_flags_exit_nonzero_with_a_message(tmp_path, module, args, message):
    out = run(module, *args, cwd=tmp_path, timeout=120)
    assert out.returncode != 0
    assert message in out.stderr and "Traceback" not in out.stderr


def test_continue_with_i_keeps_step_count_and_replay_buffer(tmp_path):
    common = [
        "--algo",
        "sacd",
        "--env",
        "Span-Easy-v0",
        "-f",
        "logs",
        "--eval-freq",
        -1,
        "-params",
        "learning_starts:50",
        "batch_size:32",
    ]
    out = run("sb3_span.zoo.train", *common, "-n", 250, "--save-freq", 100, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    first = tmp_path / "logs" / "sacd" / "Span-Easy-v0_1"
    # models of every checkpoint, the replay buffer of the newest only (the one a run continues from)
    assert (first / "rl_model_100_steps.zip").exists() and (first / "rl_model_200_steps.zip").exists()
    assert sorted(p.name for p in first.glob("*replay_buffer*")) == ["rl_model_replay_buffer_200_steps.pkl"]
    # checkpoints keep coming in the continued run (its model must stay picklable while it learns)
    out = run(
        "sb3_span.zoo.train", *common, "-n", 100, "--save-freq", 50, "-i", first / "rl_model_200_steps.zip", cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Loading replay buffer" in out.stdout
    from sb3_span import SACD

    second = tmp_path / "logs" / "sacd" / "Span-Easy-v0_2"
    model = SACD.load(second / "Span-Easy-v0.zip")
    assert model.num_timesteps == 300  # 200 from the checkpoint + 100 more
    # saved at the end of the rollout after step 250 (train_freq 4): step 252
    assert SACD.load(second / "rl_model_252_steps.zip").num_timesteps == 252
    assert "learn" not in model.__dict__
    # the TensorBoard statistics continue too: the continued run's totals are the checkpoint's plus its own
    import pandas as pd

    before = SACD.load(first / "rl_model_200_steps.zip").span_metrics_state
    after = model.span_metrics_state
    new_episodes = len(pd.read_csv(next(second.glob("*.monitor.csv")), skiprows=1))
    assert before["counts"]["episodes"] > 0 and new_episodes > 0
    assert after["counts"]["episodes"] == before["counts"]["episodes"] + new_episodes
    assert after["counts"]["collapses"] >= before["counts"]["collapses"]
    assert set(after["success_category"]) >= set(before["success_category"])
    # an older checkpoint, whose buffer was pruned, continues with an empty buffer: said in one warning line;
    # a half-written file that a killed write left behind is removed
    stale = first / "rl_model_replay_buffer_300_steps.partial.pkl"
    stale.write_bytes(b"half a buffer")
    out = run("sb3_span.zoo.train", *common, "-n", 50, "-i", first / "rl_model_100_steps.zip", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert (
        f"sb3-span-train: warning: no replay buffer beside {first / 'rl_model_100_steps.zip'} (only the newest "
        "checkpoints keep theirs): training continues from step 100 with an empty replay buffer"
    ) in out.stderr
    assert not stale.exists() and (first / "rl_model_replay_buffer_200_steps.pkl").exists()


def test_a_killed_run_resumes_from_its_last_checkpoint(tmp_path):
    import signal
    import time

    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sb3_span.zoo.train",
            "--algo",
            "sacd",
            "--env",
            "Span-Easy-v0",
            "-n",
            "100000",
            "--save-freq",
            "100",
            "-f",
            "logs",
            "--eval-freq",
            "-1",
            "-params",
            "learning_starts:50",
            "batch_size:32",
        ],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    run_dir = tmp_path / "logs" / "sacd" / "Span-Easy-v0_1"
    deadline = time.time() + 300
    while not (run_dir / "rl_model_300_steps.zip").exists() and time.time() < deadline:
        time.sleep(0.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    steps = sorted(int(p.name.split("_")[2]) for p in run_dir.glob("rl_model_*_steps.zip") if "replay" not in p.name)
    assert steps and steps[-1] >= 300
    last = steps[-1]
    from sb3_span import SACD

    checkpoint = SACD.load(run_dir / f"rl_model_{last}_steps.zip")  # complete: written to a temp file, then renamed
    checkpoint.load_replay_buffer(run_dir / f"rl_model_replay_buffer_{last}_steps.pkl")
    assert checkpoint.num_timesteps == last and checkpoint.replay_buffer.size() == last
    out = run(
        "sb3_span.zoo.train",
        "--algo",
        "sacd",
        "--env",
        "Span-Easy-v0",
        "-n",
        50,
        "-f",
        "logs",
        "--eval-freq",
        -1,
        "-i",
        run_dir / f"rl_model_{last}_steps.zip",
        "--save-replay-buffer",
        "-params",
        "learning_starts:50",
        "batch_size:32",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    resumed = SACD.load(tmp_path / "logs" / "sacd" / "Span-Easy-v0_2" / "Span-Easy-v0.zip")
    resumed.load_replay_buffer(tmp_path / "logs" / "sacd" / "Span-Easy-v0_2" / "replay_buffer.pkl")
    # SB3 finishes the last rollout of train_freq (4) steps, so up to 3 steps more than asked
    assert last + 50 <= resumed.num_timesteps < last + 54
    assert resumed.replay_buffer.size() == resumed.num_timesteps  # nothing before the checkpoint was lost


def test_stock_rl_zoo_accepts_our_envs(tmp_path):
    conf = tmp_path / "ppo.yml"
    conf.write_text("Span-Easy-v0:\n  n_timesteps: 2000\n  policy: MultiInputPolicy\n  n_steps: 256\n  batch_size: 64\n")
    out = run(
        "rl_zoo3.train",
        "--algo",
        "ppo",
        "--env",
        "Span-Easy-v0",
        "--gym-packages",
        "sb3_span",
        "-n",
        512,
        "-conf",
        conf,
        "-f",
        "logs",
        "--eval-freq",
        -1,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert (tmp_path / "logs" / "ppo" / "Span-Easy-v0_1" / "Span-Easy-v0.zip").exists()


def test_stock_algorithms_evaluate_and_params_see_our_extractors(tmp_path):
    conf = tmp_path / "ppo.yml"
    conf.write_text("Span-Easy-v0:\n  n_timesteps: 256\n  policy: MultiInputPolicy\n  n_steps: 128\n  batch_size: 64\n")
    out = run(
        "sb3_span.zoo.train",
        "--algo",
        "ppo",
        "--env",
        "Span-Easy-v0",
        "-conf",
        conf,
        "-n",
        256,
        "-f",
        "logs",
        "--eval-freq",
        128,
        "--eval-episodes",
        1,
        "-params",
        "policy_kwargs:dict(features_extractor_class=TriangleGridCNN, "
        "features_extractor_kwargs=dict(n_channels=8, n_conv_layers=1, padding=1))",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]  # an unmasked stock algorithm is evaluated without masks


def test_trial_id_converts_stored_parameters():
    from sb3_span.zoo.algos import register

    register()
    import rl_zoo3.hyperparams_opt as opt

    stored = {
        "one_minus_gamma": 0.05,
        "target_entropy_scale": 0.3,
        "learning_rate": 1e-3,
        "batch_size_pow": 6,
        "buffer_size": 10_000,
        "learning_starts": 100,
        "tau": 0.01,
        "train_freq": 4,
        "net_arch": "small",
        "cnn_channels": 16,
        "cnn_layers": 2,
    }  # what a study stores as a trial's params
    hp = opt.HYPERPARAMS_CONVERTER["sacd"](stored)
    assert hp["gamma"] == 0.95 and hp["batch_size"] == 64 and hp["target_entropy"] == "auto_0.300"
    assert hp["policy_kwargs"]["features_extractor_kwargs"]["n_channels"] == 16


def test_train_defaults_to_one_torch_thread_unless_asked():
    from sb3_span.zoo.train import build_argv

    def value(argv, *names):  # each of our flags appears once, as "--flag value"
        hits = [i for i, a in enumerate(argv) if a in names]
        assert len(hits) == 1, argv
        return argv[hits[0] + 1]

    # rl-zoo applies --num-threads with torch.set_num_threads before it builds the model
    assert value(build_argv(["--algo", "sacd"]), "--num-threads") == "1"
    assert value(build_argv(["--num-threads", "2"]), "--num-threads") == "2"
    assert value(build_argv(["--num-threads=3"]), "--num-threads") == "3"
    argv = build_argv(["-n", "-5", "--env-kwargs", "gap_range:(1,2)", "-tb", "", "--algo", "ppo_mask"])
    assert argv[:4] == ["-n", "-5", "--env-kwargs", "gap_range:(1,2)"]  # the rest passes through as it was
    assert value(argv, "--algo") == "ppo_mask" and value(argv, "--env") == "Span-Easy-v0"
    assert value(argv, "-tb", "--tensorboard-log") == "" and value(argv, "--conf-file").endswith("ppo_mask.yml")
    import inspect

    import rl_zoo3.train

    assert "th.set_num_threads(args.num_threads)" in inspect.getsource(rl_zoo3.train.train)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_checkpoints_keep_at_least_one_replay_buffer(bad):
    from sb3_span.zoo.resume import ResumableCheckpointCallback

    with pytest.raises(ValueError, match=f"keep_replay_buffers must be an integer >= 1, got {bad!r}"):
        ResumableCheckpointCallback(100, "ckpt", keep_replay_buffers=bad)


def test_the_decentralised_manifest_has_one_name_in_both_layers():
    """The torch-free zoo modules name the manifest the learners write (they cannot import sb3_span.marl)."""
    from sb3_span.marl.independent import MANIFEST
    from sb3_span.zoo.run_folders import MARL_MANIFEST

    assert MARL_MANIFEST == MANIFEST


def test_outside_training_names_gaps_and_kwargs_the_agent_never_saw():
    from sb3_span.zoo.training_scope import outside_training

    assert outside_training("SpanHourglass-v0", {}, {}, list(range(1, 20))) is None
    assert outside_training("SpanHourglass-v0", {"gap_range": [1, 12]}, {"gap_range": (1, 12)}, [12]) is None
    assert outside_training("SpanHourglass-v0", {}, {"n_cols": 40, "mu": 0.7}, [20, 25]) == (
        "outside the agent's training: gaps [20, 25] (trained on gaps 1-19); n_cols=40 (trained with 30)"
    )
    assert outside_training("SpanHourglass-v0", {"mu": 0.5}, {"mu": 0.7}, [3]) == (
        "outside the agent's training: mu=0.7 (trained with 0.5)"
    )
