"""The main job of ``make demo``: train a small agent on a default task, then show what it built.

1. ``sb3-span-train``: SACD (alpha from 0.1, a small 8-channel CNN: ~1-2 min on 2 CPU cores) on ``Span-Easy-v0``
   (gaps 1-2) with our
   hyperparameter file, TensorBoard logs in ``tensorboard/`` and the rl-zoo run folder in ``logs/``;
2. ``sb3-span-enjoy``: greedy masked episodes on every gap, with pictures, GIFs and structure JSON in
   ``out/demo/``, and the exact planner's minimum block count next to each learned design.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sb3_span.envs.cli_errors import error_boundary
from sb3_span.zoo import enjoy, train


@error_boundary("make demo")
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="sacd", help="sacd (default), ppo_mask or a2c_mask")
    parser.add_argument("--env", default="Span-Easy-v0", help="registered env id (default Span-Easy-v0)")
    parser.add_argument("-n", "--n-timesteps", type=int, default=8_000, help="training steps (default 8000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-f", "--log-folder", default="logs")
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="pictures and structures (default out/demo)")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))

    print(
        f"== training {args.algo} on {args.env} for {args.n_timesteps} steps (logs in {args.log_folder}/, "
        f"TensorBoard in tensorboard/) ==",
        flush=True,
    )
    small = [
        "-params",
        "policy_kwargs:dict(net_arch=[64], features_extractor_class=TriangleGridCNN, "
        "features_extractor_kwargs=dict(n_channels=8, n_conv_layers=1, padding=1, features_dim=64))",
    ]
    rc = train.main(
        [
            "--algo",
            args.algo,
            "--env",
            args.env,
            "-n",
            str(args.n_timesteps),
            "--seed",
            str(args.seed),
            "-f",
            args.log_folder,
            "--eval-freq",
            "-1",
            "--num-threads",
            "1",
            "--log-interval",
            "-1",
            "-P",
            *(small if args.algo == "sacd" else []),
        ]
    )
    if rc:
        return rc
    print("== what it built: greedy episodes on every gap ==", flush=True)
    return enjoy.main(
        [
            "--algo",
            args.algo,
            "--env",
            args.env,
            "-f",
            args.log_folder,
            "--out",
            str(args.out),
            "--compare-optimal",
            "--seed",
            str(args.seed),
        ]
    )


if __name__ == "__main__":
    raise SystemExit(main())
