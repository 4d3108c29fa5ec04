"""Interaction learning: rule formulas, stopping at D = 0, convergence with mu = 0.04, variants."""

import numpy as np
import pytest

from motorbase.agents import AgentPlan, InteractionLearner, SpringPair
from motorbase.errors import ParameterError

H, T_END, TAU = 2e-3, 2.5, 2.0
ALPHA, BETA = 25.0, 6.25


def _path(y0, goal, bump, detour=0.0):
    t = np.arange(int(round(T_END / H)) + 1) * H
    s = np.clip(t / TAU, 0, 1)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    p = y0 + (np.asarray(goal) - y0) * mj[:, None]
    p[:, 1] += bump * np.sin(np.pi * s) ** 2 + detour * np.exp(-((s - 0.5) / 0.15) ** 2)
    return p


def _plan(p):
    """Plan whose agent alone follows ``p`` exactly: ``r = p``, ``f = p'' + alpha p'``."""
    v = np.gradient(p, H, axis=0, edge_order=2)
    return AgentPlan(p, np.gradient(v, H, axis=0, edge_order=2) + ALPHA * v, H)


ROBOT = _plan(_path(np.array([0.0, 0.0]), [1.0, 0.0], 0.1))
HUMAN = _plan(_path(np.array([0.0, 0.4]), [1.0, 0.4], 0.1, detour=-0.12))   # avoids an obstacle
PAIR = SpringPair(k=100.0, d=0.4, alpha=ALPHA, beta=BETA, dt=H)
N = ROBOT.n_steps


def _learn(n_trials=6, **kwargs):
    learner = InteractionLearner(PAIR, N, 2, **kwargs)
    learner.run_trials((ROBOT, HUMAN), n_trials)
    return learner


def test_default_rule_converges_with_mu_004_and_then_stops():
    learner = _learn(learners=(0,), dofs=(1,))                 # the robot learns Y only
    peaks = np.array([r.peak_displacement for r in learner.history])
    forces = np.array([r.peak_force for r in learner.history])
    ratio = peaks / peaks[0]
    assert np.all(np.diff(peaks) <= 1e-12)                     # max |D| non-increasing
    first = int(np.argmax(ratio < 0.1))
    assert ratio[first] < 0.1 and first <= 5                   # below 10 % within 5 trials
    changes = [r.rho_change for r in learner.history]
    assert all(c == 0.0 for c in changes[first:])              # rho frozen once D = 0
    assert not learner.history[-1].triggered.any() and learner.converged
    assert forces[-1] <= 0.5 * forces[0]                        # >= 50 % less spring force
    # only the robot's Y weight moved
    assert np.all(learner.rho_[:, 1] == 0) and np.all(learner.rho_[:, 0, 0] == 0)
    assert np.abs(learner.rho_[:, 0, 1]).max() > 0


def test_update_formula_of_the_default_rule():
    learner = InteractionLearner(PAIR, N, 2, learners=(0,), dofs=(1,))
    out = PAIR.simulate((ROBOT, HUMAN))
    rec = learner.update(out)
    disp, force = learner.signals(out)
    d_ref, f_ref = np.abs(disp[:, 0, 1]).max(), np.abs(force[:, 0, 1]).max()
    trig = np.abs(disp[:, 0, 1]) >= 0.1 * d_ref
    width = int(round(0.1 / H))
    gated = force[:, 0, 1] / f_ref * trig
    expected = 0.04 * (H / 1e-3) * np.array([gated[i:i + width].sum() for i in range(N)])
    np.testing.assert_allclose(learner.rho_[:, 0, 1], expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(rec.triggered[:, 0, 1], trig)
    # D (deformation) points to the partner and equals F / k
    np.testing.assert_allclose(disp, force / 100.0, atol=1e-12)
    # the next trial applies u^I = rho F_ref / m
    term = learner.interaction()
    assert term.coefficients(10)[1][0, 1] == pytest.approx(expected[10] * f_ref)


@pytest.mark.parametrize("kwargs", [{}, {"output": "gain"}, {"weights": "scalar", "output": "gain"},
                                    {"weights": "ico", "output": "gain"},
                                    {"displacement": "plan"}])
def test_no_learning_when_agents_are_consistent(kwargs):
    offset = AgentPlan(ROBOT.r + [0.0, 0.4], ROBOT.f, H)   # the partner's plan at distance d
    learner = InteractionLearner(PAIR, N, 2, **kwargs)
    learner.run_trials((ROBOT, offset), 2)
    assert np.all(learner.rho_ == 0)
    for rec in learner.history:
        assert rec.peak_displacement < 1e-12 and rec.rho_change == 0.0
        assert not rec.triggered.any()


def test_in_trial_ico_changes_rho_during_the_trial():
    learner = _learn(3, weights="ico", output="gain", learners=(0,), dofs=(1,))
    rec = learner.history[1]
    assert rec.learning and rec.rho_change > 0
    trace = rec.rho[:, 0, 1]
    assert trace[0] == 0 and np.ptp(trace) > 0                  # rho evolves within the trial
    np.testing.assert_allclose(rec.interaction[:, 0, 1], trace * rec.force[:, 0, 1], atol=1e-9)
    assert np.all(learner.history[0].rho == 0)                  # the control trial did not learn


def test_scalar_gain_and_time_indexed_gain_variants():
    scalar = _learn(3, weights="scalar", output="gain", learners=(0,))
    assert scalar.rho_.shape == (2, 2) and scalar.rho_[0, 1] > 0 and np.all(scalar.rho_[1] == 0)
    assert scalar.history[-1].peak_force < scalar.history[0].peak_force
    timed = _learn(3, output="gain", learners=(0,))
    assert timed.rho_.shape == (N, 2, 2) and np.all(timed.rho_ >= 0)


def test_two_learning_agents_share_the_step():
    out = PAIR.simulate((ROBOT, HUMAN))
    one = InteractionLearner(PAIR, N, 2, learners=(0,))
    both = InteractionLearner(PAIR, N, 2, learners=(0, 1))
    one.update(out)
    both.update(out)
    np.testing.assert_allclose(both.rho_[:, 0], 0.5 * one.rho_[:, 0], atol=1e-15)
    np.testing.assert_allclose(both.rho_[:, 1], -both.rho_[:, 0], atol=1e-12)   # opposite forces
    learner = _learn(6)
    ratio = learner.history[-1].peak_displacement / learner.history[0].peak_displacement
    assert ratio < 0.1


def test_bad_input():
    with pytest.raises(ParameterError, match="feedforward"):
        InteractionLearner(PAIR, N, 2, weights="scalar")
    with pytest.raises(ParameterError):
        InteractionLearner(PAIR, N, 2, tolerance=1.5)
    with pytest.raises(ParameterError):
        InteractionLearner(PAIR, N, 2, learners=(2,))
    with pytest.raises(ParameterError):
        InteractionLearner(PAIR, N, 2, dofs=(3,))
    with pytest.raises(ParameterError):
        InteractionLearner(PAIR, N, 2, mu=0.0)
    with pytest.raises(ParameterError, match="scalar k"):
        InteractionLearner(SpringPair(k=np.array([1.0, 2.0]), d=0.4, dt=H), N, 2)
    with pytest.raises(ParameterError, match="rest length"):
        InteractionLearner(SpringPair(k=1.0, dt=H), N, 2)
    learner = InteractionLearner(PAIR, N - 1, 2)
    with pytest.raises(ParameterError, match="unbatched"):
        learner.update(PAIR.simulate((ROBOT, HUMAN)))
