"""``python -m sb3_stabq.zoo``: the RL Zoo's commands with sb3-stabq registered, and study export.

    python -m sb3_stabq.zoo train --algo aql --env Pendulum-v1      # = rl_zoo3 train ..., hook or not
    python -m sb3_stabq.zoo enjoy --algo aql --env Pendulum-v1
    python -m sb3_stabq.zoo best-params --storage sqlite:///aql.db --study-name aql-cheetah \
        --algo aql --env dm_control/cheetah-run-v0            # YAML entry for hyperparams/aql.yml
"""

from __future__ import annotations

import sys

from sb3_stabq.zoo.study import best_params_main


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "best-params":
        best_params_main(sys.argv[2:])
        return
    from rl_zoo3.cli import main as zoo_main

    from sb3_stabq.zoo import register

    register()
    zoo_main()


if __name__ == "__main__":
    main()
