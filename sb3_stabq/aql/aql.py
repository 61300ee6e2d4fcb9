"""AQL: asymmetric Q-learning (thesis section 3.4), one normalized critic with the alpha-asymmetric loss."""

from __future__ import annotations

from typing import Any

from sb3_stabq.td2gn.td2gn import TD2GN, TD2GNThesis


class AQL(TD2GN):
    """
    Asymmetric Q-learning: TD2GN with a single normalized critic (``n_critics=1``) whose alpha-asymmetric
    TD loss replaces the twin critics' minimum as the source of pessimism (thesis 3.4). Its defaults are TD2GN's
    (learning rate 1e-3, tau 0.02, a GroupNorm actor); :class:`AQLThesis` has the thesis' configuration. ``asymmetry`` is
    required: the best alpha depends on the environment (thesis table 3.1: about 0.4-0.7 on DMC, more for a
    larger action dimension; 0.5 is DDPG's symmetric loss).

    :param policy: ``"MlpPolicy"``, ``"MultiInputPolicy"`` or a policy class
    :param env: the environment
    :param asymmetry: alpha in (0, 1); larger penalizes over-estimation more. ``"auto"`` (or ``"auto_0.6"``) adjusts
        it during training, see :class:`~sb3_stabq.TD2GN`
    :param kwargs: every other argument of :class:`~sb3_stabq.TD2GN`; ``policy_kwargs["n_critics"]``, if
        given, must be 1
    """

    def __init__(self, policy: Any, env: Any, asymmetry: float | str | None = None, **kwargs: Any) -> None:
        # A missing asymmetry is reported by _setup_model (which load() also runs, after restoring it).
        super().__init__(policy, env, asymmetry=asymmetry, **kwargs)  # type: ignore[arg-type]

    def _setup_model(self) -> None:
        if self.asymmetry is None:
            raise ValueError(
                "AQL needs asymmetry=alpha in (0, 1), e.g. AQL('MlpPolicy', env, asymmetry=0.6): it is tuned per "
                "environment (thesis table 3.1). asymmetry=0.5 is the symmetric loss of DDPG."
            )
        if self.policy_kwargs.get("n_critics", 1) != 1:
            raise ValueError(
                f"AQL uses one critic, got policy_kwargs n_critics={self.policy_kwargs.get('n_critics')}: "
                "for an asymmetric loss on a critic ensemble use TD2GN(..., asymmetry=alpha)."
            )
        super()._setup_model()

    def _algorithm_policy_kwargs(self) -> dict[str, Any]:
        return {**super()._algorithm_policy_kwargs(), "n_critics": 1}


class AQLThesis(TD2GNThesis, AQL):
    """
    AQL with the thesis' configuration (section 3.2): learning rate 3e-4, tau 0.005 and an actor without
    normalization, as :class:`~sb3_stabq.td2gn.td2gn.TD2GNThesis` is to TD2GN. The arguments are :class:`AQL`'s.
    In the RL Zoo: ``--algo aql_thesis``.
    """
