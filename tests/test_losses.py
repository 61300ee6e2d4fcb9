import pytest
import torch as th

from sb3_stabq.update.asymmetry import parse_asymmetry
from sb3_stabq.update.losses import (
    actor_q_loss,
    asymmetric_td_loss,
    ensemble_critic_loss,
    ensemble_min_td_target,
    entropy_coef_loss,
    max_entropy_actor_loss,
)


def test_asymmetric_loss_matches_hand_computed_values():
    residual = th.tensor([-2.0, -0.5, 0.0, 1.0, 3.0])
    # 2 * (0.7 * max(d,0)^2 + 0.3 * min(d,0)^2)
    expected = th.tensor([2 * 0.3 * 4.0, 2 * 0.3 * 0.25, 0.0, 2 * 0.7 * 1.0, 2 * 0.7 * 9.0])
    assert th.allclose(asymmetric_td_loss(residual, 0.7), expected)


def test_asymmetry_one_half_is_exactly_the_squared_error():
    residual = th.randn(1000, dtype=th.float64) * 10
    assert th.equal(asymmetric_td_loss(residual, 0.5), residual.square())


def test_larger_asymmetry_penalizes_overestimation_more():
    over, under = th.tensor([1.0]), th.tensor([-1.0])
    assert asymmetric_td_loss(over, 0.8) > asymmetric_td_loss(under, 0.8)
    assert asymmetric_td_loss(over, 0.2) < asymmetric_td_loss(under, 0.2)


def test_ensemble_critic_loss_is_td3_sum_of_mse_at_one_half():
    current_q = th.randn(2, 64, 1)
    target = th.randn(64, 1)
    td3_loss = sum(th.nn.functional.mse_loss(q, target) for q in current_q)
    assert th.allclose(ensemble_critic_loss(current_q, target, 0.5), td3_loss)


def test_ensemble_critic_loss_on_known_numbers():
    current_q = th.tensor([[[1.0], [0.0]], [[3.0], [-1.0]]])  # 2 critics, batch 2
    target = th.tensor([[2.0], [0.0]])
    # critic 0 residuals (-1, 0) -> (2*0.25*1, 0) mean 0.25; critic 1 residuals (1, -1) -> (1.5, 0.5) mean 1.0
    assert th.isclose(ensemble_critic_loss(current_q, target, 0.75), th.tensor(1.25))


def test_twin_min_target_takes_minimum_and_stops_at_termination():
    next_q = th.tensor([[[5.0], [1.0]], [[3.0], [2.0]]])
    rewards = th.tensor([[1.0], [1.0]])
    dones = th.tensor([[0.0], [1.0]])
    target = ensemble_min_td_target(rewards, dones, 0.5, next_q)
    assert th.allclose(target, th.tensor([[1.0 + 0.5 * 3.0], [1.0]]))


def test_actor_loss_averages_over_critics_and_batch():
    q = th.tensor([[[1.0], [2.0]], [[3.0], [6.0]]])
    assert actor_q_loss(q).item() == pytest.approx(-3.0)


@pytest.mark.parametrize("alpha", [0.0, 1.0, -0.1, 1.5])
def test_asymmetry_outside_open_interval_is_rejected(alpha):
    with pytest.raises(ValueError, match=r"outside \(0, 1\)"):
        parse_asymmetry(alpha)


def test_max_entropy_actor_loss_on_known_numbers():
    q = th.tensor([[[1.0], [4.0]], [[3.0], [0.0]]])  # mean over critics: (2, 2)
    log_prob = th.tensor([-1.0, 3.0])
    # mean(0.5 * log_prob - mean_i Q_i) = mean(-0.5 - 2, 1.5 - 2) = -1.5
    assert max_entropy_actor_loss(q, log_prob, 0.5).item() == pytest.approx(-1.5)


def test_entropy_coefficient_rises_when_entropy_is_below_target():
    log_ent_coef = th.zeros(1, requires_grad=True)
    log_prob = th.tensor([2.0, 2.0])  # entropy -2, below the target -1
    entropy_coef_loss(log_ent_coef, log_prob, target_entropy=-1.0).backward()
    assert log_ent_coef.grad.item() == pytest.approx(-1.0)  # gradient descent increases log beta
