"""The ``sb3-stabq`` command. ``sb3-stabq demo`` trains an agent briefly and prints its evaluated return."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

ALGORITHMS = ("td2gn", "aql", "saclite")


def demo(algo: str, env_id: str, timesteps: int, seed: int, learning_starts: int, asymmetry: float | None) -> float:
    """Train ``algo`` on ``env_id`` for ``timesteps`` steps with a progress bar, then evaluate 10 episodes."""
    import torch as th
    from stable_baselines3.common.evaluation import evaluate_policy

    from sb3_stabq import AQL, TD2GN

    th.set_num_threads(1)
    if algo == "aql":
        model: TD2GN = AQL(
            "MlpPolicy", env_id, asymmetry=0.6 if asymmetry is None else asymmetry, learning_starts=learning_starts, seed=seed
        )
    else:
        model = TD2GN(
            "MlpPolicy", env_id, asymmetry=0.5 if asymmetry is None else asymmetry, learning_starts=learning_starts, seed=seed
        )
    model.learn(timesteps, progress_bar=True)
    mean_return, std_return = evaluate_policy(model, model.get_env(), n_eval_episodes=10)  # type: ignore[arg-type]
    print(f"{algo} on {env_id} after {timesteps} steps: evaluated return {mean_return:.1f} +/- {std_return:.1f} (10 episodes)")
    return float(mean_return)  # type: ignore[arg-type]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="sb3-stabq", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    demo_parser = commands.add_parser("demo", help="train briefly on an embedded environment and evaluate")
    demo_parser.add_argument("--algo", choices=ALGORITHMS, default="td2gn")
    demo_parser.add_argument("--env", default="Pendulum-v1", help="a Gymnasium id with a Box action space")
    demo_parser.add_argument("--timesteps", type=int, default=15_000)
    demo_parser.add_argument("--learning-starts", type=int, default=1_000)
    demo_parser.add_argument("--asymmetry", type=float, default=None, help="alpha of the critic loss (AQL default 0.6)")
    demo_parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.command == "demo":
        demo(args.algo, args.env, args.timesteps, args.seed, args.learning_starts, args.asymmetry)


if __name__ == "__main__":
    main()
