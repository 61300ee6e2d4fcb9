"""The training pieces every algorithm of the package shares, on top of SB3's ``OffPolicyAlgorithm``.

- the replay buffer: float64 observations (MuJoCo's) stored as float32 (``sb3_stabq.infra.buffers``);
- the training loop: ``train`` samples the buffer and runs the subclass's ``_gradient_step`` (all the update's
  tensor work, one function), eager or compiled (``compile_update``, see ``sb3_stabq.update.compile``);
- the critic update: TD target from the (target) critic ensemble's minimum, the asymmetric TD loss, whose alpha
  ``asymmetry="auto"`` adjusts during training (``sb3_stabq.update.asymmetry``);
- the optimizer steps: Adam's formula on the optimizers' own state (``sb3_stabq.update.optim``);
- the target critic: an EMA with rate ``tau``, or none at all when ``tau == 1`` (the online critic under
  ``no_grad`` gives the target);
- the guard against non-finite losses (``on_non_finite``: stop with an error naming the step, or skip the update);
- loading that turns a truncated or corrupted file into a clear error.
"""

from __future__ import annotations

import io
import json
import math
import pathlib
import pickle
import warnings
import zipfile
import zlib
from collections import defaultdict
from collections.abc import Callable
from typing import Any, ClassVar, Literal, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.save_util import open_path
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, MaybeCallback, ReplayBufferSamples, Schedule
from stable_baselines3.common.utils import get_parameters_by_name, obs_as_tensor

from sb3_stabq.infra.buffers import store_observations_as_float32
from sb3_stabq.networks.critics import EnsembleCritic
from sb3_stabq.networks.policies import EnsembleCriticPolicy
from sb3_stabq.update import asymmetry as auto_asymmetry
from sb3_stabq.update.compile import (
    AUTO_COMPILE_MIN_STEPS,
    CompileUpdate,
    check_compile_update,
    compile_gradient_step,
    is_compile_error,
)
from sb3_stabq.update.losses import ensemble_critic_loss, ensemble_min_td_target
from sb3_stabq.update.optim import TensorState, adam_state, adam_step, hyperparameters, supports_tensor_step
from sb3_stabq.update.precision import Precision, autocast, uses_bf16

SelfEnsembleCriticAlgorithm = TypeVar("SelfEnsembleCriticAlgorithm", bound="EnsembleCriticAlgorithm")
NonFinitePolicy = Literal["raise", "skip"]
GradientStep = Callable[[ReplayBufferSamples | DictReplayBufferSamples, th.Tensor], dict[str, th.Tensor]]
# What reading a damaged zip / pickle / torch file raises, deep inside zipfile, pickle or torch.
_DAMAGED_FILE_ERRORS = (zipfile.BadZipFile, EOFError, pickle.UnpicklingError, RuntimeError, zlib.error, json.JSONDecodeError)


class NonFiniteLossError(FloatingPointError):
    """A loss or Q-value became NaN or infinite during training."""


class ModelLoadError(ValueError):
    """A saved model or replay buffer could not be read (truncated, corrupted, or not a saved file)."""


def check_saved_model(path: str | pathlib.Path | io.BufferedIOBase) -> dict[str, Any]:
    """
    Check that ``path`` is an intact SB3 model archive: a zip whose members all pass their CRC check and
    that holds the ``data`` and ``policy.pth`` entries. Raises ``zipfile.BadZipFile`` otherwise.

    :return: its saved attributes as stored (JSON), e.g. ``algorithm_name``, the package algorithm that saved it
        (absent from files saved before it was recorded)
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
    return data


def _load_error(cls: type, path: Any, error: Exception) -> ModelLoadError:
    return ModelLoadError(
        f"Could not load a {cls.__name__} model from {path}: the file is truncated, corrupted, wasn't a zip-file, or is "
        f"not a model saved with {cls.__name__}.save() ({type(error).__name__}: {error}). "
        "Load an intact copy, e.g. the latest checkpoint."
    )


class EnsembleCriticAlgorithm(OffPolicyAlgorithm):
    """
    Base of TD2GN, AQL and SACLite: an actor trained against a normalized critic ensemble.

    ``train`` samples the replay buffer and calls the subclass's :meth:`_gradient_step`, which computes the next
    actions, calls :meth:`_critic_step`, updates its actor with :meth:`_optimizer_step` and calls
    :meth:`_update_target`, and returns its statistics. With ``compile_update`` that one function is compiled.

    :param asymmetry: alpha of the asymmetric critic loss (thesis 3.4), in (0, 1); 0.5 is the squared error.
        ``"auto"`` / ``"auto_<alpha>"``: adjusted during training from 0.5 / ``<alpha>`` (see
        :meth:`_adjust_asymmetry`); the current value is the tensor ``asymmetry_tensor``, saved with the model
    :param on_non_finite: ``"raise"`` stops training with :class:`NonFiniteLossError` naming the timestep;
        ``"skip"`` skips that update and counts it in ``train/skipped_updates``. Either way no parameter is
        updated with a non-finite loss.
    :param compile_update: ``"auto"`` (default) compiles the gradient step with ``torch.compile`` for a
        ``learn()`` call of at least 20k training steps (a CUDA model is also captured in a CUDA graph) and runs
        it eagerly otherwise; ``True`` always compiles, ``False`` never, ``"cuda-graphs"`` compiles and captures
        (CUDA only). Both paths compute the same update.
    :param precision: ``"fp32"`` (default), ``"bf16"`` (the update's matrix products in bfloat16, the weights and
        Adam's state in float32) or ``"auto"`` (bf16 where the hardware has it); see ``sb3_stabq.update.precision``
    :param kwargs: the arguments of SB3's ``OffPolicyAlgorithm``
    """

    policy: EnsembleCriticPolicy
    actor: BasePolicy
    critic: EnsembleCritic
    critic_target: EnsembleCritic | None
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]]

    # Statistics of _gradient_step that are losses: an optimizer step skips itself where they are not finite.
    _guarded_losses: ClassVar[dict[str, str]] = {"critic_loss": "critic loss", "actor_loss": "actor loss"}
    # asymmetry="auto" compares Q with observed returns: it needs Q to value the returns alone (no entropy bonus).
    _supports_auto_asymmetry: ClassVar[bool] = True
    #: Policy arguments a model gets unless ``policy_kwargs`` gives them (``policy_kwargs`` stays as given). A model
    #: keeps them as ``policy_defaults``, which is saved with it: a file saved before they were recorded was built
    #: with the policy's own defaults, and loads so.
    default_policy_kwargs: ClassVar[dict[str, Any]] = {}

    def __init__(
        self,
        *args: Any,
        asymmetry: float | str = 0.5,
        on_non_finite: NonFinitePolicy = "raise",
        compile_update: CompileUpdate = "auto",
        precision: Precision = "fp32",
        **kwargs: Any,
    ) -> None:
        kwargs.update(sde_support=False, supported_action_spaces=(spaces.Box,), support_multi_env=True)
        super().__init__(*args, **kwargs)
        self.policy_defaults = dict(self.default_policy_kwargs)
        self.asymmetry = asymmetry
        self.on_non_finite = on_non_finite
        self.compile_update = compile_update
        self.precision = precision
        self.skipped_updates = 0
        self._next_asymmetry_update = 0  # asymmetry="auto": the step of the next adjustment (0: not yet scheduled)
        self._q_bias = float("nan")

    def _setup_model(self) -> None:
        initial_asymmetry, self._auto_asymmetry = auto_asymmetry.parse_asymmetry(self.asymmetry)
        if self._auto_asymmetry and not self._supports_auto_asymmetry:
            raise ValueError(
                f"asymmetry={self.asymmetry!r}: {type(self).__name__}'s soft Q-values include the entropy bonus, which "
                "the observed returns that 'auto' calibrates against do not; pass a fixed alpha, or use TD2GN / AQL."
            )
        if not 0.0 <= self.tau <= 1.0:
            raise ValueError(
                f"tau={self.tau!r} must be in [0, 1]: 0.005 is the usual EMA rate, 1.0 means no target network, "
                "0 a frozen one."
            )
        if self.on_non_finite not in ("raise", "skip"):
            raise ValueError(f"on_non_finite={self.on_non_finite!r}: use 'raise' (stop training) or 'skip' (skip the update).")
        check_compile_update(self.compile_update, self.device)
        self._bf16 = uses_bf16(self.precision, self.device)
        self.algorithm_name = self._algorithm_family()  # saved, so that load() can name the class a file needs
        # The policy gets the algorithm's own settings on top of the user's policy_kwargs, which stay as given
        # (SB3's load(path, policy_kwargs=...) compares them with the saved ones).
        user_policy_kwargs = self.policy_kwargs
        self.policy_kwargs = {**self.policy_defaults, **user_policy_kwargs, **self._algorithm_policy_kwargs()}
        try:
            super()._setup_model()
        finally:
            self.policy_kwargs = user_policy_kwargs
        if self._vec_normalize_env is None:  # VecNormalize normalizes the stored float64 rows in float64: left alone
            store_observations_as_float32(self.replay_buffer)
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
        self._reset_update_state()
        self._use_compiled = self.compile_update in (True, "cuda-graphs")
        # alpha as the update reads it, fixed or "auto" (``asymmetry`` stays the user's value): an input of the
        # compiled update, so that changing it does not recompile
        self.asymmetry_tensor = th.tensor(initial_asymmetry, device=self.device)
        self._calibrator = auto_asymmetry.AsymmetryCalibrator(self.gamma, initial_asymmetry) if self._auto_asymmetry else None

    def _reset_update_state(self) -> None:
        """Forget the optimizer-state views and the compiled step (after loading, which replaces the state)."""
        self._adam: dict[int, tuple[TensorState, dict[str, Any]]] = {}
        self._compiled_step: GradientStep | None = None
        self._lr_tensor = th.zeros((), device=self.device)

    def _optimizers(self) -> list[th.optim.Optimizer]:
        """The optimizers ``train`` steps (their learning rates follow ``lr_schedule``)."""
        return [self.actor.optimizer, self.critic.optimizer]

    def _gradient_step(self, data: ReplayBufferSamples | DictReplayBufferSamples, lr: th.Tensor) -> dict[str, th.Tensor]:
        """
        One gradient step of every network on ``data`` with learning rate ``lr`` (a 0-d tensor): all the tensor
        work of an update, and nothing else, so that it can be compiled as one graph.

        :return: detached statistics to log, among them the losses named in ``_guarded_losses``
        """
        raise NotImplementedError

    def _gradient_step_function(self) -> GradientStep:
        """``_gradient_step`` itself, or its compiled version (built once, see ``compile_update``)."""
        if not self._use_compiled:
            return self._gradient_step
        if self._compiled_step is None:
            cuda_graphs = self.device.type == "cuda" and self.compile_update in ("auto", "cuda-graphs")
            for optimizer in self._optimizers():
                if not supports_tensor_step(optimizer):
                    continue
                state, _ = self._adam_of(optimizer)  # the optimizer state exists before the step is traced
                if cuda_graphs:  # it stays at its address: no copy per graph replay
                    for tensor in (tensor for tensors in state for tensor in tensors):
                        th._dynamo.mark_static_address(tensor)
            cpp_wrapper = self.device.type == "cpu"
            self._compiled_step = compile_gradient_step(self._gradient_step, cuda_graphs, cpp_wrapper)
        return self._compiled_step

    def _adam_of(self, optimizer: th.optim.Optimizer) -> tuple[TensorState, dict[str, Any]]:
        key = id(optimizer)
        if key not in self._adam:
            self._adam[key] = (adam_state(optimizer), hyperparameters(optimizer))
        return self._adam[key]

    def _give_up_compiling(self, error: Exception) -> GradientStep:
        """Compiling failed (no C++ compiler, a damaged compile cache, ...): warn and train on with the eager step."""
        warnings.warn(
            f"{type(self).__name__}: compiling the update failed ({type(error).__name__}: {str(error).strip()[:500]}); "
            "training continues with the eager update, which computes the same numbers more slowly. If the message "
            "names a file of the compile cache, delete that cache (TORCHINDUCTOR_CACHE_DIR, by default "
            "/tmp/torchinductor_$USER: an interrupted compilation can leave a damaged file there); pass "
            "compile_update=False to skip compiling.",
            RuntimeWarning,
            stacklevel=3,
        )
        self._use_compiled = False
        return self._gradient_step

    def _resolve_compile_update(self, total_timesteps: int) -> None:
        """Decide for this ``learn()`` call whether ``train`` runs the compiled step (``"auto"``: long runs only)."""
        if self.compile_update == "auto":
            training_steps = total_timesteps - max(0, self.learning_starts - self.num_timesteps)
            self._use_compiled = training_steps >= AUTO_COMPILE_MIN_STEPS
        else:
            self._use_compiled = self.compile_update in (True, "cuda-graphs")

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        if self._auto_asymmetry:
            self._adjust_asymmetry()
        self.policy.set_training_mode(True)
        optimizers = self._optimizers()
        self._update_learning_rate(optimizers)
        self._lr_tensor.fill_(optimizers[0].param_groups[0]["lr"])
        step = self._gradient_step_function()
        stats: dict[str, list[th.Tensor]] = defaultdict(list)
        with autocast(self.device, self._bf16):
            for _ in range(gradient_steps):
                self._n_updates += 1
                data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
                try:
                    outputs = step(data, self._lr_tensor)
                except Exception as error:
                    if not (self._use_compiled and is_compile_error(error)):
                        raise
                    # Raised while compiling the one graph, before it ran: nothing was updated; the eager step is exact.
                    step = self._give_up_compiling(error)
                    outputs = step(data, self._lr_tensor)
                for key, value in outputs.items():
                    stats[key].append(value)
        self._record_train_stats(stats, gradient_steps)

    @classmethod
    def _algorithm_family(cls) -> str:
        """The package's algorithm this class is (itself, or the one a user's subclass derives from). A
        :class:`ThesisConfiguration` (``TD2GNThesis``, ...) is a configuration of its algorithm (other defaults, the same
        model): their files load into each other."""
        return next(
            klass.__name__
            for klass in cls.__mro__
            if klass.__module__.startswith("sb3_stabq.") and not issubclass(klass, ThesisConfiguration)
        )

    def _algorithm_policy_kwargs(self) -> dict[str, Any]:
        """Policy arguments that follow from the algorithm's own: the target critic exists only when ``tau < 1``."""
        return {"use_target_critic": self.tau < 1.0}

    def _critic_step(
        self, data: ReplayBufferSamples | DictReplayBufferSamples, next_actions: th.Tensor, lr: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor]:
        """
        One gradient step of the critic ensemble on ``data`` with next actions ``a'``.

        :return: the (detached) critic loss and mean online Q-value
        """
        discounts = self.gamma if data.discounts is None else data.discounts
        with th.no_grad():
            target_critic = self.critic if self.critic_target is None else self.critic_target
            target_q = ensemble_min_td_target(
                data.rewards, data.dones, discounts, target_critic(data.next_observations, next_actions)
            )
        current_q = self.critic(data.observations, data.actions)
        loss = ensemble_critic_loss(current_q, target_q, self.asymmetry_tensor)
        return self._optimizer_step(self.critic.optimizer, loss, lr), current_q.detach().mean()

    def _adjust_asymmetry(self) -> None:
        """
        ``asymmetry="auto"``: every ``UPDATE_EVERY`` steps (from ``WARMUP_STEPS`` after ``learning_starts``), move
        alpha by the relative bias of the critic against the discounted returns observed in the newest rows of the
        replay buffer (``sb3_stabq.update.asymmetry``; over-estimation raises alpha). Logs ``train/asymmetry`` and
        ``train/q_bias``.
        """
        if self._next_asymmetry_update == 0:
            self._next_asymmetry_update = self.learning_starts + auto_asymmetry.WARMUP_STEPS
        if self.num_timesteps >= self._next_asymmetry_update:
            self._next_asymmetry_update = self.num_timesteps + auto_asymmetry.UPDATE_EVERY
            self.policy.set_training_mode(False)  # the critic and actor evaluate; train() sets training mode after
            assert self._calibrator is not None
            points = self._monte_carlo_points(self._calibrator)
            if points is not None:
                observations, actions, returns = points
                with th.no_grad():
                    q_values = self.critic(observations, actions).amin(dim=0).squeeze(-1)
                alpha, self._q_bias = self._calibrator.next_alpha(float(self.asymmetry_tensor), q_values, returns)
                self.asymmetry_tensor.fill_(alpha)
        self.logger.record("train/asymmetry", float(self.asymmetry_tensor))
        if math.isfinite(self._q_bias):
            self.logger.record("train/q_bias", self._q_bias)

    def _monte_carlo_points(self, calibrator: auto_asymmetry.AsymmetryCalibrator) -> tuple[Any, th.Tensor, th.Tensor] | None:
        """``calibrator``'s points of the replay buffer (observations, actions, observed returns) as tensors."""
        assert self.replay_buffer is not None
        target_critic = self.critic if self.critic_target is None else self.critic_target

        def bootstrap(next_observations: Any) -> np.ndarray:  # min_i Q_target(s_T, pi(s_T))
            observations = self._as_tensor(next_observations)
            with th.no_grad():
                return target_critic(observations, self.actor(observations)).amin(dim=0).squeeze(-1).cpu().numpy()

        points = calibrator.points(self.replay_buffer, bootstrap, self._vec_normalize_env)
        if points is None:
            return None
        observations, actions, returns = points
        return (
            self._as_tensor(observations),
            th.as_tensor(actions, device=self.device),
            th.as_tensor(returns, dtype=th.float32, device=self.device),
        )

    def _as_tensor(self, observations: Any) -> Any:
        return obs_as_tensor(observations, self.device)  # type: ignore[arg-type]

    def _optimizer_step(self, optimizer: th.optim.Optimizer, loss: th.Tensor, lr: th.Tensor) -> th.Tensor:
        """
        Step ``optimizer``'s parameters along the gradient of ``loss`` (and only theirs: the actor loss computes
        no gradient for the critic's weights), unless the loss is not finite: then nothing changes, and
        ``train`` reports it (see ``on_non_finite``).

        :return: the loss, detached
        """
        finite = th.isfinite(loss)
        if supports_tensor_step(optimizer):
            state, constants = self._adam_of(optimizer)
            grads = th.autograd.grad(loss, state[0], allow_unused=True, materialize_grads=True)
            with th.no_grad():
                adam_step(state, grads, lr, finite, **constants)
        else:  # another torch.optim optimizer: its own step (a graph break when compiled)
            params = optimizer.param_groups[0]["params"]
            grads = th.autograd.grad(loss, params, allow_unused=True, materialize_grads=True)
            if finite:
                for param, grad in zip(params, grads, strict=True):
                    param.grad = grad
                optimizer.step()
                optimizer.zero_grad(set_to_none=True)
        return loss.detach()

    def _check_finite_losses(self, stats: dict[str, list[th.Tensor]], means: dict[str, float], gradient_steps: int) -> None:
        """After the gradient steps of ``train``: count or raise on the non-finite losses."""
        names = [key for key in self._guarded_losses if key in means]
        if all(math.isfinite(means[key]) for key in names):  # a mean is finite iff all its losses are
            return
        losses = th.stack([th.stack(stats[key]) for key in names])  # (n_losses, gradient_steps)
        non_finite = ~th.isfinite(losses)
        if self.on_non_finite == "skip":
            self.skipped_updates += int(non_finite.sum())
            return
        loss_index, step_index = (int(i) for i in non_finite.nonzero()[0])
        gradient_step = self._n_updates - gradient_steps + step_index + 1
        raise NonFiniteLossError(
            f"{type(self).__name__}: the {self._guarded_losses[names[loss_index]]} is "
            f"{losses[loss_index, step_index].item()} at timestep {self.num_timesteps} (gradient step {gradient_step}); "
            "nothing was updated with it. Check the environment's rewards and observations for NaN/inf, lower the "
            "learning rate, or pass on_non_finite='skip' to skip such updates."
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

    def _record_train_stats(self, stats: dict[str, list[th.Tensor]], gradient_steps: int) -> None:
        """Check the losses and log the means of the per-gradient-step statistics, with one device sync per call."""
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if not stats:
            return
        values = th.stack([th.stack(v).mean() for v in stats.values()]).tolist()
        means = dict(zip(stats, values, strict=True))
        self._check_finite_losses(stats, means, gradient_steps)
        for key, value in means.items():
            self.logger.record(f"train/{key}", value)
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
        self._resolve_compile_update(total_timesteps)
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
            saved = check_saved_model(path)
        except _DAMAGED_FILE_ERRORS as error:
            raise _load_error(cls, path, error) from error
        saved_by = saved.get("algorithm_name")
        if "policy_defaults" not in saved:  # saved before they were recorded: built with the policy's own defaults
            kwargs.setdefault("policy_defaults", {})
        if isinstance(saved_by, str) and saved_by != cls._algorithm_family():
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
            "_adam",
            "_compiled_step",
            "_lr_tensor",
            "_use_compiled",
            "_auto_asymmetry",
            "_calibrator",
            "_bf16",
            "asymmetry_tensor",  # saved as a torch variable
        ]

    def set_parameters(self, *args: Any, **kwargs: Any) -> None:
        super().set_parameters(*args, **kwargs)
        self._reset_update_state()  # loading replaced the optimizers' state tensors

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "actor.optimizer", "critic.optimizer"], ["asymmetry_tensor"]


class ThesisConfiguration(EnsembleCriticAlgorithm):
    """
    The thesis' configuration (section 3.2) of the algorithm it is mixed into first (``class TD2GNThesis(
    ThesisConfiguration, TD2GN)``): learning rate 3e-4, tau 0.005 and an actor without normalization
    (``actor_norm=None``), which were the package's defaults until the recipe_1e5 suites moved them to 1e-3, 0.02 and a
    GroupNorm actor. Otherwise the same algorithm and model; the arguments are the algorithm's.
    """

    default_policy_kwargs: ClassVar[dict[str, Any]] = {"actor_norm": None}

    def __init__(
        self, policy: Any, env: Any, learning_rate: float | Schedule = 3e-4, tau: float = 0.005, **kwargs: Any
    ) -> None:
        super().__init__(policy, env, learning_rate=learning_rate, tau=tau, **kwargs)
