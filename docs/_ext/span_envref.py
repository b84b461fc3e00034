"""Sphinx extension: write the environment reference tables from the code before the build reads sources.

The fragments go to ``docs/_generated/`` (git-ignored, excluded from the document list) and the pages pull
them in with MyST's ``{include}`` directive. Everything that can be read from the code is read from it:
the registry (:data:`sb3_span.envs.ENV_IDS`), the keyword arguments and defaults of
:class:`~sb3_span.envs.task.SpanTask` and the env classes (``inspect.signature``), the
:class:`~sb3_span.envs.rewards.Rewards` fields, :data:`~sb3_span.envs.observation.CHANNELS`, the termination constants
with their ``#:`` comments, the spaces (from instantiated envs) and the ``info`` keys (from a real episode).

The prose for names that have no docstring lives in the dicts below. The build **fails** when such a dict
misses a name that the code has, or keeps one that the code dropped, so the tables cannot drift.
"""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

from sphinx.errors import ExtensionError
from sphinx.pycode import ModuleAnalyzer

#: Meaning of every SpanTask keyword argument (checked against its signature).
TASK_KWARGS = {
    "n_cols": "grid width in lattice columns (cells with 0 <= x < n_cols); an integer in [3, 100]",
    "n_rows": "grid height in lattice rows (0 <= y < n_rows); row 0 holds the bases; an integer in [2, 100]",
    # {block_types}: the names of sb3_span.envs.blocks.BLOCK_CELLS, filled in by kwargs_table
    "block_types": "block types the agent may place, a subset of {block_types} (in action-encoding order)",
    "support": '`"any"`: a new block goes against any base or placed block (experiment 1); '
    '`"last"`: only against the last placed block (experiment 2)',
    "layout": '`"centred"`: two bases of about equal width around the gap; '
    '`"long_left"`: a long left base and a single right triangle (the paper code\'s experiment-2 grid)',
    "start": 'with `support="last"`: the base the first block goes against (`"left"` or `"right"`)',
    "gap_range": "(lo, hi), inclusive: each reset draws the gap uniformly from it (unless `options={'gap': g}`)",
    "max_steps": "placements per episode before truncation; an integer in [1, 500] (and at most 200,000 actions in all)",
    "mu": "Coulomb friction coefficient of every contact, a number in [0, 1e6] (HiGHS gives every verdict up to "
    "1e7 on the planner's designs, none for some from 1e8)",
    "kernel": "safety kernel κ: fraction of each contact side removed (κ/2 at each end)",
    "robot_force": "bound on each force component of a hold, in block-triangle weights; a number in [0, 1e9]",
    "robot_torque": "bound on the torque of a hold (0: arms apply no torque); a number in [0, 1e9]",
    "rewards": "reward weights: a {class}`~sb3_span.envs.rewards.Rewards` or a dict of its fields (see below), each a "
    "finite number with |weight| <= 1e6",
    "categories": "name -> (lo, hi) gap ranges reported as `info['category']`: string names, integer ranges inside "
    "the gaps the grid holds, no two overlapping (default: one category `all`)",
    "mask_unstable": "also mask placements after which the other arm could not release (one LP per candidate), and "
    "every placement of an arm whose own release would collapse the structure now (with simultaneous "
    "arms, where an arm may place twice in a row)",
    "live_load": "None (default) or `dict(force=F, positions='top')`: a finished span must also carry a vertical "
    "point load F (triangle weights) at each top-surface point between the bases, one load case at a "
    "time, else the episode ends `overloaded` ({mod}`sb3_span.envs.live_load`); masks are unchanged",
}

#: Meaning of every Rewards field (checked against the dataclass).
REWARDS = {
    "collapse": "the step's whole reward when a release collapses the structure (also used for an invalid action)",
    "placement": "per placed block",
    "closer": "once per step, if the free distance between the two sides strictly decreased",
    "contact_side": "per side of the new block that touches a base or a block",
    "success": "added on success",
    "closer_per_width": "per triangle width the free distance shrank in the step (0 = off, the paper's rules; "
    "material-aware: the same total for every design of a gap)",
    "success_per_block": "added to the success bonus per block of the finished design (0 = off; negative: a material cost)",
    "dead_end": "added when no arm may place anything next (the acting arm, when arms alternate)",
    "collision": "decentralised env: the step's whole reward when both arms place overlapping blocks",
    "keep_holding": "decentralised env: per arm that keeps holding a block instead of placing",
    "overloaded": "with `live_load`: added instead of `success` when the finished span falls under a load case",
}

#: Meaning of every observation feature (checked against FEATURES); each is an (up, down) channel pair.
FEATURES = {
    "occupied": "the cell belongs to a base or a block",
    "side_0": "side d = 0 of the cell is an outer side of its piece",
    "side_1": "side d = 1 of the cell is an outer side of its piece",
    "side_2": "side d = 2 of the cell is an outer side of its piece",
    "last_block": "the cell belongs to the last placed block",
    "ground": "the cell belongs to a base",
    "held_arm_0": "the cell belongs to the block arm 0 holds",
    "held_arm_1": "the cell belongs to the block arm 1 holds",
    "turn": "constant plane: the acting arm (0 or 1); in the decentralised env, the observing arm",
    "left_region": "the cell is connected to the left base by side contacts",
    "right_region": "the cell is connected to the right base by side contacts",
}

#: Reward of a step that ends with each termination (checked against TERMINATIONS).
TERMINATION_REWARD = {
    "success": "step terms + `success`",
    "collapse": "`collapse` (replaces the step terms)",
    "truncated": "step terms (no penalty; `truncated=True`, `terminated=False`)",
    "invalid": "`collapse`",
    "dead_end": "step terms + `dead_end`",
    "collision": "`collision` (replaces the step terms)",
    "overloaded": "step terms + `overloaded` (with `live_load`; `info['overloaded_at']` names the failing load case)",
}

#: Meaning of every info key of the Gymnasium env (checked against a real episode).
INFO = {
    "is_success": "True on the step that completes a freestanding spanning structure (SB3's success key)",
    "gap": "the episode's gap, in triangle widths",
    "category": "the gap's difficulty category (`categories` kwarg)",
    "n_blocks": "blocks placed so far",
    "termination": "None while the episode runs, else one of the termination reasons below",
    "acting_arm": "the arm whose turn it is next",
    "start_steps": "actions of the start design the episode began from (`reset(options={'gap': g, 'actions': [...]})`); "
    "0 from the bare grounds",
    "margin": "stability margin λ* (see `compute_margin`; `inf` when it exceeds 1000)",
}

#: Meaning of the env-level keyword arguments of the Gymnasium env without a ``:param:`` entry.
_GENERATED = "_generated"


def _check(name: str, documented: dict, actual) -> None:
    actual = list(actual)
    missing = [a for a in actual if a not in documented]
    stale = [d for d in documented if d not in actual]
    if missing or stale:
        raise ExtensionError(
            f"docs/_ext/span_envref.py: {name} is out of date with the code: "
            f"undocumented {missing}, no longer in the code {stale}"
        )


def _cell(v) -> str:
    return str(v).replace("|", "\\|")


def _table(header: list[str], rows: list[list]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(out) + "\n"


def _params(doc: str) -> dict[str, str]:
    """``:param name: text`` entries of a reST docstring (continuation lines joined)."""
    out, current = {}, None
    for line in inspect.cleandoc(doc or "").splitlines():
        s = line.strip()
        if s.startswith(":param "):
            name, _, text = s[len(":param ") :].partition(":")
            current = name.strip()
            out[current] = text.strip()
        elif current and s and not s.startswith(":"):
            out[current] += " " + s
        else:
            current = None
    return out


def _rst_roles_to_myst(text: str) -> str:
    # ":class:`x`" -> "{class}`x`"
    import re

    return re.sub(r":(\w+):`", r"{\1}`", text)


def env_ids() -> str:
    from sb3_span.envs import ENV_IDS
    from sb3_span.envs.span_env import SpanningEnv

    rows = []
    for env_id, kw in ENV_IDS.items():
        env = SpanningEnv(**kw)
        lo, hi = kw["gap_range"]
        rows.append(
            [
                f"`{env_id}`",
                f"{lo}-{hi}",
                ", ".join(kw["block_types"]),
                kw["support"],
                kw["layout"] + (f" (start {kw.get('start', 'right')})" if kw["support"] == "last" else ""),
                f"{kw['n_cols']} x {kw['n_rows']}",
                kw["max_steps"],
                f"Discrete({env.action_space.n})",
                f"`{env.action_shape}`",
                f"`{env.observation_space['observation'].shape}`",
            ]
        )
    return _table(
        [
            "id",
            "gaps",
            "blocks",
            "support",
            "layout",
            "grid (cols x rows)",
            "max_steps",
            "action space",
            "`action_shape`",
            "observation",
        ],
        rows,
    )


def kwargs_table() -> str:
    from sb3_span.envs.blocks import BLOCK_CELLS
    from sb3_span.envs.registration import EXPERIMENT_1, EXPERIMENT_2, task_kwarg_names
    from sb3_span.envs.span_env import SpanningEnv
    from sb3_span.envs.task import SpanTask

    types = ", ".join(f"`{t}`" for t in BLOCK_CELLS)
    task_sig = inspect.signature(SpanTask.__init__).parameters
    names = list(task_kwarg_names())  # what users pass; the turn structure (`arms`) is the face's
    _check("TASK_KWARGS", TASK_KWARGS, names)
    env_sig = inspect.signature(SpanningEnv.__init__).parameters
    env_doc = _params(SpanningEnv.__doc__)
    rows = []
    for n, p in env_sig.items():
        if n in ("self", "task_kwargs"):
            continue
        if n not in env_doc:
            raise ExtensionError(f"SpanningEnv.__init__ parameter {n!r} has no :param: entry in the class docstring")
        rows.append([f"`{n}`", f"`{p.default!r}`", "", "", _rst_roles_to_myst(env_doc[n])])
    for n in names:
        default = task_sig[n].default
        e1 = EXPERIMENT_1.get(n, default)
        e2 = EXPERIMENT_2.get(n, default)
        fmt = lambda v: f"`{list(v) if isinstance(v, tuple) else v!r}`"  # noqa: E731
        rows.append([f"`{n}`", fmt(default), fmt(e1), fmt(e2), TASK_KWARGS[n].replace("{block_types}", types)])
    return _table(["kwarg", "class default", "`Span-*`", "`SpanHourglass-*`", "meaning"], rows)


def rewards_table() -> str:
    from sb3_span.envs.rewards import Rewards

    fields = dataclasses.fields(Rewards)
    _check("REWARDS", REWARDS, [f.name for f in fields])
    return _table(["weight", "default", "when"], [[f"`{f.name}`", f"{f.default:+g}", REWARDS[f.name]] for f in fields])


def channels_table() -> str:
    from sb3_span.envs import observation as ob

    _check("FEATURES", FEATURES, ob.FEATURES)
    rows = []
    for i, f in enumerate(ob.FEATURES):
        up, down = ob.channel(i, 0), ob.channel(i, 1)
        rows.append([f"{up}, {down}", f"`{ob.CHANNELS[up]}`, `{ob.CHANNELS[down]}`", FEATURES[f]])
    return _table(["channels", "names", "1 where"], rows)


def terminations_table() -> str:
    from sb3_span.envs import constants

    docs = ModuleAnalyzer.for_module("sb3_span.envs.constants").find_attr_docs()
    values = list(constants.TERMINATIONS)
    _check("TERMINATION_REWARD", TERMINATION_REWARD, values)
    name_of = {getattr(constants, n): n for n in dir(constants) if n.isupper() and getattr(constants, n) in values}
    rows = []
    for v in values:
        const = name_of[v]
        doc = " ".join(docs.get(("", const), ["(undocumented)"])).strip()
        rows.append([f'`"{v}"`', f"`constants.{const}`", doc, TERMINATION_REWARD[v]])
    return _table(["`info['termination']`", "constant", "meaning", "reward of that step"], rows)


def categories_table() -> str:
    from sb3_span.envs import constants

    rows = []
    for name in ("CATEGORIES_EXP1", "CATEGORIES_EXP2"):
        for cat, (lo, hi) in getattr(constants, name).items():
            rows.append([f"`constants.{name}`", f"`{cat}`", f"{lo}-{hi}"])
    return _table(["table", "category", "gaps"], rows)


def info_table() -> str:
    import numpy as np

    from sb3_span.envs.span_env import SpanningEnv

    env = SpanningEnv(compute_margin="always", gap_range=(2, 2))
    obs, info = env.reset(seed=0)
    keys = list(info)
    _, _, _, _, info = env.step(int(np.flatnonzero(obs["action_mask"])[0]))
    keys += [k for k in info if k not in keys]
    _check("INFO", INFO, keys)
    return _table(["key", "meaning"], [[f"`{k}`", INFO[k]] for k in keys])


def parallel_table() -> str:
    from sb3_span.envs import span_parallel_v0

    env = span_parallel_v0.parallel_env()
    _, infos = env.reset(seed=0)
    a = env.possible_agents[0]
    rows = [
        ["`metadata`", f"`{env.metadata}`"],
        ["agents", ", ".join(f"`{x}`" for x in env.possible_agents)],
        ["action space (each agent)", f"`{env.action_space(a)}`; action `{env.keep_holding}` = keep holding"],
        ["observation space (each agent)", f"`{env.observation_space(a)}`"],
        ["`state()`", f"`{env.state_space}` (the grid seen with the turn plane 0)"],
        ["info keys", ", ".join(f"`{k}`" for k in infos[a])],
    ]
    return _table(["", ""], rows)


FRAGMENTS = {
    "env_ids.md": env_ids,
    "env_kwargs.md": kwargs_table,
    "rewards.md": rewards_table,
    "channels.md": channels_table,
    "terminations.md": terminations_table,
    "categories.md": categories_table,
    "info.md": info_table,
    "parallel.md": parallel_table,
}


def write_fragment(srcdir: str | Path, name: str, text: str, writer: str) -> Path | None:
    """Write ``srcdir/_generated/<name>`` with a do-not-edit header naming ``writer``, only when its content
    changed (an unchanged file keeps its time stamp, so Sphinx does not rebuild the pages including it).

    :return: the path when it was written, else None
    """
    out_dir = Path(srcdir) / _GENERATED
    out_dir.mkdir(exist_ok=True)
    text = f"<!-- generated by {writer}: do not edit -->\n\n" + text
    path = out_dir / name
    if path.exists() and path.read_text(encoding="utf-8") == text:
        return None
    path.write_text(text, encoding="utf-8")
    return path


def generate(srcdir: str | Path) -> list[Path]:
    """Write every fragment under ``srcdir/_generated`` (only files whose content changed are rewritten)."""
    written = [write_fragment(srcdir, name, make(), "docs/_ext/span_envref.py") for name, make in FRAGMENTS.items()]
    return [p for p in written if p is not None]


def _on_builder_inited(app) -> None:
    generate(app.srcdir)


def setup(app):
    app.connect("builder-inited", _on_builder_inited)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
