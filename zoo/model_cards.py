"""Model cards and the records the Hugging Face Hub layout of rl-zoo asks for, written for every shipped agent.

For each agent of a trained-agents folder (``index.json``) this writes, generated from the committed reports
(``docs/experiments/<experiment>/**/results.json``), never typed:

* ``README.md``: a model card whose YAML front matter holds the Hub's ``model-index`` metadata (the greedy
  success per difficulty category as metrics) and whose text says what the agent is: setup, seed, training
  steps and wall time, what of the exact planner it was trained with, how to replay it (and, where the agent
  folder has its ``replay.gif``, that picture: ``python -m sb3_span.zoo.trained_agents gif`` writes it);
* ``results.json``: the greedy evaluation of the report (per category, per gap, episodes);
* ``env_kwargs.yml``: the env kwargs it was trained with, beside rl-zoo's ``config.yml`` and ``args.yml``
  (in ``<env>/``, where rl-zoo's ``load_from_hub`` puts them). A decentralised run (``--marl``), whose folder is
  flat, gets all three beside its ``marl.json``: ``config.yml`` its hyperparameters and ``args.yml`` its
  command's arguments, both read from that manifest, in rl-zoo's format.

:func:`stage_for_hub` lays one agent out as rl-zoo's ``push_to_hub`` does (``<algo>-<env>.zip``, ``config.yml``,
``args.yml``, ``env_kwargs.yml``, ``train_eval_metrics.zip``, ``results.json``, ``README.md`` at the top; the
replay as ``replay.gif``, where rl-zoo records a ``replay.mp4``; a decentralised run with one model for both arms
adds its ``marl.json``, one with a model per arm is refused: the layout holds one model), so
publishing is one ``huggingface-cli upload ORG/<algo>-<env> FOLDER`` for whoever has an account; nothing
uploads from here. ``python -m sb3_span.zoo.model_cards write|stage`` runs both.
"""

from __future__ import annotations

import argparse
import ast
import io
import json
import shutil
import sys
import zipfile
from collections import OrderedDict
from pathlib import Path
from typing import Any

import yaml

from sb3_span.envs.cli_errors import check_output_dir, error_boundary
from sb3_span.envs.constants import PARALLEL_ENV as MARL_ENV
from sb3_span.zoo.enjoy import saved_env_kwargs
from sb3_span.zoo.experiments import EXPERIMENTS, TRAINED_AGENTS, planner_input
from sb3_span.zoo.run_folders import MARL_MANIFEST
from sb3_span.zoo.trained_agents import (
    PROJECT_ROOT,
    REPLAY_GIF,
    check_trained_agents_folder,
    is_acting_only,
    replay_gap,
    run_path_parts,
)

#: Where the reports that the cards quote lie (each experiment's main report first, then its sub-reports).
REPORTS = PROJECT_ROOT / "docs" / "experiments"


def reported_row(exp_name: str, setup: str, seed: int, reports: Path = REPORTS) -> dict[str, Any]:
    """The row of (setup, seed) in the experiment's reports: its main ``results.json``, else a sub-report's."""
    folder = reports / exp_name
    for path in [folder / "results.json", *sorted(folder.glob("*/results.json"))]:
        if path.exists():
            row = next((r for r in json.loads(path.read_text()) if r["setup"] == setup and r["seed"] == seed), None)
            if row is not None:
                return row
    raise ValueError(
        f"{exp_name}/{setup}/seed{seed} is shipped but in no report under {folder}: report it first "
        f"(sb3-span-experiment {exp_name} --setups {setup} --report-only --agents ...)"
    )


def env_kwargs_of(folder: Path, env_name: str) -> dict[str, Any]:
    """The env kwargs an agent was trained with: rl-zoo's records, or a decentralised run's manifest."""
    if env_name == MARL_ENV:
        return dict(json.loads((folder / MARL_MANIFEST).read_text())["env_kwargs"])
    return saved_env_kwargs(folder, env_name)


def _metadata(algo: str, env_id: str, row: dict[str, Any], categories: dict[str, tuple[int, int]]) -> dict[str, Any]:
    metrics = [
        {
            "type": f"greedy_success_{cat}",
            "value": round(float(value), 4),
            "name": f"greedy success, {cat} (gaps {categories[cat][0]}-{categories[cat][1]})",
        }
        for cat, value in row["per_category"].items()
    ]
    return {
        "library_name": "stable-baselines3",
        "tags": [env_id, "reinforcement-learning", "stable-baselines3", "sb3-span", "action-masking"],
        "model-index": [
            {
                "name": algo.upper(),
                "results": [
                    {
                        "task": {"type": "reinforcement-learning", "name": "reinforcement-learning"},
                        "dataset": {"name": env_id, "type": env_id},
                        "metrics": metrics,
                    }
                ],
            }
        ],
    }


def model_card(key: str, entry: dict[str, Any], row: dict[str, Any], acting_only: bool = False, replay: bool = False) -> str:
    """The ``README.md`` of one shipped agent: model-index front matter, then what it is and how to replay it
    (with ``replay``, the picture of its :data:`~sb3_span.zoo.trained_agents.REPLAY_GIF` beside it)."""
    exp_name, setup, seed_text = key.split("/")
    exp = EXPERIMENTS[exp_name]
    algo, env_name, _ = run_path_parts(entry["path"])
    env_id = exp.env_id
    front = yaml.safe_dump(_metadata(algo, env_id, row, exp.categories), sort_keys=False)
    per_cat = " | ".join(f"{cat} {value:.2f}" for cat, value in row["per_category"].items())
    bridged = sorted(int(g) for g, v in row["per_gap"].items() if v)
    seed = int(seed_text[len("seed") :])
    faces = (
        "one policy per arm, each acting from its own observation (PettingZoo env span_parallel_v0)"
        if env_name == MARL_ENV
        else "one agent driving both arms turn by turn"
    )
    lines = [
        "---",
        front.rstrip(),
        "---",
        "",
        f"# {algo.upper()} designing spans on {env_id} ({key})",
        "",
        f"An agent of sb3-span (experiment `{exp_name}`, setup `{setup}`, training seed "
        f"{seed}): {faces}. It places hexagon{' and hourglass' if 'Hourglass' in env_id else ''} blocks until a "
        "span links the two bases and stands, judged by a rigid-block equilibrium LP.",
        "",
        f"* training: {entry['steps']:,} environment steps, {entry['wall_s'] / 60:.0f} min wall on one CPU core",
        f"* planner output in training: {planner_input(exp, setup)}",
        f"* greedy success (one episode per gap): {per_cat}",
        f"* gaps bridged: {', '.join(map(str, bridged)) or 'none'} of {min(exp.gaps)}-{max(exp.gaps)}",
        "",
        "## Replay",
        "",
        *(
            [
                f"![the greedy episode of gap {replay_gap(row['per_gap'])}, step by step]({REPLAY_GIF})",
                "",
                f"`{REPLAY_GIF}`: its greedy episode of gap {replay_gap(row['per_gap'])} "
                f"({'the widest it bridges' if bridged else 'it bridges none'}), step by step "
                f"(`python -m sb3_span.zoo.trained_agents gif {key}`).",
                "",
            ]
            if replay
            else []
        ),
        "```bash",
        f"sb3-span-enjoy --setup {exp_name}/{setup} --seed {seed}   # the shipped copy (pip install sb3-span)",
        "```",
        "",
        "From the Hub (rl-zoo's layout; replay with `sb3-span-enjoy`, which applies the action masks that "
        "`rl_zoo3.enjoy` does not):",
        "",
        "```bash",
        f"python -m rl_zoo3.load_from_hub --algo {algo} --env {env_name} -orga ORG -f logs/",
        f"sb3-span-enjoy --algo {algo} --env {env_name} -f logs/",
        "```",
        "",
        "## Training command",
        "",
        "```bash",
        *entry.get("commands", []),
        "```",
        "",
    ]
    if acting_only:
        lines += [
            "The model is saved for acting (the actor without its critics): it predicts, and refuses to "
            "learn; continue training from a full checkpoint instead.",
            "",
        ]
    return "\n".join(lines)


def records(folder: Path = TRAINED_AGENTS, reports: Path = REPORTS) -> dict[Path, str]:
    """The text of ``README.md``, ``results.json`` and ``env_kwargs.yml`` of every agent of ``folder``. Every
    agent's row must be in a report."""
    index = check_trained_agents_folder(folder)
    files: dict[Path, str] = {}
    for key, entry in sorted(index.items()):
        exp_name, setup, seed_text = key.split("/")
        row = reported_row(exp_name, setup, int(seed_text[len("seed") :]), reports)
        target = folder / entry["path"]
        env_name = run_path_parts(entry["path"])[1]
        results = {
            "key": key,
            "per_category": row["per_category"],
            "per_gap": row["per_gap"],
            "is_deterministic": True,
            "n_eval_episodes": len(row["per_gap"]),
            "steps": row["steps"],
        }
        kwargs_dir = target if env_name == MARL_ENV else target / env_name
        models = sorted(target.glob("*.zip"))
        acting_only = bool(models) and all(is_acting_only(m) for m in models)
        files[target / "README.md"] = model_card(key, entry, row, acting_only, (target / REPLAY_GIF).exists())
        files[target / "results.json"] = json.dumps(results, indent=1) + "\n"
        files[kwargs_dir / "env_kwargs.yml"] = yaml.safe_dump(_plain(env_kwargs_of(target, env_name)))
        if env_name == MARL_ENV:
            files.update(marl_zoo_records(target))
    return files


def marl_zoo_records(target: Path) -> dict[Path, str]:
    """rl-zoo's ``config.yml`` (the hyperparameters) and ``args.yml`` (the command's arguments) of the decentralised
    run in ``target``, both from its ``marl.json``, written as rl-zoo writes them (an ``OrderedDict`` dump)."""
    manifest = json.loads((target / MARL_MANIFEST).read_text())
    hyperparams = manifest.get("hyperparams", {})
    if isinstance(hyperparams, str):  # the manifest keeps str() of the hyperparameters
        try:
            hyperparams = ast.literal_eval(hyperparams) if hyperparams else {}
        except (ValueError, SyntaxError):  # a class or callable in them: rl-zoo would write it as a string too
            hyperparams = {"hyperparams": hyperparams}
    args = {
        "algo": manifest["algo"],
        "env": manifest["env"],
        "env_kwargs": _plain(manifest["env_kwargs"]),
        "marl": manifest["mode"],
        "n_timesteps": manifest["num_timesteps"],
        "seed": manifest["seed"],
    }
    if manifest.get("teacher"):
        args["teacher"] = manifest["teacher"]
    return {
        target / "config.yml": yaml.dump(OrderedDict(sorted(_plain(hyperparams).items()))),
        target / "args.yml": yaml.dump(OrderedDict(sorted(args.items()))),
    }


def write_records(folder: Path = TRAINED_AGENTS, reports: Path = REPORTS) -> list[Path]:
    """Write :func:`records` (all of them computed before the first is written); :return: the files."""
    files = records(folder, reports)
    for path, text in files.items():
        path.write_text(text)
    return list(files)


def _plain(value: Any) -> Any:
    """Tuples as lists, so that ``yaml.safe_dump`` writes plain YAML."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def stage_for_hub(folder: Path, key: str, out: Path) -> Path:
    """Lay the shipped agent ``key`` of ``folder`` out as rl-zoo's ``push_to_hub`` uploads it; :return: ``out``."""
    index = check_trained_agents_folder(folder)
    if key not in index:
        raise ValueError(f"{key!r} is not an agent of {folder}; agents: {', '.join(sorted(index))}")
    path = index[key]["path"]
    algo, env_name, _ = run_path_parts(path)
    source = folder / path
    # rl-zoo's records lie in <env>/; a decentralised run's beside its marl.json, and its one model is required
    records_dir, extra = (source, [MARL_MANIFEST]) if env_name == MARL_ENV else (source / env_name, [])
    if env_name == MARL_ENV and not (source / f"{env_name}.zip").exists():
        models = ", ".join(m.name for m in sorted(source.glob("*.zip")))
        raise ValueError(
            f"{key} is a decentralised run with one model per arm ({models}): rl-zoo's Hub layout holds one model"
        )
    check_output_dir("--out", out)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source / f"{env_name}.zip", out / f"{algo}-{env_name}.zip")
    for name in ("config.yml", "args.yml", "env_kwargs.yml"):
        shutil.copyfile(records_dir / name, out / name)
    for name in extra:
        shutil.copyfile(source / name, out / name)
    for name in ("results.json", "README.md", REPLAY_GIF):
        if name != REPLAY_GIF or (source / name).exists():
            shutil.copyfile(source / name, out / name)
    buffer = io.BytesIO()  # the training episodes, as load_from_hub unpacks them into the run folder
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(source / "history.csv", arcname="history.csv")
    (out / "train_eval_metrics.zip").write_bytes(buffer.getvalue())
    return out


@error_boundary("sb3-span-model-cards")
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sb3_span.zoo.model_cards", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    write = sub.add_parser("write", help="write README.md, results.json and env_kwargs.yml of every shipped agent")
    write.add_argument("--agents", type=Path, default=TRAINED_AGENTS, help="trained-agents folder (default: shipped)")
    stage = sub.add_parser("stage", help="lay one agent out for `huggingface-cli upload`")
    stage.add_argument("key", help="the agent, e.g. exp2/sacd_explore/seed0")
    stage.add_argument("out", type=Path, help="folder to write (e.g. out/hub/sacd-SpanHourglass-v0)")
    stage.add_argument("--agents", type=Path, default=TRAINED_AGENTS, help="trained-agents folder (default: shipped)")
    args = p.parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.command == "write":
        print(f"wrote {len(write_records(args.agents))} files")
    else:
        out = stage_for_hub(args.agents, args.key, args.out)
        print(f"staged {args.key} in {out}; publish with: huggingface-cli upload ORG/{out.name} {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
