import re

from sb3_stabq.cli import main


def test_demo_trains_and_prints_the_evaluated_return(capsys):
    main(["demo", "--algo", "aql", "--timesteps", "300", "--learning-starts", "100"])
    out = capsys.readouterr().out
    assert re.search(r"aql on Pendulum-v1 after 300 steps: evaluated return -?\d+\.\d", out)
