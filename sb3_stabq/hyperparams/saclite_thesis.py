"""RL Zoo hyperparameters of ``--algo saclite_thesis``: every entry of saclite.yml (this folder) on the thesis'
configuration (section 3.2) instead of the package's defaults; see :func:`sb3_stabq.zoo.thesis_entries`."""

from sb3_stabq.zoo import thesis_entries

hyperparams = thesis_entries("saclite")
