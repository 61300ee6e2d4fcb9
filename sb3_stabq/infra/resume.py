"""A training run that survives interruption: :class:`ResumableTraining` checkpoints it and continues it.

Every ``checkpoint_freq`` steps (at the next end of an episode), and on SIGTERM / SIGINT / SIGUSR1 (after the step in
progress and its gradient steps), the callback writes a checkpoint (``sb3_stabq.infra.checkpoint``) of everything an
uninterrupted run would still have: the model with its optimizers and counters, the replay buffer (only the rows
added since the previous checkpoint), the random states (torch, numpy, ``random``, the action space, every training
and evaluation environment), the state of the other callbacks of the ``learn()`` call (an ``EvalCallback``'s
evaluations so far, best score and best model; a callback's own ``state_dict()``), VecNormalize's statistics, and the
files an uninterrupted run would have written so far: the training environments' Monitor CSVs and the logger's
``progress.csv``. Starting the same ``learn()`` again with the same callback continues from the newest intact
checkpoint, and rewrites those files (``evaluations.npz``, ``best_model.zip``, the monitors, ``progress.csv``) as they
were at the checkpoint, in the folders the resumed run writes to (the RL Zoo opens a new ``ENV_<n+1>`` folder for
every start). After a signal it exits with :data:`RESUMABLE_EXIT` ("interrupted, resumable"). Once the training has
run to its end, the first signal lets the process finish what follows (an RL Zoo run saves its model and exits 0, a
finished run) and a second one acts as it did before ``learn()``: a scheduler's SIGTERM in that last second would
otherwise kill a finished run, which then trains again from its last periodic checkpoint (seen on Slurm,
``tests/test_slurm.py``).

A callback keeps its own state across a resumption by defining ``state_dict() -> dict`` and
``load_state_dict(state)`` (as ``QOverestimationCallback`` does). TensorBoard event files are not carried over: the
resumed run's events start at the resumed step in a new event file.

What cannot be restored: the physics state of an environment in the middle of an episode. Periodic checkpoints are
therefore taken at the end of an episode, where the environments' random states before their reset are enough to
redraw the same next episode, and a resumed run is then the uninterrupted one, number for number. A checkpoint taken
on a signal is mid-episode: the run continues with a new episode, and from there it differs from an uninterrupted run.
"""

from __future__ import annotations

import inspect
import os
import pickle
import random
import shutil
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.logger import CSVOutputFormat
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.save_util import load_from_zip_file, recursive_setattr
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_stabq.infra.checkpoint import Checkpoint, CheckpointStore

# Constructor values a resumed run must share with the interrupted one (where the model has them): set_parameters
# restores the weights only, so a model built with other values would go on training differently without a word.
CONSTRUCTION = (
    "learning_rate", "tau", "gamma", "batch_size", "learning_starts", "gradient_steps", "exploration_noise",
    "target_policy_noise", "target_noise_clip", "actor_noise", "asymmetry",
)  # fmt: skip
RESUMABLE_EXIT = 75  # EX_TEMPFAIL: the run stopped on a signal after writing a checkpoint; run it again to continue
SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1)
# Attributes of the model that its zip holds and a resumed run needs (the policy and optimizers load separately).
MODEL_STATE = (
    "num_timesteps",
    "_n_updates",
    "_episode_num",
    "ep_info_buffer",
    "ep_success_buffer",
    "action_noise",
    "skipped_updates",
    "_next_asymmetry_update",
    "_q_bias",
)
EVAL_STATE = (
    "evaluations_results",
    "evaluations_timesteps",
    "evaluations_length",
    "evaluations_successes",
    "best_mean_reward",
    "last_mean_reward",
)
MONITOR_STATE = ("episode_returns", "episode_lengths", "episode_times", "total_steps")
BEST_MODEL = "best_model.zip"


def _callbacks(callback: BaseCallback | None) -> Iterator[BaseCallback]:
    """``callback`` and every callback inside it (lists, and an EvalCallback's ``callback_on_new_best``)."""
    if callback is None:
        return
    yield callback
    if isinstance(callback, CallbackList):
        for child in callback.callbacks:
            yield from _callbacks(child)
    for name in ("callback", "callback_on_new_best"):
        inner = getattr(callback, name, None)
        if isinstance(inner, BaseCallback):
            yield from _callbacks(inner)


def _random_state(generator: np.random.Generator | np.random.RandomState) -> dict[str, Any]:
    """The state of an environment's ``np_random``: a Generator's, or a legacy RandomState's (dm_control's, which
    shimmy's environments give as their ``np_random``)."""
    if isinstance(generator, np.random.RandomState):
        return {"random_state": generator.get_state()}
    return dict(generator.bit_generator.state)


def _random_generator(state: dict[str, Any]) -> np.random.Generator | np.random.RandomState:
    """A new ``np_random`` in ``state`` (from :func:`_random_state`)."""
    if "random_state" in state:
        legacy = np.random.RandomState()
        legacy.set_state(state["random_state"])
        return legacy
    generator = np.random.Generator(getattr(np.random, state["bit_generator"])())
    generator.bit_generator.state = state
    return generator


def _env_random_states(env: VecEnv) -> list[dict[str, Any]]:
    return [_random_state(generator) for generator in env.get_attr("np_random")]


def _set_env_random_states(env: VecEnv, states: list[dict[str, Any]]) -> None:
    """Set each environment's ``np_random``; a seed still pending for its next reset (``VecEnv.seed``) is dropped, or
    that reset would reseed it."""
    env.unwrapped._reset_seeds()
    for index, state in enumerate(states):
        env.set_attr("np_random", _random_generator(state), indices=[index])


def _monitors(env: VecEnv) -> list[Monitor] | None:
    """The Monitor wrapper of each training environment, where this process holds them (a ``DummyVecEnv``);
    ``None`` otherwise (a ``SubprocVecEnv``'s monitors write in other processes, and are not carried over)."""
    base = env.unwrapped
    if not isinstance(base, DummyVecEnv):
        return None
    found = []
    for wrapped in base.envs:
        while not isinstance(wrapped, Monitor) and hasattr(wrapped, "env"):
            wrapped = wrapped.env
        if not isinstance(wrapped, Monitor):
            return None
        found.append(wrapped)
    return found


def _monitor_state(monitor: Monitor) -> dict[str, Any]:
    state: dict[str, Any] = {name: getattr(monitor, name) for name in MONITOR_STATE}
    state["elapsed_s"] = time.time() - monitor.t_start
    writer = monitor.results_writer
    if writer is not None:
        writer.file_handler.flush()
        with open(writer.file_handler.name) as file:
            state["csv"] = file.read()
    return state


def _set_monitor_state(monitor: Monitor, state: dict[str, Any]) -> None:
    for name in MONITOR_STATE:
        setattr(monitor, name, list(state[name]) if isinstance(state[name], list) else state[name])
    monitor.t_start = time.time() - state["elapsed_s"]  # the CSV's "t" goes on from where it stopped
    writer = monitor.results_writer
    if writer is not None and "csv" in state:
        _rewrite(writer.file_handler, state["csv"])


def _rewrite(file: Any, text: str) -> None:
    """Replace the contents of an open text file (opened for writing) with ``text``."""
    file.seek(0)
    file.truncate()
    file.write(text)
    file.flush()


def _built_policy_kwargs(model: Any, attributes: dict[str, Any]) -> dict[str, Any]:
    """The policy arguments of a model with ``attributes`` (its ``policy_kwargs`` over the algorithm's
    ``policy_defaults``, where it has them, over the policy class's defaults)."""
    parameters = inspect.signature(model.policy_class.__init__).parameters.values()
    defaults = {p.name: p.default for p in parameters if p.default is not inspect.Parameter.empty}
    return {**defaults, **(attributes.get("policy_defaults") or {}), **(attributes.get("policy_kwargs") or {})}


def constructed_differently(model: Any, saved: dict[str, Any]) -> list[str]:
    """The constructor values (:data:`CONSTRUCTION`, the policy's arguments) in which ``model`` differs from the
    saved model data ``saved``; a number schedule (a callable) is not compared."""
    differences = [
        f"{name} {saved[name]!r} there, {getattr(model, name)!r} here"
        for name in CONSTRUCTION
        if name in saved
        and hasattr(model, name)
        and not callable(saved[name])
        and not callable(getattr(model, name))
        and saved[name] != getattr(model, name)
    ]
    if "policy_kwargs" in saved:
        there = _built_policy_kwargs(model, saved)
        here = _built_policy_kwargs(model, vars(model))
        differences += [
            f"policy_kwargs[{key!r}] {there.get(key)!r} there, {here.get(key)!r} here"
            for key in sorted(there.keys() | here.keys())
            if key != "device" and there.get(key) != here.get(key)
        ]
    return differences


class ResumableTraining(BaseCallback):
    """
    Checkpoint a ``learn()`` call and continue it after an interruption (see the module docstring).

    :param save_path: the folder of this run's checkpoints (one folder per run)
    :param checkpoint_freq: environment steps between checkpoints (taken at the next end of an episode); 0: only on
        a signal
    :param keep: intact checkpoints kept (older ones are deleted)
    :param exit_on_signal: after the checkpoint of a signal, exit the process with :data:`RESUMABLE_EXIT` (otherwise
        stop ``learn()``); after a training that ran to its end, the first signal waits for the process to finish
    :param verbose: 1 logs each checkpoint and the resumption
    """

    def __init__(
        self,
        save_path: str | Path,
        checkpoint_freq: int = 50_000,
        keep: int = 2,
        exit_on_signal: bool = True,
        verbose: int = 1,
    ) -> None:
        super().__init__(verbose)
        if checkpoint_freq < 0:
            raise ValueError(f"checkpoint_freq={checkpoint_freq}: use a number of steps, or 0 for checkpoints on signals only")
        self.store = CheckpointStore(save_path, keep)
        self.checkpoint_freq = checkpoint_freq
        self.exit_on_signal = exit_on_signal
        self.resumed_from: int | None = None
        self._signal: int | None = None
        self._stop = False
        self._previous_handlers: dict[int, Any] = {}
        self._last_checkpoint = 0
        self._env_states_before_step: list[dict[str, Any]] = []

    # ------------------------------------------------------------------------------------------------- the hooks
    def _on_training_start(self) -> None:
        self._others = [c for c in _callbacks(self.locals.get("callback")) if c is not self]
        checkpoint = self.store.latest()
        if checkpoint is not None:
            self._restore(checkpoint)
        for number in SIGNALS:
            self._previous_handlers[number] = signal.signal(number, self._on_signal)

    def _on_signal(self, number: int, frame: Any) -> None:
        self._signal = number

    def _on_rollout_start(self) -> None:
        """Between two steps, after the previous step's transition is stored and its gradient steps are done: the
        point from which a resumed run continues exactly."""
        if self._signal is not None:
            self._save(_env_random_states(self.training_env))
            if self.verbose:
                print(f"Stopped by signal {self._signal} at step {self.num_timesteps}; checkpoint written", flush=True)
            if self.exit_on_signal:
                sys.exit(RESUMABLE_EXIT)
            self._stop = True
        elif self._checkpoint_due() and bool(np.all(self.model._last_episode_starts)):
            # the environments were reset within the last step: their random states before it redraw the same
            # episodes (an environment's step draws no random numbers, its reset does)
            self._save(self._env_states_before_step)
        if self._checkpoint_due(steps_ahead=self.training_env.num_envs):  # only then can the next step's states be needed
            self._env_states_before_step = _env_random_states(self.training_env)

    def _checkpoint_due(self, steps_ahead: int = 0) -> bool:
        """Whether a periodic checkpoint is due now (or after ``steps_ahead`` more environment steps)."""
        since = self.model.num_timesteps + steps_ahead - self._last_checkpoint
        return bool(self.checkpoint_freq) and since >= self.checkpoint_freq

    def _on_step(self) -> bool:
        return not self._stop

    def _on_training_end(self) -> None:
        for number, handler in self._previous_handlers.items():
            signal.signal(number, _finish_first(handler) if self.exit_on_signal else handler)
        self._previous_handlers.clear()

    # ------------------------------------------------------------------------------------------ save and restore
    def _buffer_rows(self) -> int:
        return self.model.num_timesteps // self.training_env.num_envs

    def _save(self, env_states: list[dict[str, Any]]) -> None:
        model = self.model
        state = {
            "random": {
                "torch": th.get_rng_state(),
                "numpy": np.random.get_state(),
                "python": random.getstate(),
                "action_space": model.action_space.np_random.bit_generator.state,
                "envs": env_states,
            },
            "callbacks": [self._callback_state(c) for c in self._others],
            "vec_normalize": model.get_vec_normalize_env(),
            "monitors": [_monitor_state(m) for m in _monitors(self.training_env) or []],
            "progress_csv": [(f.keys, _read(f.file)) for f in self._csv_formats()],
        }
        best_models = [self._best_model(c) for c in self._others]

        def write(folder: Path) -> None:
            model.save(folder / "model.zip")
            with open(folder / "state.pkl", "wb") as file:
                pickle.dump(state, file)
            for index, best in enumerate(best_models):
                if best is not None and best.exists():
                    shutil.copyfile(best, folder / f"{index}_{BEST_MODEL}")

        buffer = getattr(model, "replay_buffer", None)
        self.store.save(model.num_timesteps, write, buffer, self._buffer_rows() if buffer is not None else 0)
        self._last_checkpoint = model.num_timesteps
        if self.verbose:
            print(f"Checkpoint at step {model.num_timesteps} written to {self.store.root}", flush=True)

    def _csv_formats(self) -> list[CSVOutputFormat]:
        return [f for f in self.model.logger.output_formats if isinstance(f, CSVOutputFormat)]

    @staticmethod
    def _best_model(callback: BaseCallback) -> Path | None:
        """Where an EvalCallback saves its best model, or ``None``."""
        if isinstance(callback, EvalCallback) and callback.best_model_save_path is not None:
            return Path(callback.best_model_save_path) / BEST_MODEL
        return None

    @staticmethod
    def _callback_state(callback: BaseCallback) -> dict[str, Any]:
        state: dict[str, Any] = {"n_calls": callback.n_calls, "num_timesteps": callback.num_timesteps}
        if isinstance(callback, EvalCallback):
            state.update({name: getattr(callback, name) for name in EVAL_STATE})
            state["eval_env_random"] = _env_random_states(callback.eval_env)
        if hasattr(callback, "state_dict"):
            state["own"] = callback.state_dict()
        return state

    def _restore_callback(self, index: int, callback: BaseCallback, saved: dict[str, Any], checkpoint: Checkpoint) -> None:
        callback.n_calls, callback.num_timesteps = saved["n_calls"], saved["num_timesteps"]
        if isinstance(callback, EvalCallback):
            for name in EVAL_STATE:
                setattr(callback, name, saved[name])
            _set_env_random_states(callback.eval_env, saved["eval_env_random"])
            if callback.log_path is not None and callback.evaluations_timesteps:
                # evaluations.npz as at the checkpoint (EvalCallback rewrites it whole at each evaluation)
                arrays: dict[str, Any] = {
                    "timesteps": callback.evaluations_timesteps,
                    "results": callback.evaluations_results,
                    "ep_lengths": callback.evaluations_length,
                }
                if callback.evaluations_successes:
                    arrays["successes"] = callback.evaluations_successes
                np.savez(callback.log_path, **arrays)
        best, saved_best = self._best_model(callback), checkpoint.path / f"{index}_{BEST_MODEL}"
        if best is not None and saved_best.exists():
            best.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(saved_best, best)
        if "own" in saved:
            callback.load_state_dict(saved["own"])  # type: ignore[attr-defined]

    def _restore(self, checkpoint: Checkpoint) -> None:
        """Load ``checkpoint`` into the model, its buffer, the callbacks, the environments and the files."""
        model = self.model
        data, _, variables = load_from_zip_file(checkpoint.path / "model.zip", device=model.device)
        differences = constructed_differently(model, data or {})
        if differences:
            raise ValueError(
                f"the checkpoint in {checkpoint.path} is of a model built with other arguments than this one "
                f"({'; '.join(differences)}): resume with the arguments of the interrupted run. (A run started before "
                "TD2GN's, AQL's or SACLite's defaults changed trained the thesis' configuration: TD2GNThesis / "
                "AQLThesis / SACLiteThesis, or --algo td2gn_thesis / aql_thesis / saclite_thesis.)"
            )
        model.set_parameters(str(checkpoint.path / "model.zip"), exact_match=True, device=model.device)
        for name in MODEL_STATE:
            if data is not None and name in data:
                setattr(model, name, data[name])
        for name, value in (variables or {}).items():  # asymmetry_tensor, SAC's log_ent_coef: not in set_parameters
            recursive_setattr(model, f"{name}.data", value.data)
        with open(checkpoint.path / "state.pkl", "rb") as file:
            state = pickle.load(file)
        buffer = getattr(model, "replay_buffer", None)
        if buffer is not None:
            checkpoint.restore_buffer(buffer)
        saved_normalize, normalize = state["vec_normalize"], model.get_vec_normalize_env()
        if saved_normalize is not None and normalize is not None:
            normalize.obs_rms, normalize.ret_rms, normalize.returns = (
                saved_normalize.obs_rms,
                saved_normalize.ret_rms,
                saved_normalize.returns,
            )
        if len(state["callbacks"]) != len(self._others):
            raise ValueError(
                f"the checkpoint in {checkpoint.path} holds {len(state['callbacks'])} other callbacks, this run has "
                f"{len(self._others)}: resume with the callbacks of the interrupted run"
            )
        for index, (callback, saved) in enumerate(zip(self._others, state["callbacks"], strict=True)):
            self._restore_callback(index, callback, saved, checkpoint)
        monitors = _monitors(self.training_env) or []
        if len(monitors) == len(state["monitors"]):
            for monitor, saved_monitor in zip(monitors, state["monitors"], strict=True):
                _set_monitor_state(monitor, saved_monitor)
        for csv_format, (keys, text) in zip(self._csv_formats(), state["progress_csv"], strict=False):
            csv_format.keys = list(keys)
            _rewrite(csv_format.file, text)
        random_state = state["random"]
        _set_env_random_states(self.training_env, random_state["envs"])
        # a new episode from the saved random states: the same one as uninterrupted after an episode's end
        model._last_obs = self.training_env.reset()  # type: ignore[assignment]
        model._last_episode_starts = np.ones((self.training_env.num_envs,), dtype=bool)
        if normalize is not None:
            model._last_original_obs = normalize.get_original_obs()
        model.action_space.np_random.bit_generator.state = random_state["action_space"]
        th.set_rng_state(random_state["torch"])
        np.random.set_state(random_state["numpy"])
        random.setstate(random_state["python"])
        self.n_calls = self.num_timesteps = model.num_timesteps
        model._num_timesteps_at_start = model.num_timesteps  # SB3's fps counts this attempt's steps, as on learn()
        self._last_checkpoint = model.num_timesteps
        self.resumed_from = model.num_timesteps
        if self.verbose:
            print(f"Resumed from step {model.num_timesteps} (checkpoint {checkpoint.path})", flush=True)


def _finish_first(previous: Any) -> Any:
    """The handler of a process whose training has ended: the first signal is let pass (the process goes on to its
    end, saving the finished model), and puts ``previous`` back for the next one."""
    previous = signal.SIG_DFL if previous is None else previous  # None: a handler not installed from Python

    def handler(number: int, frame: Any) -> None:
        signal.signal(number, previous)
        # os.write: a print() here could re-enter a print in progress on the same buffered stdout
        os.write(
            1, f"Signal {number} after the training's end: the process finishes first (a second one acts at once)\n".encode()
        )

    return handler


def _read(file: Any) -> str:
    """The whole contents of an open text file (opened for reading and writing), leaving its position at the end."""
    file.flush()
    file.seek(0)
    text = file.read()
    file.seek(0, 2)
    return text
