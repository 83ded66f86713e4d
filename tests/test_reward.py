import pytest
import torch

from trl_nav.sim.reward import RewardWeights, p2p_reward


def _r(w, d, clear, omega=0.0, col=False, goal=False, prev=None):
    t = p2p_reward(w, torch.tensor([d]), torch.tensor([prev if prev is not None else d]), torch.tensor([clear]),
                   torch.tensor([omega]), torch.tensor([col]), torch.tensor([goal]))
    return t, float(sum(t.values()))


def test_spec_sanity_numbers():
    w = RewardWeights()
    assert _r(w, 7.0, 1.0)[1] == pytest.approx(-2.42, abs=1e-4)
    assert _r(w, 0.35, 2.0)[1] == pytest.approx(0.777, abs=1e-4)


def test_terms_are_reported_separately():
    w = RewardWeights()
    t, total = _r(w, 2.0, 1.0, omega=-0.5, col=True)
    assert float(t["turn"]) == pytest.approx(-0.415 * 0.5)
    assert float(t["col"]) == pytest.approx(-57.9)
    assert float(t["goal"]) == 0.0
    assert set(t) == {"step", "distg", "col", "turn", "clear", "goal", "smooth"}
    t, _ = _r(w, 0.2, 1.0, goal=True)
    assert float(t["goal"]) == pytest.approx(62.0)


def test_delta_mode_and_cap():
    w = RewardWeights(distg_mode="delta", clear_cap_m=1.0)
    t, _ = _r(w, 4.0, 3.0, prev=4.5)
    assert float(t["distg"]) == pytest.approx(0.38 * 0.5)
    assert float(t["clear"]) == pytest.approx(0.67)
    with pytest.raises(ValueError, match="distg_mode"):
        RewardWeights(distg_mode="progress")
