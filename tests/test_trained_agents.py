"""The agents shipped in zoo/trained_agents/: each loads, its saved env kwargs build its env, and its greedy
episodes give the per-gap success that the experiment pages report for it."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import torch as th
import yaml

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span.common.evaluation import greedy_episode
from sb3_span.zoo.algos import algorithm_classes
from sb3_span.zoo.enjoy import saved_env_kwargs
from sb3_span.zoo.experiments import EXPERIMENTS, setup_env_kwargs

ROOT = Path(__file__).resolve().parents[1]
AGENTS = ROOT / "zoo" / "trained_agents"
INDEX = json.loads((AGENTS / "index.json").read_text())
#: The headline rows of the experiment pages: every seed of them must be shipped.
HEADLINES = {"exp2": ("sacd_explore", range(5)), "exp1": ("sacd", range(3))}

th.set_num_threads(1)


def _reported(exp_name: str, setup: str, seed: int) -> dict:
    """The row of (setup, seed) in the experiment's reports (its main one or a sub-report such as exp2/speed);
    a shipped agent in no report fails."""
    from sb3_span.zoo.model_cards import reported_row

    return reported_row(exp_name, setup, seed, ROOT / "docs" / "experiments")


def test_every_headline_seed_is_shipped():
    for exp_name, (setup, seeds) in HEADLINES.items():
        for seed in seeds:
            assert f"{exp_name}/{setup}/seed{seed}" in INDEX, (exp_name, setup, seed)


@pytest.mark.parametrize("key", sorted(INDEX))
def test_shipped_agent_builds_its_env_and_replays_its_reported_results(key):
    exp_name, setup_name, seed = key.split("/")
    exp, entry = EXPERIMENTS[exp_name], INDEX[key]
    algo, env_name = entry["path"].split("/")[0], entry["path"].split("/")[1].rsplit("_", 1)[0]
    folder = AGENTS / entry["path"]
    reported = _reported(exp_name, setup_name, int(seed[len("seed") :]))
    if exp.setups[setup_name].get("marl"):
        _check_decentralised(exp, setup_name, entry, folder, reported)
        return
    assert env_name == exp.env_id and algo == exp.setups[setup_name]["algo"]
    kwargs = saved_env_kwargs(folder, env_name)
    assert kwargs == setup_env_kwargs(exp, setup_name)  # the run's env, as rl-zoo recorded it
    env = gym.make(env_name, **kwargs)
    model = algorithm_classes()[algo].load(folder / f"{env_name}.zip", device="cpu")
    assert model.observation_space == env.observation_space and model.action_space == env.action_space
    assert model.num_timesteps == entry["steps"]
    assert (folder / f"{env_name}.zip").stat().st_size < 8_000_000  # policy only: no buffer, no optimiser moments
    if algo == "sacd" and model.acting_only:  # saved for acting: the actor alone
        assert (folder / f"{env_name}.zip").stat().st_size < 2_000_000
    if exp_name == "exp2" and setup_name == HEADLINES["exp2"][0]:  # the headline agents are acting-only saves
        assert model.acting_only
    for gap in exp.gaps:  # the env is deterministic given the gap: one greedy episode per gap is the result
        assert float(greedy_episode(model, env, gap, seed=0)["is_success"]) == reported["per_gap"][str(gap)], gap


def _check_decentralised(exp, setup_name: str, entry: dict, folder: Path, reported: dict) -> None:
    """A shipped decentralised run: its manifest's env is the setup's, its models are policy-only, and each arm
    acting from its own observation gives the reported greedy success per gap."""
    from sb3_span.zoo.marl import enjoy_marl

    manifest = json.loads((folder / "marl.json").read_text())
    assert manifest["mode"] == exp.setups[setup_name]["marl"] and manifest["num_timesteps"] == entry["steps"]
    assert manifest["env_kwargs"] == json.loads(json.dumps(setup_env_kwargs(exp, setup_name)))
    models = sorted(folder.glob("*.zip"))
    assert models and all(m.stat().st_size < 8_000_000 for m in models)
    rows = enjoy_marl(folder, list(exp.gaps), 1, 0, None, False)
    assert {str(r["gap"]): float(r["success"]) for r in rows} == {str(g): v for g, v in reported["per_gap"].items()}


def test_enjoy_replays_a_shipped_agent_without_training(tmp_path):
    key = "exp2/sacd_demos/seed0"
    exp_id = INDEX[key]["path"].rsplit("_", 1)[1]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "sb3_span.zoo.enjoy",
            "--algo",
            "sacd",
            "--env",
            "SpanHourglass-v0",
            "-f",
            str(AGENTS),
            "--exp-id",
            exp_id,
            "--gaps",
            "1",
            "11",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    reported = _reported("exp2", "sacd_demos", 0)["per_gap"]
    wins = {gap: int(reported[gap]) for gap in ("1", "11")}
    assert f"success per gap: 1: {wins['1']}/1, 11: {wins['11']}/1" in out.stdout
    assert (tmp_path / "gap01_ep0.png").exists() and (tmp_path / "gap11_ep0.gif").exists()


def test_shipped_model_names_an_unknown_agent():
    from sb3_span.zoo.trained_agents import shipped_model

    assert shipped_model("exp1/sacd_100k/seed1") == AGENTS / INDEX["exp1/sacd_100k/seed1"]["path"] / "Span-v0.zip"
    with pytest.raises(ValueError, match=r"'exp1/sacd_100k/seed9' is not a shipped agent of .*; shipped: exp1/"):
        shipped_model("exp1/sacd_100k/seed9")


def test_no_shipped_record_holds_an_absolute_path():
    import re

    from sb3_span.zoo.trained_agents import PROJECT_ROOT, relative_to_project

    absolute = re.compile(r"(?<![\w.~-])/(?:work|home|root|tmp|Users|mnt|opt|srv|var)/")
    records = [p for p in AGENTS.rglob("*") if p.suffix in (".yml", ".json") and p.is_file()]
    assert len(records) > 40
    for record in records:
        assert not absolute.search(record.read_text()), record
    # the exporter's rewrite: paths below the checkout become relative to it, others stay as they are
    text = f"-conf {PROJECT_ROOT / 'zoo' / 'hyperparams' / 'exp2_sacd.yml'} -f logs/x --cwd {PROJECT_ROOT} /opt/x"
    assert relative_to_project(text) == "-conf zoo/hyperparams/exp2_sacd.yml -f logs/x --cwd . /opt/x"


def full_sacd_zip(path: Path, steps: int = 300) -> Path:
    """A SACD save with its critics (the exp-2 recipe's network, trained a little), as agents were shipped before
    issue #31."""
    from sb3_span.common.extractors import TriangleGridCNN
    from sb3_span.sacd import SACD

    kwargs = dict(
        net_arch=[128, 128],
        features_extractor_class=TriangleGridCNN,
        features_extractor_kwargs=dict(n_channels=16, n_conv_layers=2, padding=1, first_stride=2, stride=1, features_dim=128),
    )
    model = SACD(
        "MultiInputPolicy",
        gym.make("SpanHourglass-v0"),
        policy_kwargs=kwargs,
        learning_starts=100,
        batch_size=16,
        buffer_size=1000,
        seed=0,
        device="cpu",
    )
    model.learn(steps)
    model.save(path)
    return path


def test_an_acting_only_sacd_save_predicts_as_the_full_model_and_refuses_to_learn(tmp_path):
    from sb3_span.sacd import SACD
    from sb3_span.sacd.acting_only import CRITIC_PREFIXES
    from sb3_span.zoo.trained_agents import policy_only

    full_zip = full_sacd_zip(tmp_path / "full.zip")
    acting_zip = tmp_path / "acting.zip"
    policy_only(full_zip, acting_zip, acting_only=True)
    assert acting_zip.stat().st_size < 0.4 * full_zip.stat().st_size
    full, acting = SACD.load(full_zip, device="cpu"), SACD.load(acting_zip, device="cpu")
    assert not full.acting_only and acting.acting_only and acting.num_timesteps == full.num_timesteps
    actor_state = acting.policy.state_dict()
    for key, value in full.policy.state_dict().items():
        if not key.startswith(CRITIC_PREFIXES):
            assert th.equal(value, actor_state[key]), key
    env = gym.make("SpanHourglass-v0")
    for gap in (1, 7, 13, 19):  # the same greedy designs, action for action
        ours, theirs = greedy_episode(acting, env, gap, seed=0), greedy_episode(full, env, gap, seed=0)
        assert ours["actions"] == theirs["actions"] and ours["is_success"] == theirs["is_success"], gap
    acting.set_env(env)
    with pytest.raises(ValueError, match=r"acting-only save .* can predict but not learn"):
        acting.learn(10)
    # saved again, it is still acting-only (the flag travels with the model's data), and still refuses
    acting.save(tmp_path / "again.zip")
    again = SACD.load(tmp_path / "again.zip", device="cpu")
    assert again.acting_only
    # weights of another policy are named, not silently half-loaded
    other = SACD("MultiInputPolicy", gym.make("Span-Easy-v0"), policy_kwargs=dict(net_arch=[8]), device="cpu")
    with pytest.raises(ValueError, match="acting-only SACD weights do not fit this policy"):
        other.set_parameters(str(acting_zip), exact_match=True, device="cpu")


def test_enjoy_picks_a_shipped_agent_by_setup_and_seed(tmp_path, capsys):
    from sb3_span.zoo import enjoy

    key = "exp2/sacd_explore/seed1"
    assert (
        enjoy.main(["--setup", "exp2/sacd_explore", "--seed", "1", "--gaps", "19", "--no-render", "--out", str(tmp_path)]) == 0
    )
    out = capsys.readouterr().out
    assert f"{key}: {AGENTS / INDEX[key]['path']}" in out  # -f defaults to the shipped agents
    reported = int(_reported("exp2", "sacd_explore", 1)["per_gap"]["19"])
    assert f"success per gap: 19: {reported}/1" in out
    assert json.loads((tmp_path / "results.json").read_text())[0]["gap"] == 19


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["--setup", "sacd", "--seed", "0"],
            "names 2 shipped agents (exp1/sacd/seed0, exp2/sacd/seed0); name the experiment, e.g. exp1/sacd",
        ),
        (["--setup", "exp2/sacd_explore", "--seed", "9"], "no shipped agent --setup 'exp2/sacd_explore' --seed 9 in "),
        (["--setup", "nope", "--seed", "0"], "shipped: exp1/"),
    ],
)
def test_enjoy_setup_names_a_bad_choice(argv, message, tmp_path, capsys):
    from sb3_span.zoo import enjoy

    assert enjoy.main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sb3-span-enjoy: error: ") and message in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_enjoy_setup_refuses_flags_that_name_another_agent_and_folders_without_an_index(tmp_path, capsys):
    from sb3_span.zoo import enjoy

    with pytest.raises(SystemExit):
        enjoy.main(["--setup", "exp2/sacd_explore", "--exp-id", "3", "--env", "Span-v0"])
    assert "--setup names the agent; --env, --exp-id would name another (drop it)" in capsys.readouterr().err
    assert enjoy.main(["--setup", "exp2/sacd_explore", "-f", str(tmp_path)]) == 2
    assert f"{tmp_path} is not a trained-agents folder (no index.json in it; such a folder" in capsys.readouterr().err


def test_plot_draws_the_shipped_histories(tmp_path, capsys):
    from sb3_span.zoo import plot

    png = tmp_path / "curves.png"
    assert (
        plot.main(
            ["--experiment", "exp2", "--agents", str(AGENTS), "--setups", "sacd_explore", "--seeds", "0", "1", "-o", str(png)]
        )
        == 0
    )
    assert png.stat().st_size > 10_000
    assert plot.main(["--experiment", "exp2", "--agents", str(tmp_path), "-o", str(png)]) == 2
    assert "is not a trained-agents folder (no index.json in it" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        plot.main(["--agents", str(AGENTS)])
    assert "--agents needs --experiment" in capsys.readouterr().err


def test_every_shipped_agent_has_its_generated_model_card_and_records():
    """README.md (model-index metadata), results.json and env_kwargs.yml of every shipped agent are what the
    generator makes from the committed reports now (python -m sb3_span.zoo.model_cards write): never typed."""
    import yaml

    from sb3_span.zoo.model_cards import records

    files = records(AGENTS)
    decentralised = [k for k, e in INDEX.items() if "span_parallel_v0" in e["path"]]
    assert decentralised and len(files) == 3 * len(INDEX) + 2 * len(decentralised)  # + their config.yml, args.yml
    for key in INDEX:  # rl-zoo's three records in every folder: in <env>/, or beside a decentralised marl.json
        folder = AGENTS / INDEX[key]["path"]
        records_dir = folder if key in decentralised else folder / folder.name.rsplit("_", 1)[0]
        assert all((records_dir / name).is_file() for name in ("config.yml", "args.yml", "env_kwargs.yml")), key
    for path, text in files.items():
        assert path.exists() and path.read_text() == text, f"{path} is stale: run python -m sb3_span.zoo.model_cards write"
    card = (AGENTS / INDEX["exp2/sacd_explore/seed0"]["path"] / "README.md").read_text()
    meta = yaml.safe_load(card.split("---")[1])
    metrics = {m["type"]: m["value"] for m in meta["model-index"][0]["results"][0]["metrics"]}
    reported = _reported("exp2", "sacd_explore", 0)["per_category"]
    assert metrics == {f"greedy_success_{cat}": round(v, 4) for cat, v in reported.items()}
    assert meta["model-index"][0]["results"][0]["dataset"]["name"] == "SpanHourglass-v0"
    assert "* planner output in training: none" in card


def test_an_agent_staged_for_the_hub_loads_back_the_way_rl_zoo_lays_it_out(tmp_path, capsys):
    """``stage`` writes the files rl-zoo's load_from_hub asks for; laid out as load_from_hub lays them (its own
    copy steps, no network), sb3-span-enjoy replays the agent from there."""
    import shutil
    import zipfile

    from huggingface_sb3 import ModelName

    from sb3_span.zoo import enjoy
    from sb3_span.zoo.model_cards import main as cards_main

    hub = tmp_path / "hub"
    assert cards_main(["stage", "exp2/sacd_explore/seed2", str(hub)]) == 0
    name = ModelName("sacd", "SpanHourglass-v0")
    wanted = {name.filename, "config.yml", "args.yml", "env_kwargs.yml", "train_eval_metrics.zip", "replay.gif"}
    assert wanted <= {p.name for p in hub.iterdir()} and (hub / "README.md").exists()
    run = tmp_path / "logs" / "sacd" / "SpanHourglass-v0_1"  # rl_zoo3.load_from_hub's layout
    (run / "SpanHourglass-v0").mkdir(parents=True)
    shutil.copy(hub / name.filename, run / "SpanHourglass-v0.zip")
    for record in ("args.yml", "config.yml", "env_kwargs.yml"):
        shutil.copy(hub / record, run / "SpanHourglass-v0" / record)
    with zipfile.ZipFile(hub / "train_eval_metrics.zip") as z:
        z.extractall(run)
    capsys.readouterr()
    assert (
        enjoy.main(
            [
                "--algo",
                "sacd",
                "--env",
                "SpanHourglass-v0",
                "-f",
                str(tmp_path / "logs"),
                "--gaps",
                "19",
                "--no-render",
                "--out",
                str(tmp_path / "replay"),
            ]
        )
        == 0
    )
    reported = int(_reported("exp2", "sacd_explore", 2)["per_gap"]["19"])
    assert f"success per gap: 19: {reported}/1" in capsys.readouterr().out
    # a decentralised run with one model for both arms stages as one model, its records from its marl.json
    assert cards_main(["stage", "exp1/distilled/seed0", str(tmp_path / "marl")]) == 0
    staged = tmp_path / "marl"
    assert sorted(p.name for p in staged.iterdir()) == sorted(
        [
            "sacd-span_parallel_v0.zip",
            "config.yml",
            "args.yml",
            "env_kwargs.yml",
            "marl.json",
            "results.json",
            "README.md",
            "replay.gif",
            "train_eval_metrics.zip",
        ]
    )
    args = dict(yaml.load((staged / "args.yml").read_text(), Loader=yaml.UnsafeLoader))
    assert (args["algo"], args["env"], args["marl"], args["seed"], args["n_timesteps"]) == (
        "sacd",
        "span_parallel_v0",
        "distil",
        0,
        20000,
    )
    assert dict(yaml.load((staged / "config.yml").read_text(), Loader=yaml.UnsafeLoader))["gradient_steps"] == 300
    # one model per arm: refused by name, nothing staged
    entry = INDEX["exp1/distilled/seed0"]
    per_arm = tmp_path / "per_arm"
    shutil.copytree(AGENTS / entry["path"], per_arm / entry["path"])
    model = per_arm / entry["path"] / "span_parallel_v0.zip"
    shutil.copyfile(model, model.with_name("arm_1.zip"))
    model.rename(model.with_name("arm_0.zip"))
    (per_arm / "index.json").write_text(json.dumps({"exp1/distilled/seed0": entry}))
    assert cards_main(["stage", "exp1/distilled/seed0", str(tmp_path / "arms"), "--agents", str(per_arm)]) == 2
    err = capsys.readouterr().err
    assert "one model per arm (arm_0.zip, arm_1.zip)" in err and not (tmp_path / "arms").exists()


def test_shrink_rewrites_a_shipped_sacd_agent_acting_only_in_place(tmp_path, capsys):
    import shutil

    from sb3_span.sacd import SACD
    from sb3_span.zoo.trained_agents import main as agents_main

    folder = tmp_path / "agents"
    run = folder / "sacd" / "SpanHourglass-v0_1"
    run.mkdir(parents=True)
    full = full_sacd_zip(run / "SpanHourglass-v0.zip")
    shutil.copy(full, tmp_path / "full.zip")
    (folder / "index.json").write_text(
        json.dumps({"exp2/sacd/seed0": {"path": "sacd/SpanHourglass-v0_1", "steps": 300, "wall_s": 1.0}})
    )
    before = full.stat().st_size
    assert agents_main(["shrink", "exp2/sacd/seed0", "-f", str(folder)]) == 0
    assert f"exp2/sacd/seed0: {before / 1e6:.2f} MB -> " in capsys.readouterr().out
    shrunk = SACD.load(full, device="cpu")
    assert shrunk.acting_only and full.stat().st_size < 0.4 * before
    env = gym.make("SpanHourglass-v0")
    original = SACD.load(tmp_path / "full.zip", device="cpu")
    for gap in (1, 10, 19):
        assert greedy_episode(shrunk, env, gap, seed=0)["actions"] == greedy_episode(original, env, gap, seed=0)["actions"]
    size = full.stat().st_size  # shrinking again changes nothing
    assert agents_main(["shrink", "exp2/sacd/seed0", "-f", str(folder)]) == 0 and full.stat().st_size == size
    with pytest.raises(SystemExit):  # an unknown key: argparse's error, exit 2
        agents_main(["shrink", "exp2/sacd/seed9", "-f", str(folder)])
    assert "'exp2/sacd/seed9' is not a shipped agent" in capsys.readouterr().err


def full_decentralised_run(folder: Path, mode: str = "distil") -> Path:
    """A decentralised SACD run as a distil (or shared) run saves it: one model for both arms, with its critics,
    and the manifest (exp 1's task on gaps 1-2)."""
    from sb3_span.envs import span_parallel_v0
    from sb3_span.marl.independent import AgentSpaceEnv
    from sb3_span.sacd import SACD

    env_kwargs = {"gap_range": [1, 2], "categories": {"easy": [1, 2]}}
    env = span_parallel_v0.parallel_env(**env_kwargs)
    spaces = AgentSpaceEnv(env.observation_space("arm_0"), env.action_space("arm_0"))
    model = SACD("MultiInputPolicy", spaces, policy_kwargs=dict(net_arch=[32]), buffer_size=1, seed=0, device="cpu")
    folder.mkdir(parents=True)
    model.save(folder / "span_parallel_v0.zip")
    manifest = {"mode": mode, "algo": "sacd", "num_timesteps": 0, "env": "span_parallel_v0", "env_kwargs": env_kwargs}
    (folder / "marl.json").write_text(json.dumps(manifest))
    return folder


def test_shrink_rewrites_a_decentralised_run_acting_only_and_names_an_agent_without_critics(tmp_path, capsys):
    from sb3_span.envs import span_parallel_v0
    from sb3_span.zoo.marl import load_marl_policy
    from sb3_span.zoo.trained_agents import _parallel_actions, is_acting_only
    from sb3_span.zoo.trained_agents import main as agents_main

    folder = tmp_path / "agents"
    run = full_decentralised_run(folder / "sacd" / "span_parallel_v0_1")
    original = tmp_path / "original"
    shutil.copytree(run, original)
    (folder / "index.json").write_text(
        json.dumps(
            {
                "exp1/distilled/seed0": {"path": "sacd/span_parallel_v0_1", "steps": 0, "wall_s": 1.0},
                "exp1/ppo_mask/seed0": {"path": "ppo_mask/Span-v0_1", "steps": 0, "wall_s": 1.0},
            }
        )
    )
    model = run / "span_parallel_v0.zip"
    before = model.stat().st_size
    assert agents_main(["shrink", "exp1/distilled/seed0", "-f", str(folder)]) == 0
    assert f"exp1/distilled/seed0: {before / 1e6:.2f} MB -> " in capsys.readouterr().out
    assert is_acting_only(model) and model.stat().st_size < 0.6 * before
    assert sorted(p.name for p in run.iterdir()) == ["marl.json", "span_parallel_v0.zip"]  # nothing staged is left
    env = span_parallel_v0.parallel_env(**json.loads((run / "marl.json").read_text())["env_kwargs"])
    for gap in (1, 2):  # the same greedy joint actions as the full model's
        assert _parallel_actions(load_marl_policy(run, env), env, gap) == _parallel_actions(
            load_marl_policy(original, env), env, gap
        )
    size = model.stat().st_size  # shrinking again changes nothing
    assert agents_main(["shrink", "exp1/distilled/seed0", "-f", str(folder)]) == 0 and model.stat().st_size == size
    capsys.readouterr()
    assert agents_main(["shrink", "exp1/ppo_mask/seed0", "-f", str(folder)]) == 2  # one line, no traceback
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exp1/ppo_mask/seed0 is not a SACD agent: only those have critics" in err


def test_every_shipped_agent_is_acting_only_and_small():
    """Issue #31: the shipped SACD agents are saved for acting (no critics), each at most 2 MB."""
    from sb3_span.zoo.trained_agents import is_acting_only

    for key, entry in sorted(INDEX.items()):
        models = sorted((AGENTS / entry["path"]).glob("*.zip"))
        assert models, key
        for model in models:
            assert model.stat().st_size <= 2_000_000 and is_acting_only(model), (key, model.name)


def test_every_shipped_agent_has_a_small_replay_gif_of_its_widest_bridged_gap():
    """``replay.gif`` of every agent folder: one frame before each step of its greedy episode of the gap
    :func:`replay_gap` picks, plus the finished design; at most 150 kB; the model card shows it."""
    import imageio.v3 as iio

    from sb3_span.zoo.trained_agents import REPLAY_GIF, replay_gap

    assert replay_gap({"1": 1.0, "2": 0.0, "3": 1.0, "4": 0.0}) == 3 and replay_gap({"2": 0.0, "3": 0.0}) == 2
    total = 0
    for key, entry in sorted(INDEX.items()):
        gif = AGENTS / entry["path"] / REPLAY_GIF
        assert gif.exists() and gif.stat().st_size <= 150_000, key
        total += gif.stat().st_size
        frames = iio.imread(gif, index=None)
        assert frames.ndim == 4 and len(frames) >= 2, key
        assert f"]({REPLAY_GIF})" in (AGENTS / entry["path"] / "README.md").read_text(), key
    assert total < 10_000_000


def test_gif_writes_the_replay_of_the_greedy_episode(tmp_path, capsys):
    import imageio.v3 as iio

    from sb3_span.zoo.trained_agents import REPLAY_GIF, replay_gap
    from sb3_span.zoo.trained_agents import main as agents_main

    key = "exp1/sacd/seed0"
    folder = tmp_path / "agents"
    shutil.copytree(AGENTS / INDEX[key]["path"], folder / INDEX[key]["path"])
    (folder / INDEX[key]["path"] / REPLAY_GIF).unlink()
    (folder / "index.json").write_text(json.dumps({key: INDEX[key]}))
    assert agents_main(["gif", "-f", str(folder)]) == 0  # every agent of the folder
    gif = folder / INDEX[key]["path"] / REPLAY_GIF
    assert f"{key}: {gif} (" in capsys.readouterr().out
    gap = replay_gap(_reported("exp1", "sacd", 0)["per_gap"])
    env = gym.make("Span-v0", **setup_env_kwargs(EXPERIMENTS["exp1"], "sacd"))
    model = algorithm_classes()["sacd"].load(folder / INDEX[key]["path"] / "Span-v0.zip", device="cpu")
    steps = len(greedy_episode(model, env, gap, seed=0)["actions"])
    frames = iio.imread(gif, index=None)
    assert len(frames) == steps + 1 and frames.shape == iio.imread(AGENTS / INDEX[key]["path"] / REPLAY_GIF, index=None).shape
    (folder / INDEX[key]["path"] / "results.json").unlink()
    assert agents_main(["gif", key, "-f", str(folder)]) == 2
    assert "results.json is missing: write the records first" in capsys.readouterr().err
