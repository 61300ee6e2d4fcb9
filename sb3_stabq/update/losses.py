"""The critic's losses and targets, one short function each (thesis chapter 3)."""

from __future__ import annotations

import torch as th


def asymmetric_td_loss(residual: th.Tensor, asymmetry: float | th.Tensor) -> th.Tensor:
    """
    Per-sample alpha-asymmetric squared TD error of thesis section 3.4, scaled by 2:

        l_alpha(d) = 2 * (alpha * max(d, 0)^2 + (1 - alpha) * min(d, 0)^2),   d = Q(s, a) - y

    so that ``asymmetry=0.5`` is exactly ``d^2``. Larger alpha penalizes over-estimation (d > 0) more.

    :param residual: TD residual ``d = Q(s, a) - y``, any shape
    :param asymmetry: alpha in (0, 1), a number or a 0-d tensor (``asymmetry="auto"`` changes it during training)
    :return: the loss of each element, same shape as ``residual``
    """
    weight = th.where(residual > 0, 2.0 * asymmetry, 2.0 * (1.0 - asymmetry))
    return weight * residual.square()


def ensemble_critic_loss(current_q: th.Tensor, target_q: th.Tensor, asymmetry: float | th.Tensor) -> th.Tensor:
    """
    Critic loss of an ensemble: the mean over the batch of :func:`asymmetric_td_loss`, summed over critics
    (with alpha = 0.5 this is TD3's ``sum_i mse(Q_i, y)``).

    :param current_q: ``(n_critics, batch, 1)`` online Q-values of the replayed (s, a)
    :param target_q: ``(batch, 1)`` TD target y, shared by every critic
    :param asymmetry: alpha in (0, 1)
    """
    return asymmetric_td_loss(current_q - target_q, asymmetry).mean(dim=(1, 2)).sum()


def ensemble_min_td_target(rewards: th.Tensor, dones: th.Tensor, discounts: th.Tensor | float, next_q: th.Tensor) -> th.Tensor:
    """
    TD target with the minimum over the critic ensemble (thesis 3.4, "Twin Networks"):

        y = r + (1 - done) * gamma * min_i Q_i(s', a')

    With one critic the minimum is that critic (DDPG / AQL). ``dones`` is 0 on time-limit truncations
    (SB3's ``handle_timeout_termination``), so those bootstrap.

    :param rewards: ``(batch, 1)``
    :param dones: ``(batch, 1)``, 1 where the episode terminated
    :param discounts: gamma, or ``(batch, 1)`` gamma^k for n-step returns
    :param next_q: ``(n_critics, batch, 1)`` target Q-values of (s', a')
    :return: ``(batch, 1)``
    """
    return rewards + (1.0 - dones) * discounts * next_q.amin(dim=0)


def actor_q_loss(q: th.Tensor) -> th.Tensor:
    """
    Deterministic-policy actor loss (thesis 2.1.2): ``-E[Q(s, a)]``, the mean over the critic ensemble and
    the batch of ``Q_i(s, a)`` with ``a`` drawn from the policy.

    :param q: ``(n_critics, batch, 1)`` Q-values of the policy's actions
    """
    return -q.mean()


def max_entropy_actor_loss(q: th.Tensor, log_prob: th.Tensor, ent_coef: th.Tensor | float) -> th.Tensor:
    """
    SACLite actor loss (thesis eq. 2.1.1): ``E[beta * log pi(a|s) - mean_i Q_i(s, a)]``, ``a ~ pi(.|s)``.

    :param q: ``(n_critics, batch, 1)`` Q-values of the sampled actions
    :param log_prob: ``(batch,)`` their log-density (for VQL: the training estimate)
    :param ent_coef: beta
    """
    return (ent_coef * log_prob - q.mean(dim=0).squeeze(-1)).mean()


def entropy_coef_loss(log_ent_coef: th.Tensor, log_prob: th.Tensor, target_entropy: float) -> th.Tensor:
    """
    SAC's automatic entropy tuning: ``-log(beta) * (log pi + target_entropy)``, averaged. Descending it
    raises beta while the policy's entropy ``-log pi`` is below the target, and lowers it above.
    """
    return -(log_ent_coef * (log_prob.detach() + target_entropy)).mean()
