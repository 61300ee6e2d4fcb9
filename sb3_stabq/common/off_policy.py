"""The training pieces every algorithm of the package shares, on top of SB3's ``OffPolicyAlgorithm``.

- the critic update: TD target from the (target) critic ensemble's minimum, the asymmetric TD loss;
- the target critic: an EMA with rate ``tau``, or none at all when ``tau == 1`` (the online critic under
  ``no_grad`` gives the target);
- the guard against non-finite losses (SPEC 8);
- loading that turns a truncated or corrupted file into a clear error.
"""

from __future__ import annotations

import io
import json
import pathlib
import pickle
import zipfile
import zlib
from typing import Any, ClassVar, Literal, TypeVar

import torch as th
from gymnasium import spaces
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.save_util import open_path
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, MaybeCallback, ReplayBufferSamples
from stable_baselines3.common.utils import get_parameters_by_name

from sb3_stabq.common.critics import EnsembleCritic
from sb3_stabq.common.losses import check_asymmetry, ensemble_critic_loss, twin_min_td_target
from sb3_stabq.common.policies import EnsembleCriticPolicy

SelfEnsembleCriticAlgorithm = TypeVar("SelfEnsembleCriticAlgorithm", bound="EnsembleCriticAlgorithm")
NonFinitePolicy = Literal["raise", "skip"]
# What reading a damaged zip / pickle / torch file raises, deep inside zipfile, pickle or torch.
_DAMAGED_FILE_ERRORS = (zipfile.BadZipFile, EOFError, pickle.UnpicklingError, RuntimeError, zlib.error, json.JSONDecodeError)


class NonFiniteLossError(FloatingPointError):
    """A loss or Q-value became NaN or infinite during training."""


class ModelLoadError(ValueError):
    """A saved model or replay buffer could not be read (truncated, corrupted, or not a saved file)."""


def check_saved_model(path: str | pathlib.Path | io.BufferedIOBase) -> str | None:
    """
    Check that ``path`` is an intact SB3 model archive: a zip whose members all pass their CRC check and
    that holds the ``data`` and ``policy.pth`` entries. Raises ``zipfile.BadZipFile`` otherwise.

    :return: the package algorithm that saved it (``algorithm_name``; ``None`` for files saved before it was recorded)
    """
    file = open_path(path, "r", suffix="zip")
    start = file.tell()
    try:
        with zipfile.ZipFile(file) as archive:
            damaged = archive.testzip()
            missing = {"data", "policy.pth"} - set(archive.namelist())
            data = {} if damaged is not None or missing else json.loads(archive.read("data"))
    finally:
        file.seek(start)
        if not isinstance(path, io.BufferedIOBase):
            file.close()
    if damaged is not None:
        raise zipfile.BadZipFile(f"the archive member {damaged!r} fails its CRC check")
    if missing:
        raise zipfile.BadZipFile(f"the archive lacks {sorted(missing)}")
    name = data.get("algorithm_name")
    return name if isinstance(name, str) else None


def _load_error(cls: type, path: Any, error: Exception) -> ModelLoadError:
    return ModelLoadError(
        f"Could not load a {cls.__name__} model from {path}: the file is truncated, corrupted, wasn't a zip-file, or is "
        f"not a model saved with {cls.__name__}.save() ({type(error).__name__}: {error}). "
        "Load an intact copy, e.g. the latest checkpoint."
    )


class EnsembleCriticAlgorithm(OffPolicyAlgorithm):
    """
    Base of TD2GN, AQL and SACLite: an actor trained against a normalized critic ensemble.

    The subclass's ``train`` samples the replay buffer, computes the next actions and calls
    :meth:`_critic_step`, then updates its actor with :meth:`_optimizer_step` and calls :meth:`_update_target`.

    :param asymmetry: alpha of the asymmetric critic loss (SPEC 3.2), in (0, 1); 0.5 is the squared error
    :param on_non_finite: ``"raise"`` stops training with :class:`NonFiniteLossError` naming the timestep;
        ``"skip"`` skips that update and counts it in ``train/skipped_updates``
    :param kwargs: the arguments of SB3's ``OffPolicyAlgorithm``
    """

    policy: EnsembleCriticPolicy
    actor: BasePolicy
    critic: EnsembleCritic
    critic_target: EnsembleCritic | None
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]]

    def __init__(self, *args: Any, asymmetry: float = 0.5, on_non_finite: NonFinitePolicy = "raise", **kwargs: Any) -> None:
        kwargs.update(sde_support=False, supported_action_spaces=(spaces.Box,), support_multi_env=True)
        super().__init__(*args, **kwargs)
        self.asymmetry = asymmetry
        self.on_non_finite = on_non_finite
        self.skipped_updates = 0

    def _setup_model(self) -> None:
        self.asymmetry = check_asymmetry(self.asymmetry)
        if not 0.0 <= self.tau <= 1.0:
            raise ValueError(
                f"tau={self.tau!r} must be in [0, 1]: 0.005 is the usual EMA rate, 1.0 means no target network, "
                "0 a frozen one."
            )
        if self.on_non_finite not in ("raise", "skip"):
            raise ValueError(f"on_non_finite={self.on_non_finite!r}: use 'raise' (stop training) or 'skip' (skip the update).")
        self.algorithm_name = self._algorithm_family()  # saved, so that load() can name the class a file needs
        # The policy gets the algorithm's own settings on top of the user's policy_kwargs, which stay as given
        # (SB3's load(path, policy_kwargs=...) compares them with the saved ones).
        user_policy_kwargs = self.policy_kwargs
        self.policy_kwargs = {**user_policy_kwargs, **self._algorithm_policy_kwargs()}
        try:
            super()._setup_model()
        finally:
            self.policy_kwargs = user_policy_kwargs
        self.actor = self.policy.actor
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target
        self._critic_params: list[th.Tensor] = list(self.critic.parameters())
        self._critic_target_params: list[th.Tensor] = (
            [] if self.critic_target is None else list(self.critic_target.parameters())
        )
        # Running statistics (BatchNorm in a features extractor) are copied to the target, as SB3's TD3/SAC do.
        self._critic_stats = get_parameters_by_name(self.critic, ["running_"])
        self._critic_target_stats = (
            [] if self.critic_target is None else get_parameters_by_name(self.critic_target, ["running_"])
        )

    @classmethod
    def _algorithm_family(cls) -> str:
        """The package's algorithm this class is (itself, or the one a user's subclass derives from)."""
        return next(klass.__name__ for klass in cls.__mro__ if klass.__module__.startswith("sb3_stabq."))

    def _algorithm_policy_kwargs(self) -> dict[str, Any]:
        """Policy arguments that follow from the algorithm's own: the target critic exists only when ``tau < 1``."""
        return {"use_target_critic": self.tau < 1.0}

    def _critic_step(
        self, data: ReplayBufferSamples | DictReplayBufferSamples, next_actions: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor]:
        """
        One gradient step of the critic ensemble on ``data`` with next actions ``a'``.

        :return: the (detached) critic loss and mean online Q-value
        """
        discounts = self.gamma if data.discounts is None else data.discounts
        with th.no_grad():
            target_critic = self.critic if self.critic_target is None else self.critic_target
            target_q = twin_min_td_target(
                data.rewards, data.dones, discounts, target_critic(data.next_observations, next_actions)
            )
        current_q = self.critic(data.observations, data.actions)
        loss = ensemble_critic_loss(current_q, target_q, self.asymmetry)
        self._optimizer_step(self.critic.optimizer, loss, "critic loss")
        return loss.detach(), current_q.detach().mean()

    def _actor_q(self, obs: Any, actions: th.Tensor) -> th.Tensor:
        """
        ``Q_i(s, a)`` for the actor loss: ``(n_critics, batch, 1)``, differentiable in ``actions`` only. The
        critic's parameters take no gradient here (the actor's optimizer would ignore it), which saves the
        weight-gradient half of the critic's backward pass.
        """
        for param in self._critic_params:
            param.requires_grad_(False)
        try:
            return self.critic(obs, actions)
        finally:
            for param in self._critic_params:
                param.requires_grad_(True)

    def _optimizer_step(self, optimizer: th.optim.Optimizer, loss: th.Tensor, name: str) -> None:
        """Back-propagate ``loss`` and step ``optimizer``, unless the loss is not finite (see ``on_non_finite``)."""
        optimizer.zero_grad(set_to_none=True)
        if not th.isfinite(loss):
            self._handle_non_finite(name, loss)
            return
        loss.backward()
        optimizer.step()

    def _handle_non_finite(self, name: str, loss: th.Tensor) -> None:
        if self.on_non_finite == "skip":
            self.skipped_updates += 1
            return
        raise NonFiniteLossError(
            f"{type(self).__name__}: the {name} is {loss.item()} at timestep {self.num_timesteps} "
            f"(gradient step {self._n_updates}); nothing was updated with it. Check the environment's rewards and "
            "observations for NaN/inf, lower the learning rate, or pass on_non_finite='skip' to skip such updates."
        )

    @th.no_grad()
    def _update_target(self) -> None:
        """
        EMA of the critic: ``target <- (1 - tau) * target + tau * online``, one fused call for all tensors;
        running statistics (BatchNorm) are copied.

        Under ``no_grad``: in grad mode, the in-place lerp with the online parameters (which require grad)
        would record a ``LerpBackward`` node on every target parameter at every update, each holding the
        previous one, so the target would become a non-leaf whose autograd graph grows without end (about
        3 KB per update, which also fragments the heap into gigabytes; see benchmarks/results/memory.md).
        """
        if self._critic_target_params:
            th._foreach_lerp_(self._critic_target_params, self._critic_params, self.tau)
        if self._critic_target_stats:
            th._foreach_copy_(self._critic_target_stats, self._critic_stats)

    def _record_train_stats(self, stats: dict[str, list[th.Tensor]]) -> None:
        """Log the means of per-gradient-step statistics with one conversion per call of ``train``."""
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for key, values in stats.items():
            if values:
                self.logger.record(f"train/{key}", th.stack(values).mean().item())
        if self.skipped_updates:
            self.logger.record("train/skipped_updates", self.skipped_updates)

    def learn(
        self: SelfEnsembleCriticAlgorithm,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfEnsembleCriticAlgorithm:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfEnsembleCriticAlgorithm], path: str | pathlib.Path | io.BufferedIOBase, *args: Any, **kwargs: Any
    ) -> SelfEnsembleCriticAlgorithm:
        """
        SB3's ``load``, with a clear :class:`ModelLoadError` for a truncated or corrupted file, and a
        ``ValueError`` naming the right class for a file saved by another algorithm (e.g. TD2GN into AQL).
        """
        try:
            saved_by = check_saved_model(path)
        except _DAMAGED_FILE_ERRORS as error:
            raise _load_error(cls, path, error) from error
        if saved_by is not None and saved_by != cls._algorithm_family():
            raise ValueError(
                f"{path} holds a model saved by {saved_by}, which {cls.__name__} cannot load: load it with "
                f"{saved_by}.load(path) (from sb3_stabq import {saved_by})."
            )
        try:
            return super().load(path, *args, **kwargs)
        except _DAMAGED_FILE_ERRORS as error:
            raise _load_error(cls, path, error) from error

    def load_replay_buffer(self, path: str | pathlib.Path | io.BufferedIOBase, truncate_last_traj: bool = True) -> None:
        """SB3's ``load_replay_buffer``, with a clear :class:`ModelLoadError` for a truncated or corrupted file."""
        try:
            super().load_replay_buffer(path, truncate_last_traj)
        except _DAMAGED_FILE_ERRORS as error:
            raise ModelLoadError(
                f"Could not load a replay buffer from {path}: the file is truncated, corrupted or not a buffer saved "
                f"with save_replay_buffer() ({type(error).__name__}: {error})."
            ) from error

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "actor",
            "critic",
            "critic_target",
            "_critic_params",
            "_critic_target_params",
            "_critic_stats",
            "_critic_target_stats",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "actor.optimizer", "critic.optimizer"], []
