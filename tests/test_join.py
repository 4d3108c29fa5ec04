"""Tests of the jerk-minimal joining of partial paths (motorbase.database.join, spec 2.3)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline, PPoly
from scipy.optimize import LinearConstraint, minimize

from motorbase import DMP, ModifiedDMP, Trajectory
from motorbase.database.join import JoinResult, jerk_cost, linear_join, min_jerk_join
from motorbase.errors import ParameterError


def quintic(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def demo_paths(step: int = 4) -> list[tuple[np.ndarray, np.ndarray]]:
    """Two pieces of a 2-D reach with a wiggle, sampled every ``step`` samples, gap between."""
    t = np.linspace(0.0, 1.0, 101)
    y = np.c_[quintic(t), 0.6 * np.sin(2 * np.pi * t) * np.hanning(101)]
    return [(t[:40:step], y[:40:step]), (t[60::step], y[60::step])]


def rest_to_rest(n: int) -> JoinResult:
    return min_jerk_join([], start=[0.0], goal=[1.0], dt=1.0 / (n - 1), speed=1.0)


# ----------------------------------------------------------------- analytic oracles
def test_discrete_optimum_is_the_exact_quintic_in_the_index():
    # Euler-Lagrange of sum (Delta^3 c)^2 with c0=c1=c2=0, c_{M-3..M-1}=1: Delta^6 c = 0,
    # so c_k is the degree-5 polynomial through those six conditions.
    res = rest_to_rest(201)
    m = res.control_points.shape[0]
    u = lambda k: (np.asarray(k, float) - (m - 1) / 2) / ((m - 1) / 2)
    cond = np.r_[0, 1, 2, m - 3, m - 2, m - 1]
    coef = np.linalg.solve(np.vander(u(cond), 6), [0, 0, 0, 1, 1, 1.0])
    exact = np.vander(u(np.arange(m)), 6) @ coef
    assert np.max(np.abs(res.control_points[:, 0] - exact)) < 1e-11


def test_converges_to_minimum_jerk_quintic_second_order():
    errors = []
    for n in (101, 1001):
        res = rest_to_rest(n)
        s = res.trajectory.t / res.trajectory.t[-1]
        errors.append(np.max(np.abs(res.trajectory.y[:, 0] - quintic(s))))
    assert errors[1] < 3e-7
    assert errors[0] / errors[1] > 90          # O(dt^2)
    # and the exact jerk integral tends to the quintic's 720 (unit reach in 1 s)
    assert abs(rest_to_rest(1001).jerk_cost - 720.0) / 720.0 < 1e-5


def monomial_row(t: float, deriv: int) -> np.ndarray:
    """d^deriv/dt^deriv of [t^5, t^4, ..., 1] at t."""
    return np.array([np.polyder(np.poly1d(np.eye(6)[i]), deriv)(t) for i in range(6)])


def via_point_quintics(t1: float, via: float, total: float) -> tuple[np.poly1d, np.poly1d]:
    """Flash & Hogan 1985 minimum-jerk rest-to-rest 0 -> 1 through one via point.

    Two quintics, rest at both ends, both at ``via`` at ``t1``, C4 across ``t1``.
    """
    a, b = np.zeros((12, 12)), np.zeros(12)
    for i in range(3):
        a[i, :6], a[3 + i, 6:] = monomial_row(0.0, i), monomial_row(total, i)
    b[3] = 1.0
    a[6, :6], a[7, 6:], b[6], b[7] = monomial_row(t1, 0), monomial_row(t1, 0), via, via
    for i, d in enumerate((1, 2, 3, 4)):
        a[8 + i, :6], a[8 + i, 6:] = monomial_row(t1, d), -monomial_row(t1, d)
    coef = np.linalg.solve(a, b)
    return np.poly1d(coef[:6]), np.poly1d(coef[6:])


@pytest.mark.parametrize("lam", [np.inf, 1e10])
def test_large_lambda_reproduces_minimum_jerk_via_point_solution(lam):
    via, dt = 0.8, 1e-3
    # one single-point partial path; gaps at speed 2: lead-in 0.4 s, lead-out 0.1 s
    res = min_jerk_join([(np.array([0.0]), np.array([[via]]))], start=[0.0], goal=[1.0],
                        dt=dt, lam=lam, speed=2.0)
    assert res.timeline.intervals[0][0] == pytest.approx(0.4)
    t = res.trajectory.t
    p1, p2 = via_point_quintics(0.4, via, t[-1])
    exact = np.where(t <= 0.4, p1(t), p2(t))
    assert np.max(np.abs(res.trajectory.y[:, 0] - exact)) < 5e-5


def test_fidelity_grows_with_lambda():
    rmse = [min_jerk_join(demo_paths(10), lam=lam, dt=0.01).fidelity_rmse
            for lam in (1e2, 1e4, 1e6)]
    assert rmse[0] > rmse[1] > rmse[2]
    assert rmse[1] < 1e-3                    # default weight follows node points closely


# ---------------------------------------------------------------- boundary and C2
def test_boundary_conditions_met_to_1e9():
    res = min_jerk_join(demo_paths(), start=[-0.05, 0.02], goal=[1.03, -0.01], dt=0.005)
    tr = res.trajectory
    np.testing.assert_allclose(tr.y[0], [-0.05, 0.02], atol=1e-9, rtol=0)
    np.testing.assert_allclose(tr.y[-1], [1.03, -0.01], atol=1e-9, rtol=0)
    for arr in (tr.yd, tr.ydd):
        np.testing.assert_allclose(arr[[0, -1]], 0.0, atol=1e-9)
    spline = res.spline
    np.testing.assert_allclose(spline(tr.t[[0, -1]]), tr.y[[0, -1]], atol=1e-9, rtol=0)
    np.testing.assert_allclose(spline(tr.t[[0, -1]], 1), 0.0, atol=1e-9)
    np.testing.assert_allclose(spline(tr.t[[0, -1]], 2), 0.0, atol=1e-7)


def test_output_is_c2_at_every_knot():
    res = min_jerk_join(demo_paths(), dt=0.005)
    tr = res.trajectory
    spline = res.spline
    for d in range(tr.n_dims):
        pp = PPoly.from_spline(BSpline(spline.t, spline.c[:, d], 3))
        # left limit of piece k-1 and right limit of piece k at every interior knot
        breaks = pp.x
        k = np.flatnonzero((breaks > tr.t[0] + 1e-12) & (breaks < tr.t[-1] - 1e-12))
        width = breaks[k] - breaks[k - 1]
        for deriv in (0, 1, 2):
            c = pp.c if deriv == 0 else pp.derivative(deriv).c
            order = c.shape[0]
            left = sum(c[i, k - 1] * width ** (order - 1 - i) for i in range(order))
            right = c[order - 1, k]
            assert np.max(np.abs(left - right)) < 1e-6 * np.abs(right).max(), (d, deriv)
    # the Trajectory's derivatives are the spline's
    np.testing.assert_allclose(tr.yd, res.spline(tr.t, 1), atol=1e-8 * np.abs(tr.yd).max())
    np.testing.assert_allclose(tr.ydd, res.spline(tr.t, 2), atol=1e-8 * np.abs(tr.ydd).max())


def test_sampled_acceleration_has_no_jumps():
    # finite-difference acceleration changes by at most dt * max|jerk| per step (C2)
    res = min_jerk_join(demo_paths(), dt=0.005)
    y, dt = res.trajectory.y, res.timeline.dt
    acc = np.diff(y, 2, axis=0) / dt**2
    max_jerk = np.abs(res.qp.jerk_op @ res.control_points).max() / dt**3
    assert np.abs(np.diff(acc, axis=0)).max() <= dt * max_jerk * (1 + 1e-6)
    lin = linear_join(demo_paths(), dt=dt).y
    lin_acc = np.diff(lin, 2, axis=0) / dt**2
    assert np.abs(np.diff(lin_acc, axis=0)).max() > 10 * dt * max_jerk  # the baseline: 98x


# ------------------------------------------------------------------- optimality
def test_kkt_optimality_gradient_of_lagrangian_vanishes():
    res = min_jerk_join(demo_paths(), dt=0.005)
    qp, c = res.qp, res.control_points
    grad = qp.gradient(c)                                      # (M, D)
    e = qp.constraint_op.toarray()
    nu = np.linalg.lstsq(e.T, grad, rcond=None)[0]
    scale = np.abs(2 * qp.jerk_op.T @ (qp.jerk_op @ c) / qp.h**5).max()
    assert np.abs(grad - e.T @ nu).max() < 1e-8 * scale
    np.testing.assert_allclose(qp.constraint_op @ c, qp.constraint_rhs, atol=1e-9)


def test_feasible_perturbations_never_lower_the_objective():
    res = min_jerk_join(demo_paths(), dt=0.01)
    qp, c = res.qp, res.control_points
    null = np.linalg.svd(qp.constraint_op.toarray())[2][6:].T          # (M, M-6)
    rng = np.random.default_rng(1)
    for _ in range(20):
        delta = null @ rng.normal(size=(null.shape[1], c.shape[1])) * 1e-3
        assert qp.objective(c + delta) >= res.objective * (1 - 1e-12)


def test_objective_at_least_as_low_as_trust_constr():
    t = np.arange(4) * 0.1
    paths = [(t, np.c_[0.1 + t]), (0.6 + t, np.c_[0.9 - 0.5 * t])]
    res = min_jerk_join(paths, start=[0.0], goal=[1.0], dt=0.05)
    qp = res.qp
    m = qp.jerk_op.shape[1]
    lin = linear_join(paths, start=[0.0], goal=[1.0], dt=0.05).y[:, 0]
    x0 = np.r_[lin[0], lin, lin[-1]]
    cons = LinearConstraint(qp.constraint_op.toarray(), qp.constraint_rhs[:, 0],
                            qp.constraint_rhs[:, 0])
    hess = (2 * (qp.jerk_op.T @ qp.jerk_op) / qp.h**5 + 2 * qp.lam * qp.fit_op.T @ qp.fit_op)
    generic = minimize(lambda c: qp.objective(c), x0, jac=lambda c: qp.gradient(c).ravel(),
                       hess=lambda c: hess.toarray(), constraints=[cons], method="trust-constr",
                       options={"gtol": 1e-12, "xtol": 1e-14, "maxiter": 5000})
    assert m == x0.size
    assert res.objective <= generic.fun * (1 + 1e-9)


def test_jerk_below_linear_join_after_the_same_dmp_fit():
    paths = demo_paths()
    res = min_jerk_join(paths, dt=0.005)
    lin = linear_join(paths, dt=0.005)
    n_basis = res.trajectory.n_steps // 10
    ours = res.to_dmp(n_basis=n_basis, primitive="dmp").rollout()
    base = DMP.preset("jsi", n_basis=n_basis).fit(lin).rollout()
    assert jerk_cost(ours) < jerk_cost(base)
    assert jerk_cost(res.trajectory) < jerk_cost(lin)


@pytest.mark.parametrize("primitive, kind", [("modified", ModifiedDMP), ("dmp", DMP)])
def test_to_dmp_reproduces_joined_trajectory(primitive, kind):
    res = min_jerk_join(demo_paths(), dt=0.005)
    dmp = res.to_dmp(primitive=primitive)
    assert type(dmp) is kind
    out = dmp.rollout()
    span = np.ptp(res.trajectory.y, axis=0).max()
    assert np.sqrt(np.mean((out.y - res.trajectory.y) ** 2)) < 1e-2 * span


def peak_jerk(traj: Trajectory) -> float:
    return float(np.max(np.linalg.norm(np.diff(traj.y, 3, axis=0), axis=1)) / traj.dt**3)


def test_modified_encoding_starts_smoothly_where_the_standard_dmp_jumps():
    # the standard DMP's spring pulls with alpha_z beta_z (g - y0) / tau^2 at t = 0 (48 * 12
    # |g - y0| / tau^2 with the JSI constants), which its content-sized forcing term has to
    # cancel; the modified DMP's sigmoid target starts at y0 with dr/dt(0) ~ 0
    reach = (np.array([0.0, 0.8, 1.2, 2.0]), np.array([[0, 0], [0.45, 0], [0.6, 0], [0.9, 0.2]]))
    res = min_jerk_join([reach], dt=0.01, lam=0.1)           # a discovery-like reach
    ref = peak_jerk(res.trajectory)
    smooth, standard = res.to_dmp().rollout(), res.to_dmp(primitive="dmp").rollout()
    assert res.to_dmp().target_shape == "sigmoid"
    assert peak_jerk(smooth) <= ref < peak_jerk(standard)     # measured 0.87 ref, 6.9 ref
    assert res.to_dmp().n_basis == 12 and res.to_dmp(primitive="dmp").n_basis == 8
    with pytest.raises(ParameterError, match="primitive must be one of"):
        res.to_dmp(primitive="promp")



def test_resample_is_the_exact_spline():
    res = min_jerk_join(demo_paths(), dt=0.002)
    spline = res.spline
    out = res.resample(137)
    assert out.n_steps == 137 and out.t[-1] == res.trajectory.t[-1]
    inner = out.t[1:-1]
    for k, values in enumerate((out.y, out.yd, out.ydd)):
        np.testing.assert_allclose(values[1:-1], spline.derivative(k)(inner) if k else
                                   spline(inner), rtol=0, atol=1e-9 * 10**k)
    for values, grid in ((out.y, res.trajectory.y), (out.yd, res.trajectory.yd)):
        np.testing.assert_array_equal(values[[0, -1]], grid[[0, -1]])   # ends bit-exact
    with pytest.raises(ParameterError, match="n_samples"):
        res.resample(1)


def test_to_dmp_fits_a_resampled_grid_but_rolls_out_on_the_joined_grid():
    res = min_jerk_join(demo_paths(step=2), dt=0.0005)            # 2001 samples
    dmp = res.to_dmp()
    full = res.to_dmp(samples_per_basis=None)                      # fit on all samples
    span = int(np.ceil((res.trajectory.n_steps - 1) * res.qp.h)) + 1     # T / time_scale + 1
    assert dmp.n_basis == full.n_basis == max(res.qp.fit_op.shape[0] + 2 * 3, span)
    assert dmp.dt_ == full.dt_ == pytest.approx(0.0005)
    out, ref = dmp.rollout(), full.rollout()
    assert out.n_steps == res.trajectory.n_steps
    span = np.ptp(res.trajectory.y, axis=0).max()
    assert np.max(np.abs(out.y - ref.y)) < 1e-4 * span
    assert np.max(np.abs(out.y - res.trajectory.y)) < 5e-3 * span
    # the kernel count follows the partial paths, not the sampling rate
    assert min_jerk_join(demo_paths(step=2), dt=0.005).to_dmp().n_basis == dmp.n_basis
    template = DMP(n_basis=12, alpha_z=30.0, scaling="amplitude")
    fitted = res.to_dmp(template=template)
    assert fitted.n_basis == 12 and fitted.alpha_z == 30.0 and not hasattr(template, "weights_")
    template = ModifiedDMP(n_basis=14, target_shape="linear")
    fitted = res.to_dmp(primitive="dmp", template=template)          # the template wins
    assert type(fitted) is ModifiedDMP and fitted.n_basis == 14
    assert fitted.target_shape == "linear" and not hasattr(template, "weights_")
    with pytest.raises(ParameterError, match="samples_per_basis"):
        res.to_dmp(samples_per_basis=1)


# -------------------------------------------------------------------- properties
@settings(max_examples=25, deadline=None)
@given(st.integers(1, 3), st.integers(2, 6), st.integers(0, 10_000))
def test_random_paths_meet_boundaries_and_beat_linear_join(n_paths, n_points, seed):
    rng = np.random.default_rng(seed)
    paths = []
    for _ in range(n_paths):
        t = np.cumsum(rng.uniform(0.02, 0.05, n_points))
        paths.append((t, rng.uniform(-1, 1, (n_points, 2))))
    start, goal = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
    res = min_jerk_join(paths, start=start, goal=goal, dt=0.005)
    np.testing.assert_allclose(res.trajectory.y[[0, -1]], [start, goal], atol=1e-9, rtol=0)
    np.testing.assert_allclose(res.trajectory.yd[[0, -1]], 0.0, atol=1e-9)
    assert np.all(np.isfinite(res.trajectory.y))
    assert jerk_cost(res.trajectory) < jerk_cost(linear_join(paths, start, goal, dt=0.005))


# ------------------------------------------------------------------------ timeline
def test_gap_rule_distance_over_mean_speed_at_least_three_steps():
    a = (np.array([0.0, 0.5]), np.array([[0.0], [1.0]]))        # speed 2
    b = (np.array([0.0, 1.0]), np.array([[3.0], [4.0]]))        # speed 1
    res = min_jerk_join([a, b], dt=0.01)
    assert res.timeline.gaps[1] == pytest.approx(2.0 / 1.5)
    c = (np.array([0.0, 1.0]), np.array([[1.0], [2.0]]))        # touches a: 3 dt minimum
    assert min_jerk_join([a, c], dt=0.01).timeline.gaps[1] == pytest.approx(0.03)
    assert res.timeline.gaps[0] == 0.0 and res.timeline.gaps[-1] == 0.0


def slow_gap_paths(curl: float = 0.02) -> list:
    """Two slow, oblique partial paths 2 apart (0.5 units/s), then a fast one (4 units/s).

    The shape of a benchmark query that overshot: the slow paths' mean speed makes the gap
    between them long (3.1 s under the plain spec rule) for its distance.
    """
    step = 0.02
    ta = step * np.arange(10)
    sa = ta / ta[-1]
    a = np.column_stack([0.02 * sa, 0.1 * sa + curl * np.sin(np.pi * sa)])
    tb = step * np.arange(3)
    b = np.column_stack([2.0 + 0.02 * tb / tb[-1], 0.1 - 0.02 * tb / tb[-1]])
    tc = step * np.arange(12)
    c = np.column_stack([2.1 + 0.8 * tc / tc[-1], 0.1 + 0.4 * tc / tc[-1]])
    return [(ta, a), (tb, b), (tc, c)]


def overshoot(res: JoinResult) -> tuple[float, float]:
    """Excursion beyond the points' bounding box and range ratio, both over the largest range."""
    pts = np.vstack([x for _, x in res.timeline.paths])
    y, width = res.trajectory.y, float(np.ptp(pts, axis=0).max())
    beyond = float(np.max(np.maximum(y - pts.max(axis=0), pts.min(axis=0) - y)))
    return beyond / width, float(np.ptp(y, axis=0).max()) / width


@pytest.mark.parametrize("curl", [0.0, 0.02, 0.04])
def test_long_gap_between_slow_paths_does_not_overshoot(curl):
    # the reproducer of the benchmark defect: under the plain rule (speed_band = inf) the
    # bridge swings 1.0-1.2 ranges beyond the points' bounding box, the join 2x as wide
    plain = min_jerk_join(slow_gap_paths(curl), dt=1e-3, lam=0.1, speed_band=np.inf)
    assert plain.timeline.gaps[1] > 2.9 and overshoot(plain)[0] > 0.9
    res = min_jerk_join(slow_gap_paths(curl), dt=1e-3, lam=0.1)
    beyond, ratio = overshoot(res)
    assert beyond <= 0.1 and ratio <= 1.1
    assert np.all(np.isfinite(res.trajectory.y))


def test_gap_speed_is_held_within_the_band_of_the_overall_pace():
    paths = slow_gap_paths()
    lengths = [np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1)) for _, x in paths]
    pace = sum(lengths) / sum(t[-1] - t[0] for t, _ in paths)
    speeds = [ln / (t[-1] - t[0]) for ln, (t, _) in zip(lengths, paths)]
    for band in (1.0, 1.5, 2.0, np.inf):
        res = min_jerk_join(paths, dt=1e-3, lam=0.1, speed_band=band)
        for k, (i, j) in enumerate([(0, 1), (1, 2)], start=1):
            v = np.clip(0.5 * (speeds[i] + speeds[j]), pace / band, pace * band)
            dist = np.linalg.norm(paths[j][1][0] - paths[i][1][-1])
            assert res.timeline.gaps[k] == pytest.approx(max(dist / v, 3e-3), rel=1e-12)
    assert linear_join(paths, dt=1e-3).n_steps == min_jerk_join(paths, dt=1e-3).trajectory.n_steps


def test_accepts_trajectories():
    t = np.linspace(0, 0.3, 31)
    tr = Trajectory(t, np.c_[t, t**2])
    res = min_jerk_join([tr], start=[0.0, 0.0], goal=[0.5, 0.2], dt=0.01)
    assert res.trajectory.n_dims == 2


# ------------------------------------------------------------ smoothing time scale
def _noisy_reach(amp: float, spacing: float = 0.02, duration: float = 2.0, seed: int = 0):
    """A rest-to-rest 2-D reach (clean curve, C2 with zero end velocity and acceleration),
    sampled every ``spacing`` s with node-scale noise of standard deviation ``amp``."""
    def curve(t):
        s = t / duration
        return np.c_[quintic(s), 0.3 * 64 * s**3 * (1 - s) ** 3]

    t = np.arange(0.0, duration + 1e-9, spacing)
    noisy = curve(t) + np.random.default_rng(seed).normal(0.0, amp, (t.size, 2))
    grid = np.arange(0.0, duration + 1e-9, 0.01)
    peak = float(np.max(np.linalg.norm(np.diff(curve(grid), 3, axis=0), axis=1)) / 0.01**3)
    return t, noisy, curve(t), peak


def test_time_scale_floor_smooths_node_scale_noise_without_losing_the_curve():
    # dense points with noise at the point spacing (like deep tree levels): with the median
    # spacing as the unit, lam = 0.1 follows the noise; floored at 0.1 s (= 0.05 of the
    # duration, synthesize's rule) the join is smoother than the clean curve itself and
    # closer to it than the points are (measured: 8.7x vs 0.70x its peak jerk, distance
    # to the clean curve 2.9 mm vs 1.8 mm, noise 7.4 mm RMS)
    t, noisy, clean, peak = _noisy_reach(0.005)
    rough = min_jerk_join([(t, noisy)], start=[0, 0], goal=[1, 0], dt=0.01, lam=0.1)
    smooth = min_jerk_join([(t, noisy)], start=[0, 0], goal=[1, 0], dt=0.01, lam=0.1,
                           min_time_scale=0.1)
    assert smooth.qp.h == pytest.approx(0.01 / 0.1)
    assert np.max(np.linalg.norm(np.diff(rough.trajectory.y, 3, axis=0), axis=1)) / 0.01**3 \
        > 5 * peak
    assert np.max(np.linalg.norm(np.diff(smooth.trajectory.y, 3, axis=0), axis=1)) / 0.01**3 \
        < 0.8 * peak

    def rms(res, target):
        return float(np.sqrt(np.mean(np.sum((res.qp.fit_op @ res.control_points - target) ** 2,
                                            axis=1))))
    noise = float(np.sqrt(np.mean(np.sum((noisy - clean) ** 2, axis=1))))
    assert rms(smooth, clean) < 0.3 * noise
    assert rms(smooth, clean) < rms(rough, clean)
    assert smooth.fidelity_rmse < 1.1 * noise          # follows the points to their noise
    y = smooth.trajectory
    np.testing.assert_allclose(y.y[[0, -1]], [[0, 0], [1, 0]], atol=1e-9)
    np.testing.assert_allclose(np.r_[y.yd[[0, -1]], y.ydd[[0, -1]]], 0.0, atol=1e-9)


def test_time_scale_floor_below_the_spacing_changes_nothing():
    t, noisy, _, _ = _noisy_reach(0.005)
    plain = min_jerk_join([(t, noisy)], start=[0, 0], goal=[1, 0], dt=0.01, lam=0.1)
    floored = min_jerk_join([(t, noisy)], start=[0, 0], goal=[1, 0], dt=0.01, lam=0.1,
                            min_time_scale=0.019)               # spacing 0.02 s
    np.testing.assert_array_equal(plain.trajectory.y, floored.trajectory.y)


# ------------------------------------------------------------------------- errors
@pytest.mark.parametrize("kwargs, match", [
    ({"lam": -1.0}, "lam"),
    ({"dt": 0.0}, "dt"),
    ({"dt": 1.0}, "at least 8"),
    ({"start": [0.0, 0.0, 0.0]}, "start"),
    ({"min_gap_steps": 0}, "min_gap_steps"),
    ({"speed_band": 0.5}, "speed_band"),
    ({"speed_band": float("nan")}, "speed_band"),
    ({"min_time_scale": -0.1}, "min_time_scale"),
    ({"min_time_scale": float("nan")}, "min_time_scale"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        min_jerk_join(demo_paths(), **kwargs)


def test_bad_paths():
    with pytest.raises(ParameterError, match="different dimensions"):
        min_jerk_join([(np.arange(3.0), np.zeros((3, 2))), (np.arange(3.0), np.zeros((3, 1)))])
    with pytest.raises(ParameterError, match="non-finite"):
        min_jerk_join([(np.arange(3.0), np.array([[0.0], [np.nan], [1.0]]))])
    with pytest.raises(ParameterError, match="strictly increase"):
        min_jerk_join([(np.array([0.0, 0.0, 1.0]), np.zeros((3, 1)))])
    with pytest.raises(ParameterError, match="start and goal"):
        min_jerk_join([])
    with pytest.raises(ParameterError, match="speed"):
        min_jerk_join([], start=[0.0], goal=[1.0], dt=0.01)


def test_overdetermined_hard_via_points_are_refused():
    t = np.linspace(0, 1, 101)
    with pytest.raises(ParameterError, match="hard via points"):
        min_jerk_join([(t[:40], np.c_[t[:40]]), (t[60:], np.c_[t[60:]])], lam=np.inf, dt=0.01)


def test_sparse_matrices_are_banded():
    qp = min_jerk_join(demo_paths(), dt=0.01).qp
    assert sp.issparse(qp.jerk_op) and qp.jerk_op.nnz == 4 * qp.jerk_op.shape[0]
