"""The main job of ``make demo``: build a spanning structure in the environment, check it and draw it.

Today the builder is the exact planner (:mod:`sb3_span.envs.planner`) acting as a scripted policy; its
plan is replayed step by step through ``gymnasium.make`` so that what is drawn is what the env did.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import sb3_span  # noqa: F401  (registers the env ids)
from sb3_span.envs.planner import plan
from sb3_span.envs.polygons import check_structure
from sb3_span.envs.render import render_assembly, save_gif, save_png


def run(env_id: str, gap: int, out: Path, time_limit: float) -> int:
    print(f"planning the fewest-block design for {env_id}, gap {gap} ...", flush=True)
    result = plan(env_id, gap, time_limit=time_limit)
    print(json.dumps(result.summary()))
    if not result.found:
        print(f"no design found ({result.stop_reason})", file=sys.stderr)
        return 1
    env = gym.make(env_id, render_mode="rgb_array", invalid_action="raise")
    env.reset(seed=0, options={"gap": gap})
    frames = [env.render()]
    total = 0.0
    for step, action in enumerate(result.actions):
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        print(f"step {step}: {env.unwrapped.describe_action(action)} -> reward {reward:+.2f}")
        frames.append(env.render())
    print(f"episode: termination={info['termination']}, blocks={info['n_blocks']}, return={total:.2f}, "
          f"margin={info.get('margin')}")
    structure = env.unwrapped.export_structure()
    verdict = check_structure(structure, margin=True)
    print(f"stability check of the exported structure: {json.dumps(verdict)}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "structure.json").write_text(json.dumps(structure, indent=1))
    png = save_png(render_assembly(env.unwrapped.task.asm, forces=True, title=f"{env_id}, gap {gap}: forces"),
                   out / "structure.png")
    gif = save_gif(frames, out / "episode.gif")
    print(f"wrote {png}, {gif} and {out / 'structure.json'}")
    env.close()
    return 0 if info["is_success"] and verdict["stable"] else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="Span-v0", help="registered env id (default Span-v0)")
    parser.add_argument("--gap", type=int, default=5, help="gap between the bases, in triangle widths (default 5)")
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default out/demo)")
    parser.add_argument("--time-limit", type=float, default=120.0, help="planner time limit in seconds")
    args = parser.parse_args(argv)
    try:
        return run(args.env, args.gap, args.out, args.time_limit)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    raise SystemExit(main())
