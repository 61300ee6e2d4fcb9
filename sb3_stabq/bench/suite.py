"""Benchmark suites: which algorithms (with their variants) x environments x seeds, at which budget.

A suite is a YAML file (see ``zoo_configs/``)::

    name: navigation
    envs: [Navigation2D-v0, Navigation10D-v0]
    seeds: 3                      # or a list: [0, 1, 2]
    budget: {n_timesteps: 10000, eval_freq: 2000, eval_episodes: 10}   # checkpoint_freq: 50000 (0: none)
    hyperparams: {learning_starts: 1000}        # optional, for every algorithm
    q_overestimation: {eval_freq: 2000, n_eval_episodes: 3}   # optional diagnostic
    score_bounds: {Navigation2D-v0: [-1, 1]}    # optional, for normalizing across environments
    algorithms:
      TD2: {algo: td2gn, hyperparams: {policy_kwargs: "dict(critic_norm=None)"}}
      TD2GN: {algo: td2gn}
      TD3: {algo: td3, envs: [Navigation2D-v0],           # optional: only these of the suite's environments
            env_hyperparams: {Navigation2D-v0: {noise_std: 0.2}}}   # optional: for one environment only
      Big: {algo: td2gn, threads: 2}            # optional: torch threads of each run (default 1)
    claims:                                     # optional: the verdict rules, see sb3_stabq.bench.verdicts
      - {title: "1. normalization helps", compare: [TD2GN, TD2], over_envs: any}
    figures: [{file: curves.png, curves: [TD2, TD2GN]}]   # optional

Every (algorithm label, environment, seed) is one RL Zoo training run; ``hyperparams`` entries override the
algorithm's zoo YAML entry for that environment, as ``rl_zoo3 train -params`` does, and ``env_hyperparams`` override
those for one environment (an environment the zoo has no tuned entry for, such as a DMC task for SB3's TD3). A label
with ``envs`` runs only on those environments; one with ``threads`` trains each run with that many torch threads (a
run's core-hours are its wall-clock times its threads: run it on a lane of that many cores). A suite may later grow
by new labels, environments or seeds (see :func:`extends`): its finished runs stay valid as long as none of their
commands change. Every ``checkpoint_freq`` steps (default :data:`DEFAULT_CHECKPOINT_FREQ`) a run writes a checkpoint
it resumes from when it is interrupted (``sb3_stabq.infra.resume``); a checkpoint changes nothing in the run's
numbers. ``claims`` and ``figures`` are read by ``sb3-stabq report`` (``claims.md``); they change no run, so a results
folder accepts a suite that adds them.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import yaml

from sb3_stabq.bench.verdicts import Claim, ClaimError, Figure, parse_claims, parse_figures

SUITE_KEYS = {
    "name", "envs", "seeds", "budget", "hyperparams", "algorithms", "q_overestimation", "score_bounds", "claims", "figures",
}  # fmt: skip
BUDGET_KEYS = {"n_timesteps", "eval_freq", "eval_episodes", "checkpoint_freq"}
DEFAULT_CHECKPOINT_FREQ = 50_000
ALGORITHM_KEYS = {"algo", "hyperparams", "envs", "env_hyperparams", "threads"}
Q_KEYS = {"eval_freq", "n_eval_episodes"}


class SuiteError(ValueError):
    """A suite file that cannot be run; the message says what to change."""


@dataclasses.dataclass(frozen=True)
class Run:
    """One RL Zoo training run of a suite."""

    label: str
    algo: str
    env: str
    seed: int
    hyperparams: dict[str, Any]
    threads: int = 1  # torch threads of the zoo process (``--num-threads``)

    @property
    def key(self) -> str:
        return f"{self.label}/{self.env}/seed {self.seed}"

    def directory(self, results: str | os.PathLike) -> Path:
        """``results/runs/ENV/LABEL/seed_SEED``: the zoo's log folder for this run."""
        return Path(results) / "runs" / self.env.replace("/", "_") / self.label / f"seed_{self.seed}"


@dataclasses.dataclass(frozen=True)
class Suite:
    name: str
    envs: list[str]
    seeds: list[int]
    n_timesteps: int
    eval_freq: int
    eval_episodes: int
    algorithms: dict[str, tuple[str, dict[str, Any]]]
    q_overestimation: dict[str, int] | None
    score_bounds: dict[str, tuple[float, float]]
    source: str
    checkpoint_freq: int = DEFAULT_CHECKPOINT_FREQ
    algorithm_envs: dict[str, list[str]] = dataclasses.field(default_factory=dict)
    env_hyperparams: dict[str, dict[str, dict[str, Any]]] = dataclasses.field(default_factory=dict)
    claims: tuple[Claim, ...] = ()
    figures: tuple[Figure, ...] = ()
    algorithm_threads: dict[str, int] = dataclasses.field(default_factory=dict)

    @property
    def labels(self) -> list[str]:
        return list(self.algorithms)

    def envs_of(self, label: str) -> list[str]:
        """The environments ``label`` runs on: its ``envs``, else every environment of the suite."""
        return self.algorithm_envs.get(label, self.envs)

    def hyperparams_of(self, label: str, env: str) -> dict[str, Any]:
        """The overrides of ``label``'s zoo entry on ``env``: its ``hyperparams``, then its ``env_hyperparams[env]``."""
        return {**self.algorithms[label][1], **self.env_hyperparams.get(label, {}).get(env, {})}

    def runs(self, labels: list[str] | None = None) -> list[Run]:
        """Every run (of ``labels`` only, when given), environment-major then seed then label, so that an interrupted
        suite has whole seeds."""
        return [
            Run(label, algo, env, seed, self.hyperparams_of(label, env), self.algorithm_threads.get(label, 1))
            for env in self.envs
            for seed in self.seeds
            for label, (algo, _) in self.algorithms.items()
            if env in self.envs_of(label) and (labels is None or label in labels)
        ]


def extends(new: Suite, old: Suite) -> bool:
    """Whether ``new`` keeps every run of ``old`` as it was (the same budget, evaluation and zoo command) and only adds
    runs: new labels, environments or seeds. A results folder of ``old`` may then be reopened with ``new``."""
    same_budget = (new.n_timesteps, new.eval_freq, new.eval_episodes, new.q_overestimation, new.checkpoint_freq) == (
        old.n_timesteps, old.eval_freq, old.eval_episodes, old.q_overestimation, old.checkpoint_freq
    )  # fmt: skip
    new_runs = {run.key: run for run in new.runs()}
    return same_budget and all(new_runs.get(run.key) == run for run in old.runs())


def _mapping(value: Any, where: str, allowed: set[str], path: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise SuiteError(f"{path}: {where} must be a mapping, got {value!r}")
    unknown = set(value) - allowed
    if unknown:
        raise SuiteError(f"{path}: unknown key(s) {sorted(unknown)} in {where}; expected some of {sorted(allowed)}")
    return value


def _positive_int(value: Any, where: str, path: str) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise SuiteError(f"{path}: {where} must be a positive integer, got {value!r}")
    return value


def parse_checkpoint_freq(value: Any, where: str) -> int:
    """A number of steps between checkpoints: a non-negative integer (0: no checkpoints)."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise SuiteError(f"{where} must be a number of steps (0: no checkpoints), got {value!r}")
    return value


def parse_suite(text: str, path: str = "<suite>", known_algos: set[str] | None = None) -> Suite:
    """Validate a suite's YAML text. ``known_algos``: the zoo's algorithm keys, checked when given."""
    data = _mapping(yaml.safe_load(text), "the suite", SUITE_KEYS, path)
    for required in ("envs", "seeds", "budget", "algorithms"):
        if required not in data:
            raise SuiteError(f"{path}: missing '{required}'; a suite needs {['envs', 'seeds', 'budget', 'algorithms']}")
    envs = data["envs"]
    if not isinstance(envs, list) or not envs or not all(isinstance(env, str) for env in envs):
        raise SuiteError(f"{path}: 'envs' must be a non-empty list of Gymnasium ids, got {envs!r}")
    seeds = data["seeds"]
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = list(range(_positive_int(seeds, "'seeds' (a count)", path)))
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
        raise SuiteError(f"{path}: 'seeds' must be a count or a list of non-negative integers, got {seeds!r}")
    if len(set(seeds)) != len(seeds):
        raise SuiteError(f"{path}: 'seeds' repeats a seed: {seeds}")
    budget = _mapping(data["budget"], "'budget'", BUDGET_KEYS, path)
    for required in ("n_timesteps", "eval_freq"):
        if required not in budget:
            raise SuiteError(f"{path}: 'budget' needs '{required}'")
    n_timesteps = _positive_int(budget["n_timesteps"], "budget.n_timesteps", path)
    eval_freq = _positive_int(budget["eval_freq"], "budget.eval_freq", path)
    if eval_freq > n_timesteps:
        raise SuiteError(
            f"{path}: budget.eval_freq ({eval_freq}) exceeds n_timesteps ({n_timesteps}): no evaluation would run"
        )
    eval_episodes = _positive_int(budget.get("eval_episodes", 10), "budget.eval_episodes", path)
    checkpoints = budget.get("checkpoint_freq", DEFAULT_CHECKPOINT_FREQ)
    checkpoints = parse_checkpoint_freq(checkpoints, f"{path}: budget.checkpoint_freq")
    shared = data.get("hyperparams") or {}
    if not isinstance(shared, dict):
        raise SuiteError(f"{path}: 'hyperparams' must be a mapping of zoo hyperparameters, got {shared!r}")
    algorithms = data["algorithms"]
    if not isinstance(algorithms, dict) or not algorithms:
        raise SuiteError(f"{path}: 'algorithms' must map labels to {{algo: ..., hyperparams: ...}}, got {algorithms!r}")
    parsed: dict[str, tuple[str, dict[str, Any]]] = {}
    algorithm_envs: dict[str, list[str]] = {}
    env_hyperparams: dict[str, dict[str, dict[str, Any]]] = {}
    algorithm_threads: dict[str, int] = {}
    for label, spec in algorithms.items():
        if not isinstance(label, str) or not label or "/" in label or label.startswith("."):
            raise SuiteError(f"{path}: algorithm label {label!r} must be a non-empty name without '/'")
        spec = _mapping(spec, f"algorithms.{label}", ALGORITHM_KEYS, path)
        if "algo" not in spec:
            raise SuiteError(f"{path}: algorithms.{label} needs 'algo' (a zoo key such as td2gn, aql, td3)")
        algo = spec["algo"]
        if known_algos is not None and algo not in known_algos:
            raise SuiteError(
                f"{path}: algorithms.{label}.algo {algo!r} is not an RL Zoo algorithm; use one of {sorted(known_algos)}"
            )
        own = spec.get("hyperparams") or {}
        if not isinstance(own, dict):
            raise SuiteError(f"{path}: algorithms.{label}.hyperparams must be a mapping, got {own!r}")
        parsed[label] = (algo, {**shared, **own})
        if "envs" in spec:
            subset = spec["envs"]
            if not isinstance(subset, list) or not subset or any(env not in envs for env in subset):
                raise SuiteError(
                    f"{path}: algorithms.{label}.envs must be a non-empty list of the suite's envs {envs}, got {subset!r}"
                )
            algorithm_envs[label] = [env for env in envs if env in subset]
        per_env = _mapping(spec.get("env_hyperparams") or {}, f"algorithms.{label}.env_hyperparams", set(envs), path)
        for env, overrides in per_env.items():
            if not isinstance(overrides, dict):
                raise SuiteError(f"{path}: algorithms.{label}.env_hyperparams.{env} must be a mapping, got {overrides!r}")
        if per_env:
            env_hyperparams[label] = per_env
        if "threads" in spec:
            algorithm_threads[label] = _positive_int(spec["threads"], f"algorithms.{label}.threads", path)
    q_overestimation = None
    if data.get("q_overestimation") is not None:
        q = _mapping(data["q_overestimation"], "'q_overestimation'", Q_KEYS, path)
        q_overestimation = {
            "eval_freq": _positive_int(q.get("eval_freq", eval_freq), "q_overestimation.eval_freq", path),
            "n_eval_episodes": _positive_int(q.get("n_eval_episodes", 1), "q_overestimation.n_eval_episodes", path),
        }
    bounds = data.get("score_bounds") or {}
    score_bounds: dict[str, tuple[float, float]] = {}
    for env, pair in _mapping(bounds, "'score_bounds'", set(envs), path).items():
        if not (
            isinstance(pair, list) and len(pair) == 2 and all(isinstance(v, (int, float)) for v in pair) and pair[0] < pair[1]
        ):
            raise SuiteError(f"{path}: score_bounds.{env} must be [low, high] with low < high, got {pair!r}")
        score_bounds[env] = (float(pair[0]), float(pair[1]))
    try:
        claims = parse_claims(data.get("claims"), set(parsed), envs, path)
        figures = parse_figures(data.get("figures"), set(parsed), path)
    except ClaimError as error:
        raise SuiteError(str(error)) from None
    name = data.get("name") or Path(path).stem
    return Suite(
        name, envs, seeds, n_timesteps, eval_freq, eval_episodes, parsed, q_overestimation, score_bounds, text, checkpoints,
        algorithm_envs, env_hyperparams, claims, figures, algorithm_threads,
    )  # fmt: skip


def load_suite(path: str | os.PathLike, known_algos: set[str] | None = None) -> Suite:
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise SuiteError(f"cannot read suite {path}: {error.strerror}") from error
    try:
        return parse_suite(text, str(path), known_algos)
    except yaml.YAMLError as error:
        raise SuiteError(f"{path} is not valid YAML: {error}") from error


def parse_shard(text: str) -> tuple[int, int]:
    """``"i/N"`` (1 <= i <= N) -> ``(i, N)``."""
    try:
        index, count = (int(part) for part in text.split("/"))
    except ValueError:
        raise SuiteError(f"--shard must look like i/N (e.g. 1/4), got {text!r}") from None
    if not 1 <= index <= count:
        raise SuiteError(f"--shard {text}: need 1 <= i <= N")
    return index, count


def shard_from_environment(environ: dict[str, str] | None = None) -> str:
    """
    The shard of a Slurm job array (``sbatch --array=A-B``): task ``SLURM_ARRAY_TASK_ID`` of
    ``SLURM_ARRAY_TASK_COUNT``, counted from ``SLURM_ARRAY_TASK_MIN`` (arrays may start at 0 or 1); ``"1/1"``
    outside a job array. The array must be contiguous (no ``:step``, no list), so that the tasks cover the suite.
    """
    env = dict(os.environ if environ is None else environ)
    if "SLURM_ARRAY_TASK_ID" not in env:
        return "1/1"
    try:
        task, low, count = (int(env[key]) for key in ("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_COUNT"))
        high = int(env.get("SLURM_ARRAY_TASK_MAX", low + count - 1))
    except (KeyError, ValueError) as error:
        raise SuiteError(f"incomplete Slurm array variables ({error}): pass --shard i/N explicitly") from None
    if high - low + 1 != count or int(env.get("SLURM_ARRAY_TASK_STEP", 1)) != 1:
        raise SuiteError(
            f"the Slurm array {low}-{high} has {count} tasks, not one per index: use a contiguous --array=A-B "
            "(no step or list), or pass --shard i/N explicitly"
        )
    return f"{task - low + 1}/{count}"


def shard(runs: list[Run], index: int, count: int) -> list[Run]:
    """Shard ``index`` of ``count`` (1-based): every ``count``-th run. Shards are disjoint and cover the suite."""
    return runs[index - 1 :: count]
