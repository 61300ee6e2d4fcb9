"""A suite's claims as data (``sb3_stabq.bench.verdicts``) and their reading (``sb3_stabq.bench.claims``): the rules give
the verdicts they state on known numbers, bad claims say what to change, and every committed ``claims.md`` is what its
suite's rules give on its committed runs."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from sb3_stabq.bench.claims import retains_positive_returns, verdicts, write_claims
from sb3_stabq.bench.suite import SuiteError, load_suite, parse_suite
from sb3_stabq.bench.verdicts import HELD, INCOMPLETE, REFUTED, UNDECIDED, over_envs

ROOT = Path(__file__).resolve().parents[1]
ENVS = ["Pendulum-v1", "MountainCarContinuous-v0", "Navigation2D-v0"]


def suite_text(claims, figures=None, labels=("A", "B")):
    data = {
        "name": "claims_test",
        "envs": ENVS,
        "seeds": 3,
        "budget": {"n_timesteps": 300, "eval_freq": 100, "eval_episodes": 2},
        "algorithms": {label: {"algo": "td2gn"} for label in labels},
        "claims": claims,
    }
    if figures is not None:
        data["figures"] = figures
    return yaml.safe_dump(data, sort_keys=False)


def results_folder(tmp_path, claims, scores, figures=None, skip=()):
    """A results folder with known curves: ``scores[label][env]`` is one curve (3 evaluations) per seed; the runs in
    ``skip`` ((label, env, seed)) are left unfinished."""
    suite = parse_suite(suite_text(claims, figures, labels=tuple(scores)), str(tmp_path / "suite.yml"))
    (tmp_path / "suite.yml").write_text(suite.source)
    for run in suite.runs():
        run_dir = run.directory(tmp_path)
        zoo_dir = run_dir / "td2gn" / f"{run.env}_1"
        zoo_dir.mkdir(parents=True)
        curve = np.asarray(scores[run.label][run.env][run.seed], dtype=float)
        results = np.stack([curve - 1.0, curve + 1.0], axis=1)  # two episodes whose mean is the curve
        np.savez(zoo_dir / "evaluations.npz", timesteps=np.array([100, 200, 300]), results=results)
        if (run.label, run.env, run.seed) not in skip:
            record = {"evaluations": f"td2gn/{run.env}_1/evaluations.npz", "final_score": float(curve[-1]), "wall_s": 1.0}
            (run_dir / "run.json").write_text(json.dumps(record))
    return tmp_path


def flat(final_per_seed):
    """Curves that end at the given final scores (and start at 0)."""
    return [[0.0, final / 2, final] for final in final_per_seed]


@pytest.mark.parametrize(
    ("rule", "env_verdicts", "complete", "expected"),
    [
        ("any", [HELD, UNDECIDED, UNDECIDED], True, HELD),
        ("any", [HELD, REFUTED, UNDECIDED], True, UNDECIDED),
        ("any", [REFUTED, UNDECIDED, UNDECIDED], True, REFUTED),
        ("any", [UNDECIDED] * 3, True, UNDECIDED),
        ("any", [HELD, HELD], False, INCOMPLETE),
        ("all", [HELD, "held (above the thesis)", HELD], True, HELD),
        ("all", [HELD, UNDECIDED, HELD], True, REFUTED),
        ("all", [REFUTED, HELD], False, REFUTED),  # a refutation stands before the rest finish
        ("all", [HELD, HELD], False, INCOMPLETE),
        (2, [HELD, HELD, UNDECIDED], True, HELD),
        (2, [HELD, UNDECIDED, UNDECIDED], True, REFUTED),
        (2, [HELD, HELD, REFUTED], True, REFUTED),
        (None, [HELD], True, None),
    ],
)
def test_over_envs_combines_the_environments_verdicts_by_its_rule(rule, env_verdicts, complete, expected):
    assert over_envs(rule, env_verdicts, complete) == expected


def test_compare_reads_interval_relations_per_environment_and_over_them(tmp_path):
    # A is far above B on the first environment, far below on the second, and their seeds interleave on the third.
    scores = {
        "A": {ENVS[0]: flat([100, 101, 102]), ENVS[1]: flat([0, 1, 2]), ENVS[2]: flat([10, 30, 50])},
        "B": {ENVS[0]: flat([0, 1, 2]), ENVS[1]: flat([100, 101, 102]), ENVS[2]: flat([20, 40, 60])},
    }
    claims = [
        {"title": "A beats B", "compare": ["A", "B"], "over_envs": "any"},
        {
            "title": "A is never below B",
            "compare": ["A", "B"],
            "over_envs": "all",
            "verdicts": {"above": "held", "overlap": "held", "below": "did not hold"},
        },
        {"title": "A learns", "compare": ["A", {"label": "A", "at": "first"}], "envs": [ENVS[0]], "over_envs": "all"},
        {
            "title": "A against a number",
            "compare": ["A", {"name": "ref", "value": 50.0, "interval": [40, 60]}],
            "env_verdicts": {ENVS[0]: {"above": "shown", "overlap": "not shown", "below": "not shown"}},
        },
    ]
    claims.append(
        {
            "title": "A's IQM is higher and its interval not below",
            "compare": ["B", "A"],
            "verdicts": {"above": "held", "higher": "held", "lower": "cannot tell", "below": "did not hold"},
        }
    )
    claims.append(
        {
            "title": "A's IQM lies within B's interval",
            "compare": [{"label": "A", "point": True}, "B"],
            "verdicts": {"above": "did not hold", "overlap": "held", "below": "did not hold"},
        }
    )
    read = verdicts(results_folder(tmp_path, claims, scores))
    # A's IQM is above B's whole interval on the first environment, below it on the second, within it (30) on the third
    assert read["A's IQM lies within B's interval"][1] == {ENVS[0]: REFUTED, ENVS[1]: REFUTED, ENVS[2]: HELD}
    assert read["A beats B"] == (UNDECIDED, {ENVS[0]: HELD, ENVS[1]: REFUTED, ENVS[2]: UNDECIDED})
    assert read["A's IQM is higher and its interval not below"][1] == {ENVS[0]: REFUTED, ENVS[1]: HELD, ENVS[2]: HELD}
    assert read["A is never below B"][0] == REFUTED
    assert read["A learns"] == (HELD, {ENVS[0]: HELD})
    assert read["A against a number"][1] == {ENVS[0]: "shown", ENVS[1]: REFUTED, ENVS[2]: UNDECIDED}


def test_an_unfinished_label_enters_no_verdict_and_is_named(tmp_path):
    scores = {label: {env: flat([100, 101, 102]) if label == "A" else flat([0, 1, 2]) for env in ENVS} for label in "AB"}
    claims = [{"title": "A beats B", "compare": ["A", "B"], "over_envs": {"at_least": 3}}]
    folder = results_folder(tmp_path, claims, scores, skip={("B", ENVS[1], 2)})
    assert verdicts(folder)["A beats B"] == (INCOMPLETE, {ENVS[0]: HELD, ENVS[2]: HELD})
    text = write_claims(folder).read_text()
    assert f"- {ENVS[1]}: not all runs finished" in text and f"left out): B on {ENVS[1]}." in text


def test_retaining_positive_returns_and_the_spread_of_final_scores(tmp_path):
    assert retains_positive_returns(np.array([-5.0, 1.0, 2.0])) and not retains_positive_returns(np.array([-5.0, -1.0]))
    assert not retains_positive_returns(np.array([1.0, -1.0, 2.0]))
    keeps = [[-1.0, 5.0, 6.0]] * 3
    scores = {
        "A": {env: [[-1.0, 5.0, 6.0], [-1.0, 5.0, 7.0], [-1.0, 5.0, 8.0]] for env in ENVS},  # spread 1
        "B": {env: [[1.0, -1.0, 1.0], *keeps[:2]] if env == ENVS[0] else [[0, 1, 1], [0, 1, 6], [0, 1, 11]] for env in ENVS},
    }
    claims = [
        {"title": "every A run retains", "retains_positive": ["A"]},
        {"title": "B fails to", "each_fails_to_retain": ["B"]},
        {"title": "A varies least", "lowest_spread": {"label": "A", "against": ["B"], "at_least": 2}},
        {"title": "counts", "retains_positive": ["A", "B"], "verdicts": "none"},
    ]
    read = verdicts(results_folder(tmp_path, claims, scores))
    assert read["every A run retains"][0] == HELD
    assert read["B fails to"][0] == HELD
    assert read["A varies least"][0] == HELD  # B's final scores 1, 6, 6 and 1, 6, 11 spread more than A's 6, 7, 8
    assert read["counts"][0] is None


def test_figures_are_drawn_into_the_folder(tmp_path):
    scores = {label: {env: flat([1, 2, 3]) for env in ENVS} for label in "AB"}
    figures = [{"file": "c.png", "curves": ["A", "B"], "title": "t"}, {"file": "s.png", "seeds": "all"}]
    folder = results_folder(tmp_path, [{"title": "x", "compare": ["A", "B"]}], scores, figures)
    text = write_claims(folder).read_text()
    assert (folder / "c.png").stat().st_size > 0 and (folder / "s.png").stat().st_size > 0
    assert "![t](c.png)" in text and "![s.png](s.png)" in text


def _set_wall_clock(folder, label, hours_per_seed, threads=1):
    for seed, hours in enumerate(hours_per_seed):
        for run_json in (folder / "runs").glob(f"*/{label}/seed_{seed}/run.json"):
            record = {**json.loads(run_json.read_text()), "wall_s": hours * 3600, "command": ["--num-threads", str(threads)]}
            run_json.write_text(json.dumps(record))


def test_the_cost_figure_plots_each_runs_score_against_its_core_hours_beside_another_suites(tmp_path):
    ours, theirs = tmp_path / "ours", tmp_path / "theirs"
    ours.mkdir(), theirs.mkdir()
    figures = [{"file": "cost.png", "cost": ["A", "B"], "other_suites": {"theirs": ["C"]}, "title": "cost"}]
    scores = {label: {env: flat([1, 2, 3]) for env in ENVS} for label in "AB"}
    results_folder(ours, [], scores, figures)
    results_folder(theirs, [], {"C": {env: flat([10, 20, 30]) for env in ENVS}})
    _set_wall_clock(ours, "A", [0.5, 1.0, 4.0])
    _set_wall_clock(ours, "B", [1.0, 1.5, 2.0], threads=2)  # core-hours 2, 3, 4
    _set_wall_clock(theirs, "C", [5.0, 6.0, 7.0])
    text = write_claims(ours).read_text()
    assert (ours / "cost.png").read_bytes()[:4] == b"\x89PNG" and "![cost](cost.png)" in text
    assert "| Pendulum-v1 | A | 2.0 [1.0, 3.0] | 1.00 [0.50, 4.00] |" in text
    assert "| Pendulum-v1 | B | 2.0 [1.0, 3.0] | 3.00 [2.00, 4.00] |" in text
    assert "| Navigation2D-v0 | C (theirs) | 20.0 [10.0, 30.0] | 6.00 [5.00, 7.00] |" in text


@pytest.mark.parametrize(
    ("claims", "message"),
    [
        ([{"title": "x", "compare": ["A", "C"]}], "label 'C' is not one of the suite's"),
        ([{"title": "x", "compare": ["A"]}], "must be [first, second]"),
        ([{"compare": ["A", "B"]}], "needs a 'title' and exactly one of"),
        ([{"title": "x", "compare": ["A", "B"], "over_envs": "most"}], "must be any, all, none or {at_least: k}"),
        ([{"title": "x", "compare": ["A", "B"], "verdicts": {"above": "held"}}], "must map each of"),
        ([{"title": "x", "compare": ["A", {"label": "B", "at": "middle"}]}], "'at' is final, first or a number"),
        ([{"title": "x", "compare": ["A", {"grid": "g.db"}]}], "names its Optuna study"),
        ([{"title": "x", "compare": ["A", {"value": 1.0, "point": True}]}], "'point' is true or false, and only for a label"),
        ([{"title": "x", "compare": ["A", "B"], "envs": ["Humanoid-v4"]}], "'envs' must be a non-empty list"),
        (
            [{"title": "x", "retains_positive": ["A"], "verdicts": {"above": "a", "overlap": "b", "below": "c"}}],
            "takes 'verdicts: none'",
        ),
        ([{"title": "x", "lowest_spread": {"label": "A", "against": ["B"]}}], "needs label, against and at_least"),
        ([{"title": "x", "compare": ["A", "B"], "typo": 1}], "unknown key(s) ['typo']"),
    ],
)
def test_bad_claims_say_what_to_change(claims, message):
    with pytest.raises(SuiteError, match=re.escape(message)):
        parse_suite(suite_text(claims))


def test_a_bad_figure_says_what_to_change():
    with pytest.raises(SuiteError, match="needs 'file'"):
        parse_suite(suite_text([], figures=[{"file": "x.pdf", "curves": ["A"]}]))
    with pytest.raises(SuiteError, match="other_suites must map a suite's name to its labels"):
        parse_suite(suite_text([], figures=[{"file": "x.png", "cost": ["A"], "other_suites": ["recipe_1e5"]}]))


COMMITTED = sorted(
    path.parent.name
    for path in (ROOT / "benchmarks" / "results").glob("*/suite.yml")
    if load_suite(path).claims and (path.parent / "claims.md").exists()
)


def test_the_finished_suites_state_their_claims_as_data():
    assert {"chapter3_ablations_1e5", "halfcheetah_1m", "auto_asymmetry_1e5"} <= set(COMMITTED)


@pytest.mark.parametrize("suite", COMMITTED)
def test_a_committed_claims_md_is_what_its_rules_give_on_its_runs(suite, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    committed = (ROOT / "benchmarks" / "results" / suite / "claims.md").read_text()
    written = write_claims(Path("benchmarks") / "results" / suite, out=tmp_path)
    assert written is not None and written.read_text() == committed
