"""ILC: convergence to zero with Q = I, the predicted fixed point, the lifted check, bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from motorbase import DMP, Trajectory
from motorbase.coupling.errors_sources import OrientationError
from motorbase.coupling.ilc import (ILC, ILCConvergenceWarning, Repetition, lifted_matrix)
from motorbase.coupling.plants import KinematicPlant
from motorbase.coupling.terms import PhaseCoupling, coupling_response
from motorbase.core.quaternion import quat_from_rotvec, quat_multiply
from motorbase.errors import ParameterError
from motorbase.primitives.quaternion_dmp import QuaternionDMP


class TrackingPlant:
    """Linear plant: a DMP (ideal robot) must follow ``target`` = its path + a smooth bump.

    Error ``e = target - y`` on the grid; the coupling enters through a PhaseCoupling.
    ``fail_at``: the sensor returns NaN from that sample on (in repetition ``fail_rep``).
    """

    time_invariant = True

    def __init__(self, mode: str = "velocity+acceleration", n: int = 301, fail_at=None,
                 fail_rep=None) -> None:
        t = np.linspace(0.0, 1.0, n)
        s = 10 * t**3 - 15 * t**4 + 6 * t**5
        self.dmp = DMP.preset("jsi", n_basis=20).fit(Trajectory(t, np.c_[s, 0.5 * s]))
        self.phase_grid = self.dmp.phase_system.value(t, 1.0)
        self.n_channels, self.sample_time, self.mode = 2, float(t[1]), mode
        self.base = self.dmp.rollout().y
        self.target = self.base + np.outer(np.sin(np.pi * t) ** 2, [0.02, -0.01])
        self.disc = self.dmp.discretization(1.0, float(t[1]))
        self.fail_at, self.fail_rep, self.runs = fail_at, fail_rep, 0

    def _errors(self, couplings: np.ndarray) -> np.ndarray:
        term = PhaseCoupling.for_dmp(self.dmp, np.zeros((self.phase_grid.size, 1)),
                                     phase_grid=self.phase_grid, mode=self.mode)
        b = couplings.shape[0]
        vals = np.moveaxis(couplings, 0, 1).reshape(self.phase_grid.size, -1)
        c_v, c_a = term.with_values(vals).evaluate(self.phase_grid)
        shape = (self.phase_grid.size, b, 2)
        dy, _ = coupling_response(self.disc, c_v.reshape(shape),
                                  None if c_a is None else c_a.reshape(shape), 1.0)
        return (self.target - self.base)[None] - np.moveaxis(dy, 0, 1)

    def run(self, coupling):
        self.runs += 1
        e = self._errors(np.asarray(coupling)[None])[0]
        if self.fail_at is not None and self.runs == self.fail_rep:
            e[self.fail_at:] = np.nan
            return Repetition(e, False, self.fail_at, "sensor returned NaN")
        return Repetition(e)

    def run_batch(self, couplings):
        return self._errors(np.asarray(couplings))


def test_q_identity_error_goes_to_zero():
    plant = TrackingPlant()
    ilc = ILC.for_plant(plant, gain=plant.dmp.beta)
    with pytest.warns(ILCConvergenceWarning, match="in the limit"):     # ||T||_2 = 1.3
        history = ilc.learn(plant, 50)
    assert history.report.converges and not history.report.monotone
    assert history.rms[-1] <= 1e-6 * history.rms[0]
    assert np.all(np.diff(history.rms) <= 0)


def test_forgetting_residual_equals_prediction():
    plant = TrackingPlant()
    ilc = ILC.for_plant(plant, gain=plant.dmp.beta, forgetting=0.9)
    report = ilc.check(plant, method="full")   # the spline slope in c_a: P slightly non-causal
    assert report.converges and not report.triangular
    _, e_inf = ilc.fixed_point()
    history = ilc.learn(plant, 200, check=False)
    final = history.errors[-1]
    assert np.abs(final - e_inf).max() <= 1e-6 * np.abs(e_inf).max()
    assert np.abs(e_inf).max() > 1e-4                    # a real residual, not zero


def test_butterworth_residual_equals_prediction():
    plant = TrackingPlant()
    ilc = ILC.for_plant(plant, gain=0.8 * plant.dmp.beta, cutoff_hz=8.0)
    report = ilc.check(plant, exact_radius=True, method="full")
    assert report.converges and not report.radius_is_bound
    _, e_inf = ilc.fixed_point()
    history = ilc.learn(plant, 150, check=False)
    assert np.abs(history.errors[-1] - e_inf).max() <= 1e-6 * np.abs(history.errors[0]).max()


def test_triangular_radius_is_first_markov_parameter():
    plant = TrackingPlant(mode="velocity")
    ilc = ILC.for_plant(plant, gain=3.0, forgetting=0.95)
    lifted = lifted_matrix(plant, method="full")
    report = ilc.check(lifted)
    p1 = np.array([lifted.P[i + 1, i] for i in range(plant.phase_grid.size - 1)])
    assert report.triangular
    assert np.isclose(report.spectral_radius, np.abs(0.95 * (1 - 3.0 * p1)).max(), rtol=1e-9)
    low, high = report.gain_interval
    assert low < 0 < 3.0 < high


def test_full_and_toeplitz_lifting_agree_for_an_lti_plant():
    plant = TrackingPlant(mode="velocity")
    full = lifted_matrix(plant, method="full")
    toeplitz = lifted_matrix(plant, method="toeplitz", at=0)
    assert np.abs(full.P - toeplitz.P).max() <= 1e-6 * np.abs(full.P).max()
    assert np.allclose(full.dc_gain(0), np.diag([1, 1]) / plant.dmp.beta, rtol=0.05)


def test_unstable_gain_detected_before_any_repetition():
    plant = TrackingPlant(mode="velocity")
    lifted = lifted_matrix(plant)
    plant.runs = 0
    ilc = ILC.for_plant(plant, gain=2.5e4, on_divergence="raise")
    with pytest.raises(ParameterError, match="cannot converge"):
        ilc.learn(plant, 10, lifted=lifted)
    assert plant.runs == 0 and ilc.report_.spectral_radius > 1
    warn = ILC.for_plant(plant, gain=2.5e4)
    with pytest.warns(ILCConvergenceWarning):
        warn.learn(plant, 2, lifted=lifted)


def test_nan_sensor_stops_repetition_and_keeps_coupling():
    plant = TrackingPlant(fail_at=120, fail_rep=3)
    ilc = ILC.for_plant(plant, gain=plant.dmp.beta)
    history = ilc.learn(plant, 5, check=False)
    assert list(history.completed) == [True, True, False, True, True]
    assert "NaN" in history.reasons[2] and np.isnan(history.rms[2])
    # the stopped repetition did not update: repetitions 2 and 4 used the same coupling
    clean = ILC.for_plant(TrackingPlant(), gain=plant.dmp.beta)
    ref = clean.learn(TrackingPlant(), 4, check=False)
    assert np.isclose(history.rms[3], ref.rms[2]) and np.isclose(history.rms[4], ref.rms[3])
    with pytest.raises(ParameterError, match="NaN"):
        ilc.update(np.full((plant.phase_grid.size, 2), np.nan))


def test_phase_grids():
    plant = TrackingPlant()
    ilc = ILC.for_plant(plant, gain=1.0)
    with pytest.raises(ParameterError, match="mismatched phase grids"):
        ilc.update(np.zeros((200, 2)))
    # a 1.5x slower execution: more samples, phases covering the grid -> interpolated
    slow_phase = plant.dmp.phase_system.value(np.linspace(0, 1.5, 451), 1.5)
    e = np.c_[1 - slow_phase, slow_phase]
    on_grid = ilc.on_grid(e, slow_phase)
    assert np.allclose(on_grid, np.c_[1 - plant.phase_grid, plant.phase_grid])
    with pytest.raises(ParameterError, match="cover"):
        ilc.on_grid(e[:200], slow_phase[:200])
    lifted = lifted_matrix(TrackingPlant(n=101))
    with pytest.raises(ParameterError, match="mismatched"):
        ilc.check(lifted)


@pytest.mark.parametrize("kwargs, match", [
    ({"gain": np.ones(3)}, "gain"), ({"forgetting": 1.5}, "forgetting"),
    ({"cutoff_hz": 5.0}, "sample_time"), ({"cutoff_hz": 500.0, "sample_time": 0.01}, "Nyquist"),
    ({"lead": -1}, "lead"), ({"on_divergence": "pray"}, "on_divergence"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        ILC(np.linspace(1, 0.1, 50), 2, **kwargs)


def test_orientation_error_learned_for_a_quaternion_dmp():
    t = np.linspace(0.0, 1.0, 151)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    q = quat_from_rotvec(np.outer(s, [0.0, 0.0, 1.2]))
    qdmp = QuaternionDMP.preset("jsi", n_basis=20, scaling="none").fit(Trajectory(t, q))
    twist = quat_from_rotvec(np.outer(np.sin(np.pi * t) ** 2, [0.15, 0.0, 0.0]))
    desired = quat_multiply(twist, qdmp.rollout().y)
    grid = qdmp.phase_system.value(t, 1.0)
    source = OrientationError(lambda x: desired[np.abs(grid[None] - np.asarray(x)[:, None]).argmin(1)])
    plant = KinematicPlant(qdmp, source, mode="velocity+acceleration")
    ilc = ILC.for_plant(plant, gain=qdmp.beta_z if qdmp.beta_z else qdmp.alpha_z / 4)
    # the rotating loop is not shift invariant (KinematicPlant.time_invariant is False): the
    # Toeplitz P says ||T||_2 = 1.2 where a full finite-difference P gives 7.5, and the
    # measured errors are 45 % (of the first) away from its predictions -- learn says so
    with pytest.warns(ILCConvergenceWarning, match="does not describe this plant"):
        history = ilc.learn(plant, 8, method="toeplitz", at=25)
    assert history.reduction > 0.9 and np.all(np.diff(history.rms) <= 0)
    assert np.nanmax(history.model_mismatch) > 0.1


@settings(max_examples=25, deadline=None)
@given(a=st.floats(-2, 2), b=st.floats(-2, 2), q=st.floats(0.5, 1.0),
       cut=st.sampled_from([None, 5.0, 20.0]))
def test_update_is_linear(a, b, q, cut):
    """C <- Q[C + L S e] is linear in (C, e): the lifted analysis applies exactly."""
    rng = np.random.default_rng(0)
    grid = np.linspace(1.0, 0.01, 80)
    e1, e2 = rng.normal(size=(2, 80, 2))
    ilc = ILC(grid, 2, gain=[[1.0, 0.2], [0.0, 0.5]], forgetting=q, cutoff_hz=cut,
              sample_time=0.01)
    outs = []
    for e in (e1, e2, a * e1 + b * e2):
        ilc.reset()
        outs.append(ilc.update(e).copy())
    assert np.allclose(outs[2], a * outs[0] + b * outs[1], atol=1e-10)


# ------------------------------------------ transient growth, model mismatch (issue 11 item 8)
def test_radius_below_one_with_a_large_lifted_norm_warns():
    """rho(T) = 0.33 < 1 but ||T||_2 = 15.5: 0.1.0 learned without a word while the RMS error
    grew from 0.0097 to 2.8e8 in 10 repetitions; now the check warns before the first one."""
    plant = TrackingPlant(mode="velocity")
    lifted = lifted_matrix(plant, method="full")
    ilc = ILC.for_plant(plant, gain=200.0)
    with pytest.warns(ILCConvergenceWarning, match="only guarantees convergence in the limit"):
        history = ilc.learn(plant, 10, lifted=lifted)
    report = history.report
    assert report.converges and not report.monotone
    assert report.spectral_radius < 0.5 and report.norm_bound > 10
    assert history.rms[-1] > 1e6 * history.rms[0]        # the growth the warning is about
    assert report.growth_bound(10) >= history.rms[-1] / history.rms[0]
    assert "asymptotically only" in str(report)


def test_contraction_does_not_warn_and_matches_the_model():
    plant = TrackingPlant(mode="velocity")
    lifted = lifted_matrix(plant, method="full")
    ilc = ILC.for_plant(plant, gain=6.0, cutoff_hz=3.0)   # ||T||_2 = 0.72
    with warnings.catch_warnings():
        warnings.simplefilter("error", ILCConvergenceWarning)
        history = ilc.learn(plant, 10, lifted=lifted)
    assert history.report.monotone and history.report.norm_bound < 0.8
    assert history.monotone and history.best_iteration == 9 and history.final_over_best == 1.0
    assert np.nanmax(history.model_mismatch) < 1e-9       # linear plant: the model is exact


class SwitchingPlant(TrackingPlant):
    """The coupling acts 4x stronger in the second half of the movement (a contact closes)."""

    time_invariant = False

    def _errors(self, couplings):
        c = np.array(couplings, dtype=float)
        c[:, c.shape[1] // 2:] *= 4.0
        return super()._errors(c)


def test_a_toeplitz_model_of_a_switching_plant_is_reported():
    """The check of a Toeplitz P says 'monotone'; the measured errors are compared with the
    model's predictions and the 0.1.0 silence becomes a warning naming the mismatch."""
    plant = SwitchingPlant(mode="velocity")
    assert lifted_matrix(plant).method == "full"         # time_invariant False: exact lifting
    toeplitz = lifted_matrix(plant, method="toeplitz", at=10)
    ilc = ILC.for_plant(plant, gain=6.0, forgetting=0.7)
    with pytest.warns(ILCConvergenceWarning, match="does not describe this plant"):
        history = ilc.learn(plant, 6, lifted=toeplitz)
    assert history.report.monotone and np.nanmax(history.model_mismatch) > 0.1
    exact = ILC.for_plant(plant, gain=6.0, forgetting=0.7)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ILCConvergenceWarning)
        history = exact.learn(plant, 6, lifted=lifted_matrix(plant, method="full"))
    assert np.nanmax(history.model_mismatch) < 1e-9
