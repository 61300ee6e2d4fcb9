"""The reading of ``zoo_configs/chapter3_ablations_1e5.yml`` (issue 24): claims 1-5 of the suite's verdict rules, each
per environment and over all three, and plots in the manner of thesis figs 3.3-3.5.

    python benchmarks/chapter3_report.py benchmarks/results/chapter3_ablations_1e5

Writes ``claims.md`` (the verdicts with the numbers they rest on), ``fig3_3.png`` (TD2, TD2-LN, TD2-GN),
``fig3_4.png`` (TD2-GN with and without target network, DDPG-GN, TD2) and ``fig3_5.png`` (every run's curve) into
the results folder. A (label, environment) whose seeds have not all finished is left out and named.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sb3_stabq.bench.aggregate import Curves, interval_relation, iqm_interval, load_curves
from sb3_stabq.bench.suite import load_suite

NORMALIZATION_ABLATIONS = ("TD2", "TD2-LN", "TD2-GN-noTN")
DMC = "dm_control/cheetah-run-v0"


def ordering_verdict(relation: str) -> str:
    """Claims 1 and 3: the first is better."""
    return {"above": "held", "below": "did not hold", "overlap": "cannot tell"}[relation]


def over_all(verdicts: list[str]) -> str:
    """Claims 1 and 3 over the environments: held in one and refuted in none, or the reverse; else cannot tell."""
    if "held" in verdicts and "did not hold" not in verdicts:
        return "held"
    if "did not hold" in verdicts and "held" not in verdicts:
        return "did not hold"
    return "cannot tell"


def retains_positive_returns(scores: np.ndarray) -> bool:
    """Claim 5: the run has a positive mean return, and every evaluation from the first positive one on is positive."""
    positive = np.flatnonzero(scores > 0)
    return positive.size > 0 and bool((scores[positive[0] :] > 0).all())


def fmt(estimate: tuple[float, float, float]) -> str:
    return f"{estimate[0]:.1f} [{estimate[1]:.1f}, {estimate[2]:.1f}]"


def curve_panels(curves: dict[tuple[str, str], Curves], envs: list[str], labels: list[str], path: Path, title: str) -> None:
    """IQM over seeds at each evaluation with its 95% interval, one panel per environment."""
    figure, axes = plt.subplots(1, len(envs), figsize=(5 * len(envs), 4), squeeze=False)
    for axis, env in zip(axes[0], envs, strict=True):
        for label in labels:
            if (label, env) not in curves:
                continue
            entry = curves[(label, env)]
            bands = np.array([iqm_interval(entry.scores[:, t]) for t in range(entry.scores.shape[1])]).T
            axis.plot(entry.timesteps, bands[0], label=label)
            axis.fill_between(entry.timesteps, bands[1], bands[2], alpha=0.2)
        axis.set(title=env, xlabel="environment steps", ylabel="IQM return (10 evaluation episodes)")
        axis.legend(fontsize=8)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def run_panels(curves: dict[tuple[str, str], Curves], envs: list[str], labels: list[str], path: Path) -> None:
    """Fig 3.5's view: every seed's own curve, a row per algorithm and a column per environment."""
    figure, axes = plt.subplots(len(labels), len(envs), figsize=(4.5 * len(envs), 2.6 * len(labels)), squeeze=False)
    for row, label in enumerate(labels):
        for column, env in enumerate(envs):
            axis = axes[row][column]
            if (label, env) in curves:
                entry = curves[(label, env)]
                for seed, scores in zip(entry.seeds, entry.scores, strict=True):
                    axis.plot(entry.timesteps, scores, label=f"seed {seed}")
            axis.axhline(0.0, color="grey", linewidth=0.5)
            axis.set_title(f"{label}, {env}", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results")
    args = parser.parse_args()
    results = Path(args.results)
    suite = load_suite(results / "suite.yml")
    envs, labels = list(suite.envs), list(suite.labels)
    complete = {key: entry for key, entry in load_curves(suite, results).items() if len(entry.seeds) == len(suite.seeds)}
    missing = [f"{label} on {env}" for label in labels for env in envs if (label, env) not in complete]
    final = {key: iqm_interval(entry.scores[:, -1]) for key, entry in complete.items()}

    def pair(first: str, second: str, env: str) -> str | None:
        return (
            interval_relation(final[(first, env)], final[(second, env)])
            if (first, env) in final and (second, env) in final
            else None
        )

    lines = [
        "# chapter3_ablations_1e5: the claims, by the suite's verdict rules",
        "",
        f"`python benchmarks/chapter3_report.py {args.results}`; rules in `zoo_configs/chapter3_ablations_1e5.yml`.",
        "Final score of a run: the mean return of its last evaluation (10 episodes, 1e5 steps); per (algorithm,",
        "environment) the IQM over the 3 seeds (the mean, with 3) and its 95% stratified-bootstrap interval.",
        "",
        "Not all seeds finished (left out): " + (", ".join(missing) if missing else "none") + ".",
        "",
        "| environment | " + " | ".join(labels) + " |",
        "|---|" + "---|" * len(labels),
    ]
    for env in envs:
        lines.append(
            f"| {env} | " + " | ".join(fmt(final[(label, env)]) if (label, env) in final else "-" for label in labels) + " |"
        )

    def ordering_claim(title: str, first: str, second: str) -> list[str]:
        rows, verdicts = [], []
        for env in envs:
            relation = pair(first, second, env)
            if relation is None:
                rows.append(f"- {env}: not all runs finished")
                continue
            verdicts.append(ordering_verdict(relation))
            rows.append(
                f"- {env}: {first} {fmt(final[(first, env)])} {relation} {second} {fmt(final[(second, env)])}: {verdicts[-1]}"
            )
        overall = over_all(verdicts) if len(verdicts) == len(envs) else "not all environments finished"
        return ["", f"## {title}: {overall}", "", *rows]

    lines += ordering_claim(
        "1. fig 3.3, GroupNorm is more effective than LayerNorm (TD2-GN against TD2-LN)", "TD2-GN", "TD2-LN"
    )

    lines += ["", "## 2. fig 3.4, GroupNorm enables learning without target networks (TD2-GN-noTN)", ""]
    for env in envs:
        entry = complete.get(("TD2-GN-noTN", env))
        if entry is None:
            lines.append(f"- {env}: not all runs finished")
            continue
        first_eval = iqm_interval(entry.scores[:, 0])
        verdict = "held" if final[("TD2-GN-noTN", env)][1] > first_eval[2] else "did not hold"
        beside = pair("TD2-GN-noTN", "TD2", env)
        beside_text = f"; beside it, against TD2 {fmt(final[('TD2', env)])}: {beside}" if beside else ""
        lines.append(
            f"- {env}: final {fmt(final[('TD2-GN-noTN', env)])} against {fmt(first_eval)} at "
            f"{int(entry.timesteps[0])} steps: {verdict}{beside_text}"
        )

    lines += ordering_claim(
        "3. fig 3.4, the best results come with both normalization and a target network (TD2-GN against TD2-GN-noTN)",
        "TD2-GN",
        "TD2-GN-noTN",
    )

    lines += ["", "## 4. fig 3.4, one critic (DDPG-GN) is sometimes better in DMC, worse in MuJoCo and Box2D", ""]
    for env in envs:
        relation = pair("DDPG-GN", "TD2-GN", env)
        if relation is None:
            lines.append(f"- {env}: not all runs finished")
            continue
        if env == DMC:
            verdict = {"above": "held", "below": "not shown on this task", "overlap": "not shown on this task"}[relation]
        else:
            verdict = {"below": "held", "above": "did not hold", "overlap": "cannot tell"}[relation]
        lines.append(
            f"- {env}: DDPG-GN {fmt(final[('DDPG-GN', env)])} {relation} TD2-GN {fmt(final[('TD2-GN', env)])}: {verdict}"
        )

    lines += ["", "## 5. fig 3.5, GroupNorm runs retain positive returns, unlike the ablations, which vary more", ""]
    retained = {key: [retains_positive_returns(scores) for scores in entry.scores] for key, entry in complete.items()}
    for label in labels:
        counts = [retained[(label, env)] for env in envs if (label, env) in retained]
        kept, total = sum(sum(c) for c in counts), sum(len(c) for c in counts)
        lines.append(f"- {label}: {kept} of {total} finished runs retain positive returns")
    n_groupnorm = sum(len(retained.get(("TD2-GN", env), [])) for env in envs)
    if n_groupnorm < len(envs) * len(suite.seeds):
        first_half = "not all TD2-GN runs finished"
    else:
        first_half = "held" if all(all(retained[("TD2-GN", env)]) for env in envs) else "did not hold"
    ablations_done = all((label, env) in retained for label in NORMALIZATION_ABLATIONS for env in envs)
    if not ablations_done:
        unlike = "not all ablation runs finished"
    else:
        fails = {label: any(not kept for env in envs for kept in retained[(label, env)]) for label in NORMALIZATION_ABLATIONS}
        unlike = (
            "held"
            if all(fails.values())
            else (
                "did not hold"
                if not any(fails.values())
                else "cannot tell (some ablations fail to, some not: the rule names neither)"
            )
        )
        unlike += " (a run failing to retain: " + ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in fails.items()) + ")"
    lines += ["", f"- First half (all 9 TD2-GN runs retain positive returns): {first_half}",
              f"- Unlike the ablations (at least one run of each of TD2, TD2-LN, TD2-GN-noTN fails to): {unlike}"]  # fmt: skip
    wins, variance_rows = 0, []
    for env in envs:
        keys = [("TD2-GN", env)] + [(label, env) for label in NORMALIZATION_ABLATIONS]
        if not all(key in complete for key in keys):
            variance_rows.append(f"  - {env}: not all runs finished")
            continue
        spread = {key[0]: float(np.std(complete[key].scores[:, -1], ddof=1)) for key in keys}
        lowest = all(spread["TD2-GN"] < spread[label] for label in NORMALIZATION_ABLATIONS)
        wins += lowest
        variance_rows.append(
            f"  - {env}: " + ", ".join(f"{k} {v:.1f}" for k, v in spread.items()) + (": TD2-GN lowest" if lowest else "")
        )
    finished_envs = sum("not all" not in row for row in variance_rows)
    variance = "held" if wins >= 2 else "did not hold"
    if finished_envs < len(envs):
        variance = "not all environments finished"
    lines += [
        f"- Variance (standard deviation of the final scores over seeds, ddof 1; TD2-GN below every normalization "
        f"ablation in at least 2 of 3 environments): {variance}, in {wins} of {len(envs)}",
        *variance_rows,
        "",
        "![fig 3.3](fig3_3.png)",
        "",
        "![fig 3.4](fig3_4.png)",
        "",
        "![fig 3.5](fig3_5.png)",
        "",
    ]
    curve_panels(complete, envs, ["TD2", "TD2-LN", "TD2-GN"], results / "fig3_3.png", "fig 3.3: normalization")
    curve_panels(
        complete, envs, ["TD2-GN", "TD2-GN-noTN", "DDPG-GN", "TD2"], results / "fig3_4.png", "fig 3.4: target network, critics"
    )
    run_panels(complete, envs, labels, results / "fig3_5.png")
    (results / "claims.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
