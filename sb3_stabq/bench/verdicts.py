"""A suite's claims and verdict rules as data: the ``claims`` and ``figures`` keys of its YAML, checked here when the
suite is loaded; :mod:`sb3_stabq.bench.claims` applies them to a results folder (``sb3-stabq report``).

A claim compares two estimates per environment: the IQM of the final scores over the seeds with its 95%
stratified-bootstrap interval (:func:`sb3_stabq.bench.aggregate.iqm_interval`). The relation of their intervals
(``above``, ``overlap``, ``below``: the whole interval of the first lies above or below the second's) gives the
verdict by the claim's ``verdicts``, and the environments' verdicts give the claim's by ``over_envs``::

    claims:
      - title: "1. fig 3.3, GroupNorm is more effective than LayerNorm (TD2-GN against TD2-LN)"
        compare: [TD2-GN, TD2-LN]      # first against second
        verdicts: {above: held, overlap: cannot tell, below: did not hold}   # the default
        # or {above: .., higher: .., lower: .., below: ..}: an overlap split by whether the first's IQM is higher
        env_verdicts: {dm_control/cheetah-run-v0: {above: held, below: not shown, overlap: not shown}}
        envs: [HalfCheetah-v4]         # optional: only these environments
        over_envs: any                 # any | all | {at_least: 2} | none (the default: per environment only)
        beside: [[TD2-GN, TD2]]        # optional: relations reported next to the verdict, without one
      - title: "Reported, no verdict"
        compare: [AQL-auto, TD2-GN]
        verdicts: none

An operand of ``compare`` is a label of this suite (its final evaluation) or a mapping:

- ``{label: L, at: first}`` (or ``at: <step>``): the seeds' scores at the first evaluation, or at that step;
- ``{label: L, suite: other_suite}``: a label of another results folder beside this one (``benchmarks/results/``);
- ``{label: L, point: true}``: the label's IQM alone, without its interval, so that the relation says whether the
  point lies within the other operand's interval (``overlap``) or outside it;
- ``{grid: tune_alpha_x/study.db, study: name, alpha: best}``: an alpha of an ``sb3-stabq tune-alpha`` study beside
  this folder (``best``: the alpha of the highest IQM);
- ``{name: "RL Zoo TD3", value: 9655.7, interval: [low, high]}``: a number written down before the runs (without
  ``interval``, the point itself).

``over_envs``, reading a verdict that starts with "held" as held and "did not hold" as refuted:

- ``any``: held if held in one environment and refuted in none; did not hold if refuted in one and held in none;
  cannot tell otherwise;
- ``all``: held if held in every environment, did not hold if refuted in one;
- ``{at_least: k}``: held if held in at least k environments and refuted in none, did not hold otherwise.

Three claims read single runs rather than intervals (thesis fig. 3.5): ``retains_positive: [labels]`` (held if every
run of the labels retains positive returns: it has a positive evaluation, and every evaluation from the first
positive one on is positive), ``each_fails_to_retain: [labels]`` (held if each label has a run that does not,
did not hold if none has), and ``lowest_spread: {label: L, against: [..], at_least: k}`` (held if L's standard
deviation of the final scores over seeds is below each of the others' in at least k environments). Any claim with
``verdicts: none`` is reported without a verdict.

``figures`` draws, into the results folder: ``{file: f.png, curves: [labels], title: ...}`` (IQM curves with their
intervals, one panel per environment), ``{file: f.png, seeds: all}`` (every run's own curve) and ``{file: f.png,
logged: train/asymmetry, labels: [..], hlines: [0.5], ylim: [0, 1], table: [train/q_bias], at: [30000]}`` (a value
of the runs' logs over training, with a table of it and of ``table``'s keys per run), and ``{file: f.png, cost: [labels],
other_suites: {recipe_1e5: [CrossQ]}}`` (each run's final score against its core-hours, one panel per environment, with
a table of each label's final IQM and core-hours per run; ``other_suites``: labels of results folders beside this one).
"""

from __future__ import annotations

import dataclasses
from typing import Any

RELATIONS = ("above", "overlap", "below")
OVERLAPS = ("higher", "lower")  # an overlap split by whether the first's IQM is the higher one
DEFAULT_VERDICTS = {"above": "held", "higher": "cannot tell", "lower": "cannot tell", "below": "did not hold"}
HELD, REFUTED, UNDECIDED = "held", "did not hold", "cannot tell"
INCOMPLETE = "not all environments finished"
CLAIM_KINDS = ("compare", "retains_positive", "each_fails_to_retain", "lowest_spread")
CLAIM_KEYS = {"title", *CLAIM_KINDS, "verdicts", "env_verdicts", "envs", "over_envs", "beside"}
OPERAND_KEYS = {"label", "at", "suite", "point", "grid", "study", "alpha", "name", "value", "interval"}
FIGURE_KINDS = ("curves", "seeds", "logged", "cost")
FIGURE_KEYS = {"file", *FIGURE_KINDS, "title", "labels", "hlines", "ylim", "table", "at", "other_suites"}


class ClaimError(ValueError):
    """A claim or figure of a suite that cannot be read; the message says what to change."""


@dataclasses.dataclass(frozen=True)
class Operand:
    """One side of a comparison: a label's scores (this suite's or another's), a grid's alpha, or a fixed number."""

    label: str | None = None
    at: str | int = "final"
    suite: str | None = None
    point: bool = False
    grid: str | None = None
    study: str | None = None
    alpha: float | str = "best"
    name: str | None = None
    value: float | None = None
    interval: tuple[float, float] | None = None


@dataclasses.dataclass(frozen=True)
class Claim:
    title: str
    kind: str
    operands: tuple[Operand, ...] = ()
    labels: tuple[str, ...] = ()
    against: tuple[str, ...] = ()
    at_least: int = 0
    verdicts: dict[str, str] | None = dataclasses.field(default_factory=lambda: dict(DEFAULT_VERDICTS))
    env_verdicts: dict[str, dict[str, str]] = dataclasses.field(default_factory=dict)
    envs: tuple[str, ...] | None = None
    over_envs: str | int | None = None
    beside: tuple[tuple[Operand, Operand], ...] = ()

    def verdict(self, env: str, relation: str, higher: bool) -> str | None:
        """The verdict of ``relation`` on ``env`` (``None``: reported without a verdict); ``higher``: whether the first
        operand's IQM is above the second's, which splits an overlap."""
        rule = self.env_verdicts.get(env, self.verdicts)
        if rule is None:
            return None
        return rule[relation if relation != "overlap" else OVERLAPS[0] if higher else OVERLAPS[1]]


@dataclasses.dataclass(frozen=True)
class Figure:
    file: str
    kind: str
    labels: tuple[str, ...] = ()
    key: str | None = None
    title: str | None = None
    hlines: tuple[float, ...] = ()
    ylim: tuple[float, float] | None = None
    table: tuple[str, ...] = ()
    at: tuple[int, ...] = ()
    other_suites: tuple[tuple[str, str], ...] = ()  # (suite, label) of results folders beside this one


def over_envs(rule: str | int | None, verdicts: list[str | None], complete: bool) -> str | None:
    """A claim's verdict from its environments' (``complete``: every environment had all its runs)."""
    if rule is None:
        return None
    held = sum(1 for v in verdicts if v is not None and v.startswith(HELD))
    refuted = sum(1 for v in verdicts if v == REFUTED)
    if rule == "all" or isinstance(rule, int):
        if refuted:
            return REFUTED
        if not complete:
            return INCOMPLETE
        needed = len(verdicts) if isinstance(rule, str) else rule
        return HELD if held >= needed else REFUTED
    if not complete:
        return INCOMPLETE
    if held and not refuted:
        return HELD
    return REFUTED if refuted and not held else UNDECIDED


def _labels(value: Any, where: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ClaimError(f"{where} must be a label or a list of labels, got {value!r}")
    return tuple(value)


def parse_operand(value: Any, where: str, labels: set[str]) -> Operand:
    """An operand of ``compare`` (see the module docstring); a label of this suite must be one of ``labels``."""
    if isinstance(value, str):
        value = {"label": value}
    if not isinstance(value, dict):
        raise ClaimError(f"{where}: an operand is a label or a mapping with label, grid or value, got {value!r}")
    unknown = set(value) - OPERAND_KEYS
    if unknown:
        raise ClaimError(f"{where}: unknown operand key(s) {sorted(unknown)}; expected some of {sorted(OPERAND_KEYS)}")
    sources = [key for key in ("label", "grid", "value") if key in value]
    if len(sources) != 1:
        raise ClaimError(f"{where}: an operand needs exactly one of label, grid or value, got {value!r}")
    if "label" in value and "suite" not in value and value["label"] not in labels:
        raise ClaimError(f"{where}: label {value['label']!r} is not one of the suite's {sorted(labels)}")
    at = value.get("at", "final")
    if at not in ("final", "first") and not (isinstance(at, int) and not isinstance(at, bool) and at > 0):
        raise ClaimError(f"{where}: 'at' is final, first or a number of steps, got {at!r}")
    if "grid" in value and "study" not in value:
        raise ClaimError(f"{where}: a grid operand names its Optuna study ('study: <name>')")
    interval = value.get("interval")
    if interval is not None:
        if not (isinstance(interval, list) and len(interval) == 2 and all(isinstance(v, (int, float)) for v in interval)):
            raise ClaimError(f"{where}: 'interval' must be [low, high], got {interval!r}")
        interval = (float(interval[0]), float(interval[1]))
    if not isinstance(value.get("point", False), bool) or (value.get("point") and "label" not in value):
        raise ClaimError(f"{where}: 'point' is true or false, and only for a label operand, got {value!r}")
    if "value" in value and not isinstance(value["value"], (int, float)):
        raise ClaimError(f"{where}: 'value' must be a number, got {value['value']!r}")
    fields = {key: value[key] for key in ("label", "suite", "point", "grid", "study", "alpha", "name") if key in value}
    return Operand(**fields, at=at, value=None if "value" not in value else float(value["value"]), interval=interval)


def _verdict_map(value: Any, where: str) -> dict[str, str] | None:
    """The verdict of each relation: ``{above, overlap, below}``, or ``{above, higher, lower, below}`` to tell an
    overlap whose first IQM is the higher from one whose is not."""
    if value in (None, "none"):
        return None
    split = {"above", *OVERLAPS, "below"}
    if not isinstance(value, dict) or set(value) not in (set(RELATIONS), split):
        raise ClaimError(
            f"{where} must map each of {list(RELATIONS)} (or of {sorted(split)}) to a verdict, or be 'none'; got {value!r}"
        )
    if not all(isinstance(verdict, str) for verdict in value.values()):
        raise ClaimError(f"{where}: every verdict must be a text, got {value!r}")
    if "overlap" in value:
        return {"above": value["above"], "higher": value["overlap"], "lower": value["overlap"], "below": value["below"]}
    return dict(value)


def _over_envs(value: Any, where: str) -> str | int | None:
    if value in (None, "none"):
        return None
    if value in ("any", "all"):
        return str(value)
    if isinstance(value, dict) and set(value) == {"at_least"} and isinstance(value["at_least"], int) and value["at_least"] > 0:
        return int(value["at_least"])
    raise ClaimError(f"{where} must be any, all, none or {{at_least: k}}, got {value!r}")


def parse_claim(value: Any, where: str, labels: set[str], envs: list[str]) -> Claim:
    if not isinstance(value, dict):
        raise ClaimError(f"{where} must be a mapping with a title and one of {list(CLAIM_KINDS)}, got {value!r}")
    unknown = set(value) - CLAIM_KEYS
    if unknown:
        raise ClaimError(f"{where}: unknown key(s) {sorted(unknown)}; expected some of {sorted(CLAIM_KEYS)}")
    kinds = [kind for kind in CLAIM_KINDS if kind in value]
    if not isinstance(value.get("title"), str) or len(kinds) != 1:
        raise ClaimError(f"{where} needs a 'title' and exactly one of {list(CLAIM_KINDS)}, got {sorted(value)}")
    title, kind, body = value["title"], kinds[0], value[kinds[0]]
    subset = value.get("envs")
    if subset is not None and (not isinstance(subset, list) or not subset or any(env not in envs for env in subset)):
        raise ClaimError(f"{where}: 'envs' must be a non-empty list of the suite's envs {envs}, got {subset!r}")
    reported = value.get("verdicts", DEFAULT_VERDICTS) in (None, "none")
    if kind != "compare" and not reported and "verdicts" in value:
        raise ClaimError(f"{where}: a {kind} claim takes 'verdicts: none' (reported) or no 'verdicts'")
    common = {
        "title": title,
        "kind": kind,
        "envs": None if subset is None else tuple(subset),
        "over_envs": _over_envs(value.get("over_envs"), f"{where}.over_envs"),
    }
    if kind == "compare":
        if not isinstance(body, list) or len(body) != 2:
            raise ClaimError(f"{where}.compare must be [first, second], got {body!r}")
        env_verdicts = value.get("env_verdicts") or {}
        if not isinstance(env_verdicts, dict) or any(env not in envs for env in env_verdicts):
            raise ClaimError(f"{where}.env_verdicts must map some of the suite's envs {envs} to verdicts")
        beside = value.get("beside") or []
        if not isinstance(beside, list) or not all(isinstance(pair, list) and len(pair) == 2 for pair in beside):
            raise ClaimError(f"{where}.beside must be a list of [first, second] pairs, got {beside!r}")
        return Claim(
            **common,
            operands=tuple(parse_operand(side, f"{where}.compare", labels) for side in body),
            verdicts=_verdict_map(value.get("verdicts", DEFAULT_VERDICTS), f"{where}.verdicts"),
            env_verdicts={env: _verdict_map(rule, f"{where}.env_verdicts.{env}") or {} for env, rule in env_verdicts.items()},
            beside=tuple(
                (parse_operand(a, f"{where}.beside", labels), parse_operand(b, f"{where}.beside", labels)) for a, b in beside
            ),
        )
    if kind == "lowest_spread":
        if not isinstance(body, dict) or set(body) != {"label", "against", "at_least"}:
            raise ClaimError(f"{where}.lowest_spread needs label, against and at_least, got {body!r}")
        spread_labels = _labels(body["label"], f"{where}.lowest_spread.label") + _labels(body["against"], f"{where}.against")
        missing = sorted(set(spread_labels) - labels)
        if missing:
            raise ClaimError(f"{where}.lowest_spread: {missing} are not labels of the suite {sorted(labels)}")
        return Claim(
            **common,
            labels=spread_labels[:1],
            against=spread_labels[1:],
            at_least=int(body["at_least"]),
            verdicts=None if reported else dict(DEFAULT_VERDICTS),
        )
    chosen = _labels(body, f"{where}.{kind}")
    missing = sorted(set(chosen) - labels)
    if missing:
        raise ClaimError(f"{where}.{kind}: {missing} are not labels of the suite {sorted(labels)}")
    return Claim(**common, labels=chosen, verdicts=None if reported else dict(DEFAULT_VERDICTS))


def parse_figure(value: Any, where: str, labels: set[str]) -> Figure:
    if not isinstance(value, dict):
        raise ClaimError(f"{where} must be a mapping with 'file' and one of {list(FIGURE_KINDS)}, got {value!r}")
    unknown = set(value) - FIGURE_KEYS
    kinds = [kind for kind in FIGURE_KINDS if kind in value]
    if unknown or len(kinds) != 1 or not str(value.get("file", "")).endswith(".png") or "/" in str(value["file"]):
        raise ClaimError(
            f"{where} needs 'file' (a .png name in the results folder) and exactly one of {list(FIGURE_KINDS)}; "
            f"its keys may be {sorted(FIGURE_KEYS)}, got {value!r}"
        )
    kind = kinds[0]
    chosen = value[kind] if kind in ("curves", "cost") else value.get("labels", sorted(labels))
    chosen = sorted(labels) if chosen == "all" else chosen
    chosen_labels = _labels(chosen, f"{where}.labels")
    if set(chosen_labels) - labels:
        raise ClaimError(f"{where}: {sorted(set(chosen_labels) - labels)} are not labels of the suite {sorted(labels)}")
    ylim = value.get("ylim")
    others = value.get("other_suites", {})
    if not isinstance(others, dict) or not all(isinstance(name, str) for name in others):
        raise ClaimError(f"{where}.other_suites must map a suite's name to its labels, got {others!r}")
    return Figure(
        file=value["file"],
        kind=kind,
        labels=chosen_labels,
        key=value[kind] if kind == "logged" else None,
        title=value.get("title"),
        hlines=tuple(float(v) for v in value.get("hlines", [])),
        ylim=None if ylim is None else (float(ylim[0]), float(ylim[1])),
        table=tuple(value.get("table", [])),
        at=tuple(int(v) for v in value.get("at", [])),
        other_suites=tuple(
            (name, label) for name, chosen in others.items() for label in _labels(chosen, f"{where}.other_suites.{name}")
        ),
    )


def parse_claims(value: Any, labels: set[str], envs: list[str], path: str) -> tuple[Claim, ...]:
    if value is None:
        return ()
    if not isinstance(value, list):
        raise ClaimError(f"{path}: 'claims' must be a list of claims, got {value!r}")
    return tuple(parse_claim(claim, f"{path}: claims[{index}]", labels, envs) for index, claim in enumerate(value))


def parse_figures(value: Any, labels: set[str], path: str) -> tuple[Figure, ...]:
    if value is None:
        return ()
    if not isinstance(value, list):
        raise ClaimError(f"{path}: 'figures' must be a list of figures, got {value!r}")
    return tuple(parse_figure(figure, f"{path}: figures[{index}]", labels) for index, figure in enumerate(value))
