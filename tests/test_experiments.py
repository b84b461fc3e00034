"""sb3-span-experiment: run bookkeeping (finished / continue from a checkpoint), chained runs, the report."""

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from sb3_span.zoo import experiments as ex
from sb3_span.zoo.algos import HYPERPARAMS_DIR


def _monitor(run: Path, rows):
    run.mkdir(parents=True, exist_ok=True)
    lines = ['#{"t_start": 0, "env_id": "SpanHourglass-v0"}', "r,l,t,is_success,gap"]
    lines += [f"0.0,{length},{t},{s},{g}" for length, t, s, g in rows]
    (run / "0.monitor.csv").write_text("\n".join(lines) + "\n")


def _model_zip(path: Path, steps: int):
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("data", json.dumps({"num_timesteps": steps}))


def test_status_of_a_run_killed_after_a_checkpoint_and_its_continuation(tmp_path):
    seed_dir = tmp_path / "sacd" / "seed0"
    first = seed_dir / "sacd" / "SpanHourglass-v0_1"
    # 4 episodes of 5 steps; checkpoint at 10 steps; killed at 20 steps (no final model)
    _monitor(first, [(5, 1.0, True, 1), (5, 2.0, False, 2), (5, 3.0, True, 3), (5, 4.0, True, 4)])
    _model_zip(first / "rl_model_10_steps.zip", 10)
    assert ex.run_status(seed_dir, "sacd", "SpanHourglass-v0", False) == (10, None, first / "rl_model_10_steps.zip")
    exp = ex.EXPERIMENTS["exp2"]
    argv = ex.train_command(exp, "sacd", 0, 30 - 10, tmp_path, 10, first / "rl_model_10_steps.zip")
    assert argv[argv.index("-n") + 1] == "20"
    assert argv[argv.index("-i") + 1] == str(first / "rl_model_10_steps.zip")
    assert argv[argv.index("-f") + 1] == str(seed_dir)
    assert argv[argv.index("-conf") + 1].endswith("exp2_sacd.yml")
    # the continuation: rl-zoo records the checkpoint in args.yml; it logs from step 10 on
    second = seed_dir / "sacd" / "SpanHourglass-v0_2"
    _monitor(second, [(5, 1.5, True, 5), (5, 3.0, True, 6), (10, 5.0, False, 7)])
    (second / "SpanHourglass-v0").mkdir()
    (second / "SpanHourglass-v0" / "args.yml").write_text(
        f"!!python/object/apply:collections.OrderedDict\n- - - trained_agent\n    - {first}/rl_model_10_steps.zip\n"
    )
    _model_zip(second / "SpanHourglass-v0.zip", 30)
    assert ex.run_status(seed_dir, "sacd", "SpanHourglass-v0", False) == (
        30,
        second / "SpanHourglass-v0.zip",
        first / "rl_model_10_steps.zip",
    )
    episodes, wall = ex.joined_episodes(seed_dir, "sacd", "SpanHourglass-v0", False)
    # episodes after the checkpoint in the first folder (steps 15, 20) were trained over again: dropped
    np.testing.assert_array_equal(episodes[:, 0], [5, 10, 15, 20, 30])
    np.testing.assert_array_equal(episodes[:, 1], [1, 2, 5, 6, 7])
    assert wall == pytest.approx(4.0 + 5.0)  # monitor wall time of both folders (no harness record)
    (seed_dir / "train_wall.txt").write_text("20.0\n")  # only the continuation went through the harness
    assert ex.joined_episodes(seed_dir, "sacd", "SpanHourglass-v0", False)[1] == pytest.approx(9.0)
    (seed_dir / "train_wall.txt").write_text("100.5\n20.0\n")
    assert ex.joined_episodes(seed_dir, "sacd", "SpanHourglass-v0", False)[1] == pytest.approx(120.5)
    # a checkpoint being evaluated: the episodes and the clock stop at its step
    episodes, wall = ex.joined_episodes(seed_dir, "sacd", "SpanHourglass-v0", False, upto=20)
    np.testing.assert_array_equal(episodes[:, 0], [5, 10, 15, 20])
    assert wall == pytest.approx(4.0 + 3.0)  # the first folder whole, the second up to step 20


def test_a_run_stopped_with_ctrl_c_continues_from_its_newest_checkpoint(tmp_path, monkeypatch):
    from sb3_span.zoo import train

    run = tmp_path / "sacd" / "seed0" / "sacd" / "SpanHourglass-v0_1"
    _monitor(run, [(5, 1.0, True, 1)])
    _model_zip(run / "rl_model_20_steps.zip", 20)
    _model_zip(run / "rl_model_40_steps.zip", 40)
    _model_zip(run / "SpanHourglass-v0.zip", 47)  # rl-zoo saves the model when Ctrl-C stops it
    calls = []
    monkeypatch.setattr(train, "main", lambda argv: calls.append(argv) or 0)
    assert ex.train_all(ex.EXPERIMENTS["exp2"], ["sacd"], [0], 100, tmp_path, 20) == 0
    argv = calls[0]
    assert argv[argv.index("-i") + 1] == str(run / "rl_model_40_steps.zip") and argv[argv.index("-n") + 1] == "60"
    assert "-i" in (tmp_path / "sacd" / "seed0" / "commands.txt").read_text()
    calls.clear()
    assert ex.train_all(ex.EXPERIMENTS["exp2"], ["sacd"], [0], 47, tmp_path, 20) == 0
    assert calls == []  # 47 steps reached: finished


def test_no_runs_yet(tmp_path):
    assert ex.run_status(tmp_path, "sacd", "Span-v0", False) == (0, None, None)


def test_a_report_of_nothing_trained_is_refused_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "report"
    assert (
        ex.main(
            [
                "exp1",
                "--setups",
                "ppo_mask",
                "sacd",
                "--seeds",
                "0",
                "1",
                "--report-only",
                "-f",
                str(tmp_path / "logs"),
                "--out",
                str(out),
            ]
        )
        == 2
    )
    last = capsys.readouterr().err.strip().splitlines()[-1]  # after one "left out" line per (setup, seed)
    assert last.startswith("sb3-span-experiment: error: nothing to report: no model of ppo_mask, sacd (seeds 0 1) in ")
    assert not out.exists()


def test_decentralised_command_uses_the_parallel_env():
    exp = ex.EXPERIMENTS["exp1"]
    argv = ex.train_command(exp, "decentralised", 2, 500, Path("logs/exp1"), 100)
    assert argv[:2] == ["--marl", "independent"]
    assert "gap_range:(1,5)" in argv and "--env" not in argv


def test_experiment_end_to_end_then_finished_runs_are_not_trained_again(tmp_path, capsys):
    args = [
        "exp1",
        "--setups",
        "ppo_mask",
        "--seeds",
        "0",
        "-n",
        "64",
        "-f",
        str(tmp_path / "logs"),
        "--out",
        str(tmp_path / "out"),
        "--episodes-per-gap",
        "1",
    ]
    assert ex.main(args) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert len(results) == 1 and results[0]["setup"] == "ppo_mask" and results[0]["finished"]
    assert set(results[0]["per_gap"]) == {"1", "2", "3", "4", "5"}
    table = (tmp_path / "out" / "results.md").read_text()
    assert "| ppo_mask | 0 |" in table and "forced 1st action: hard" in table
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "| ppo_mask | none | 1 | " in summary
    assert "| paper: centralised SAC (~136k steps) |  |  |  |  | 0.96 | 0.57 |" in summary
    assert (tmp_path / "out" / "success_rate.png").stat().st_size > 0
    assert (tmp_path / "out" / "structures_ppo_mask.png").stat().st_size > 0
    capsys.readouterr()
    assert ex.main(args) == 0
    assert "ppo_mask seed 0: finished" in capsys.readouterr().out
    from sb3_span.zoo import plot

    png = tmp_path / "curves.png"
    assert (
        plot.main(
            ["--experiment", "exp1", "-f", str(tmp_path / "logs"), "--setups", "ppo_mask", "--seeds", "0", "-o", str(png)]
        )
        == 0
    )
    assert png.stat().st_size > 0
    # ship the agent, then the report from the shipped files alone gives the same table
    agents = tmp_path / "agents"
    assert ex.main([*args[:-4], "--export-agents", str(agents)]) == 0
    # exporting never trains, whatever -n says: no continued run folder appears
    more = ["exp1", "--setups", "ppo_mask", "--seeds", "0", "-n", "100000", "-f", str(tmp_path / "logs")]
    assert ex.main([*more, "--export-agents", str(agents)]) == 0
    assert [d.name for d in (tmp_path / "logs" / "ppo_mask" / "seed0" / "ppo_mask").iterdir()] == ["Span-v0_1"]
    capsys.readouterr()
    assert (
        ex.main(["exp1", "--setups", "ppo_mask", "--seeds", "1", "-f", str(tmp_path / "logs"), "--export-agents", str(agents)])
        == 2
    )
    assert "ppo_mask seed 1 has no finished run" in capsys.readouterr().err
    # every run is checked before anything is written: seed 0 is finished, but the refused export writes nothing
    refused = tmp_path / "refused"
    assert (
        ex.main(
            [
                "exp1",
                "--setups",
                "ppo_mask",
                "--seeds",
                "0",
                "1",
                "-f",
                str(tmp_path / "logs"),
                "--export-agents",
                str(refused),
            ]
        )
        == 2
    )
    assert "ppo_mask seed 1 has no finished run" in capsys.readouterr().err
    assert not refused.exists() or not any(refused.iterdir())
    target = agents / "ppo_mask" / "Span-v0_1"
    assert json.loads((agents / "index.json").read_text())["exp1/ppo_mask/seed0"]["path"] == "ppo_mask/Span-v0_1"
    assert {"Span-v0.zip", "history.csv", "Span-v0"} <= {p.name for p in target.iterdir()}
    assert (target / "Span-v0.zip").stat().st_size < (tmp_path / results[0]["model"]).stat().st_size
    from sb3_span.zoo.trained_agents import PROJECT_ROOT

    for record in (agents / "index.json", target / "Span-v0" / "args.yml", target / "Span-v0" / "config.yml"):
        assert str(PROJECT_ROOT) not in record.read_text(), record  # shipped records are relative
    import shutil

    shutil.rmtree(tmp_path / "logs")
    again = tmp_path / "again"
    assert (
        ex.main(
            [
                "exp1",
                "--setups",
                "ppo_mask",
                "--seeds",
                "0",
                "--report-only",
                "--agents",
                str(agents),
                "--out",
                str(again),
                "--episodes-per-gap",
                "1",
            ]
        )
        == 0
    )
    shipped = json.loads((again / "results.json").read_text())[0]
    assert shipped["per_gap"] == results[0]["per_gap"] and shipped["steps"] == results[0]["steps"]
    assert (again / "success_rate.png").stat().st_size > 0


def test_unknown_setup_is_named(capsys):
    with pytest.raises(SystemExit):
        ex.main(["exp1", "--setups", "sacd_demos"])
    assert (
        "unknown setups ['sacd_demos'] for exp1; allowed: sacd, a2c_mask, ppo_mask, decentralised" in capsys.readouterr().err
    )


@pytest.mark.parametrize("flag", ["-n", "--save-freq", "--episodes-per-gap"])
def test_non_positive_counts_are_named(flag, capsys):
    with pytest.raises(SystemExit):
        ex.main(["exp1", flag, "0"])
    assert f"{flag} 0 is not allowed; allowed: an integer >= 1" in capsys.readouterr().err


def test_plot_experiment_names_bad_setups_and_empty_folders(tmp_path, capsys):
    from sb3_span.zoo import plot

    with pytest.raises(SystemExit):
        plot.main(["--experiment", "exp2", "--setups", "decentralised"])
    allowed = "allowed: sacd, sacd_demos, sacd_explore, sacd_demos_1_10, sacd_material,"
    assert f"unknown setups ['decentralised'] for exp2; {allowed}" in capsys.readouterr().err
    assert plot.main(["--experiment", "exp1", "-f", str(tmp_path), "-o", str(tmp_path / "x.png")]) == 2
    assert "no training runs of" in capsys.readouterr().err


def test_jobs_train_seeds_at_once_in_separate_processes(tmp_path, capsys):
    logs = tmp_path / "logs"
    args = ["exp1", "--setups", "ppo_mask", "--seeds", "0", "1", "-n", "256", "-f", str(logs), "--jobs", "2", "--train-only"]
    assert ex.main(args) == 0
    assert not (tmp_path / "out").exists()  # --train-only writes no report
    spans = []
    for seed in (0, 1):
        seed_dir = logs / "ppo_mask" / f"seed{seed}"
        steps, final, _ = ex.run_status(seed_dir, "ppo_mask", "Span-v0", False)
        assert final is not None and steps >= 256
        assert "--num-threads 1" in (seed_dir / "commands.txt").read_text()
        assert (seed_dir / "train.log").stat().st_size > 0
        monitor = next(seed_dir.glob("ppo_mask/Span-v0_1/*.monitor.csv"))
        start = json.loads(monitor.read_text().splitlines()[0][1:])["t_start"]
        spans.append((start, start + float(monitor.read_text().splitlines()[-1].split(",")[2])))
    # the two runs overlapped in time: they ran side by side, not one after the other
    assert spans[0][0] < spans[1][1] and spans[1][0] < spans[0][1]
    capsys.readouterr()
    assert ex.main(args) == 0
    out = capsys.readouterr().out
    assert "ppo_mask seed 0: done" in out and "ppo_mask seed 1: done" in out
    assert "seed 1: finished (" in (logs / "ppo_mask" / "seed1" / "train.log").read_text()  # not trained again


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--jobs", "0"], "--jobs 0 is not allowed"),
        (["--report-only", "--train-only"], "exclude each other"),
        (["--export-agents", "x", "--train-only"], "exclude each other"),
        (["--agents", "x"], "it needs --report-only"),
        (["--report-only", "--agents", "nowhere"], "--agents: nowhere is not a trained-agents folder"),
    ],
)
def test_bad_jobs_and_exclusive_modes_are_named(flags, message, capsys):
    with pytest.raises(SystemExit) as exc:
        ex.main(["exp1", *flags])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def _args_yml(run: Path, trained_agent: str):
    folder = run / run.name.rsplit("_", 1)[0]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "args.yml").write_text(
        f"!!python/object/apply:collections.OrderedDict\n- - - algo\n    - sacd\n  - - trained_agent\n    - {trained_agent}\n"
    )


def test_plot_joins_continued_runs_into_one_history_and_keeps_the_longer_seed(tmp_path, capsys):
    from sb3_span.zoo import plot
    from sb3_span.zoo.run_folders import chain_episodes, run_chains

    base = tmp_path / "logs" / "sacd"
    first, second, other = (base / f"Span-Easy-v0_{i}" for i in (1, 2, 3))
    _monitor(first, [(100, 1, 1, 1), (100, 2, 0, 2), (100, 3, 1, 1)])  # (l, t, success, gap): steps 100, 200, 300
    _args_yml(first, "''")
    _monitor(second, [(50, 4, 1, 2), (50, 5, 1, 1)])  # continued from step 200: steps 250, 300
    _args_yml(second, str(first / "rl_model_200_steps.zip"))
    _monitor(other, [(150, 1, 0, 1)] * 6)  # another seed, from scratch, to step 900
    _args_yml(other, "''")
    chains = run_chains([first, second, other])
    assert [[(run.name, start) for run, start in chain] for chain in chains] == [
        [("Span-Easy-v0_1", 0), ("Span-Easy-v0_2", 200)],
        [("Span-Easy-v0_3", 0)],
    ]
    episodes, walls = chain_episodes(chains[0])
    assert walls == [3.0, 5.0]  # each folder's Monitor time, the first's past step 200 included
    np.testing.assert_array_equal(episodes[:, 0], [100, 200, 250, 300])  # step 300 of the first folder: redone
    np.testing.assert_array_equal(episodes[:, 2], [1, 0, 1, 1])
    png = tmp_path / "curves.png"
    assert plot.main(["--algo", "sacd", "--env", "Span-Easy-v0", "-f", str(tmp_path / "logs"), "-o", str(png)]) == 0
    assert png.stat().st_size > 0
    # two histories, and the band runs to the longer one's end, where only that one counts
    grid, mean, low, high = plot.band_values(
        [(np.array([0.0, 300.0]), np.array([1.0, 1.0])), (np.array([0.0, 900.0]), np.array([0.0, 0.0]))]
    )
    assert grid[-1] == 900
    assert mean[0] == 0.5 and (low[0], high[0]) == (0.0, 1.0)
    assert mean[-1] == 0.0 and low[-1] == high[-1] == 0.0


def test_a_seed_folder_with_two_unrelated_histories_is_refused(tmp_path):
    seed_dir = tmp_path / "sacd" / "seed0"
    for i in (1, 2):
        run = seed_dir / "sacd" / f"SpanHourglass-v0_{i}"
        _monitor(run, [(10, 1, 1, 1)])
        _args_yml(run, "''")
    with pytest.raises(ValueError, match="2 separate training histories"):
        ex.joined_episodes(seed_dir, "sacd", "SpanHourglass-v0", False)


def test_summary_gives_min_median_max_over_seeds():
    exp = ex.EXPERIMENTS["exp1"]
    rows = [
        {"setup": "sacd", "seed": k, "steps": 100, "wall_s": 60.0 * (k + 1), "per_category": {"easy": e, "hard": h}}
        for k, (e, h) in enumerate([(1.0, 0.0), (0.5, 1 / 3), (1.0, 1.0)])
    ]
    table = ex.summary_table(exp, rows)
    assert "| sacd | none | 3 | 100 | 2 | 0.50 / 1.00 / 1.00 | 0.00 / 0.33 / 1.00 |" in table
    assert "| sacd | none | 1 | 100 | 1 | 1.00 | 0.00 |" in ex.summary_table(exp, rows[:1])


def test_the_planner_output_a_setup_trains_with_is_read_from_its_hyperparameter_file():
    exp2 = ex.EXPERIMENTS["exp2"]
    evaluated = "ablation, planner designs of gaps 1-19: the evaluated gaps' answers"
    assert ex.planner_input(exp2, "sacd_demos") == evaluated
    assert ex.planner_input(exp2, "sacd_material") == evaluated
    assert ex.planner_input(exp2, "sacd_demos_tf4") == evaluated  # -params do not change the callbacks
    assert ex.planner_input(exp2, "sacd_demos_1_10") == "ablation, planner designs of gaps 1-10; 11-19 unseen"
    for setup in ("sacd", "sacd_explore", "a2c_mask"):
        assert ex.planner_input(exp2, setup) == "none"
    # issue #26's headline recipe: nothing of the planner anywhere in its file
    text = (HYPERPARAMS_DIR / exp2.setups["sacd_explore"]["conf"]).read_text()
    assert "planner" not in text.split("SpanHourglass-v0:")[1] and "plans" not in text.split("SpanHourglass-v0:")[1]


def test_the_forced_first_action_test_counts_in_the_experiments_own_categories():
    """An experiment whose categories are not its env's (the wide experiment's trained / held_out / beyond):
    the Figure-14 test files each forced episode under the experiment's category of its gap."""
    import gymnasium as gym

    from sb3_span import SACD
    from sb3_span.zoo.experiments.evaluation import evaluate
    from sb3_span.zoo.experiments.registry import Experiment

    exp = Experiment("SpanHourglass-v0", {}, {"near": (1, 2), "far": (3, 3)}, robust_gaps=(1,))
    model = SACD("MultiInputPolicy", gym.make("SpanHourglass-v0"), buffer_size=100, seed=0, policy_kwargs={"net_arch": [8]})
    out = evaluate(exp, model, episodes_per_gap=1, first_actions=True)
    assert set(out["per_category"]) == {"near", "far"} and set(out["forced_first_action"]) == {"near", "far"}
    assert out["forced_first_action"]["near"][1] > 0 and out["forced_first_action"]["far"][1] == 0
