import re

import pytest

from sb3_stabq.cli import main


@pytest.mark.parametrize(("algo", "cls"), [("td2gn", "TD2GN"), ("aql", "AQL"), ("saclite", "SACLite")])
def test_demo_trains_the_chosen_algorithm_and_prints_the_evaluated_return(capsys, algo, cls):
    main(["demo", "--algo", algo, "--timesteps", "300", "--learning-starts", "100"])
    out = capsys.readouterr().out
    assert f"Training {cls} on Pendulum-v1" in out
    assert re.search(rf"{algo} \({cls}\) on Pendulum-v1 after 300 steps: evaluated return -?\d+\.\d", out)
