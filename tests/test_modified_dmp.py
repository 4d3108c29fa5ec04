"""Modified DMP (Kulvicius et al. 2012) and joining: oracles, reference integrators, bad input.

The handwriting-like demonstration is generated here: a 2-D stroke ``P(u)`` (sum of sinusoids)
traversed with a minimum-jerk time law over 3 s at 1 kHz, cut at t = 1 s and 2 s, so the pen
moves at 30 % and 46 % of its peak speed at the two via points and rests only at both ends.
"""

import itertools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from motorbase import DMP, Trajectory
from motorbase.errors import NotFittedError, ParameterError, SerializationError, TrajectoryError
from motorbase.primitives._joining import JoinedModifiedDMP, fit_segments
from motorbase.primitives.modified_dmp import ModifiedDMP

DT = 1e-3
CUTS = (1.0, 2.0)
DURATION = 3.0


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def stroke(u):
    """Planar pen path P(u), u in [0, 1] (a cursive-like word)."""
    u = np.asarray(u, dtype=float)
    x = 1.2 * u + 0.12 * np.sin(6 * np.pi * u)
    y = 0.35 * np.sin(3 * np.pi * u) + 0.1 * u * np.sin(5 * np.pi * u)
    return np.stack([x, y], axis=-1)


def handwriting_demo():
    t = DT * np.arange(int(round(DURATION / DT)) + 1)
    return Trajectory(t, stroke(min_jerk(t / DURATION)), meta={"name": "handwriting"})


def rest_to_rest_stroke(k):
    """Segment k of the same path, written on its own from rest to rest in the same time."""
    bounds = min_jerk(np.array([0.0, *CUTS, DURATION]) / DURATION)
    t = DT * np.arange(int(round(1.0 / DT)) + 1)
    u = bounds[k] + (bounds[k + 1] - bounds[k]) * min_jerk(t / t[-1])
    return Trajectory(t, stroke(u))


def speed(traj):
    return np.linalg.norm(traj.yd, axis=1)


@pytest.fixture(scope="module")
def demo():
    return handwriting_demo()


@pytest.fixture(scope="module")
def joined(demo):
    return JoinedModifiedDMP.from_demonstration(demo, CUTS)


def zero_forcing(shape_kw=None, y0=(0.2, -0.4), goal=(1.2, 0.6), tau=0.8):
    """A fitted ModifiedDMP whose weights are then set to zero (f = 0), start at rest."""
    t = DT * np.arange(int(round(tau / DT)) + 1)
    s = min_jerk(t / tau)[:, None]
    demo = Trajectory(t, np.asarray(y0) + (np.asarray(goal) - np.asarray(y0)) * s)
    dmp = ModifiedDMP(**(shape_kw or {})).fit(demo)
    dmp.weights_ = np.zeros_like(dmp.weights_)
    dmp.yd0_ = np.zeros(2)
    return dmp


SHAPES = [{}, {"target_shape": "linear"}, {"target_shape": "sigmoid"}]


# ------------------------------------------------------------------ zero forcing (spec 6.1 e1-2)
@pytest.mark.parametrize("shape_kw", SHAPES)
def test_zero_forcing_starts_without_acceleration_unlike_standard_dmp(shape_kw):
    dmp = zero_forcing(shape_kw)
    out = dmp.rollout(duration=2.0)
    assert np.all(np.abs(out.ydd[0]) < 1e-9)
    # the sampled acceleration is the model's: it matches second differences of positions
    fd = (out.y[2:] - 2 * out.y[1:-1] + out.y[:-2]) / DT**2
    assert np.abs(fd - out.ydd[1:-1]).max() < 1e-2 * np.abs(out.ydd).max()  # O(dt) at kinks
    # standard (Ijspeert goal-start) DMP, same spring-damper constants, zero weights, same ends
    std = DMP(n_basis=20, alpha_z=20.0, beta_z=5.0, scaling="goal-start").fit(Trajectory(out.t[:801], out.y[:801]))
    std.weights_ = np.zeros_like(std.weights_)
    y0, g, tau = dmp.y0_, dmp.goal_, dmp.tau_
    first = std.rollout(y0=y0, yd0=np.zeros(2), goal=g, tau=tau).ydd[0]
    np.testing.assert_allclose(first, 20.0 * 5.0 * (g - y0) / tau**2, rtol=1e-9, atol=1e-9)


def test_zero_forcing_matches_reference_integrator():
    """Exponential target as an ODE (y, z, r), integrated by solve_ivp (DOP853, rtol 1e-12)."""
    dmp = zero_forcing()
    tau, g, y0 = dmp.tau_, dmp.goal_, dmp.y0_
    out = dmp.rollout(duration=1.5)

    def rhs(_, x):
        y, z, r = x.reshape(3, 2)
        return np.concatenate([z / tau, (20.0 * (5.0 * (r - y) - z)) / tau,
                               15.0 * (g - r) / tau])

    ref = solve_ivp(rhs, (0, out.t[-1]), np.concatenate([y0, np.zeros(2), y0]),
                    method="DOP853", rtol=1e-12, atol=1e-12, t_eval=out.t)
    np.testing.assert_allclose(out.y, ref.y[:2].T, atol=1e-9)
    assert np.all(rhs(0, ref.y[:, 0])[2:4] == 0.0)


@pytest.mark.parametrize("shape_kw, below_1pct", [(SHAPES[0], True), (SHAPES[1], True),
                                                  (SHAPES[2], False)])
def test_zero_forcing_single_bell_shaped_speed_peak(shape_kw, below_1pct):
    """f = 0: zero start speed, one speed peak, convergence to g.

    Speed at t = tau relative to the peak, measured with the default parameters: exponential
    (alpha_r = 15) 0.36 %, linear (ramp over 0.3 tau) 0.84 %, sigmoid (a = 20, b = 0.25) 2.1 %;
    only the first two are below 1 %, the spring-damper's own lag (double pole at
    -alpha_z/(2 tau)) dominates once the target is slower.
    """
    dmp = zero_forcing(shape_kw)
    out = dmp.rollout(duration=3 * dmp.tau_)
    v = speed(out)
    assert v[0] == 0.0
    peak = int(np.argmax(v))
    assert 0 < peak < out.n_steps - 1
    assert np.all(np.diff(v[:peak + 1]) > 0) and np.all(np.diff(v[peak:]) < 1e-12)
    at_tau = v[int(round(dmp.tau_ / DT))] / v[peak]
    assert (at_tau < 0.01) == below_1pct
    gap = np.linalg.norm(dmp.goal_ - dmp.y0_)
    assert np.linalg.norm(out.y[-1] - dmp.goal_) < 1e-6 * gap


# -------------------------------------------------------------------------- single primitive
def test_reproduces_demo_and_step_loop_equals_rollout(demo):
    dmp = ModifiedDMP().fit(demo)
    ref = dmp.rollout(duration=3.5)
    path = np.sum(np.linalg.norm(np.diff(demo.y, axis=0), axis=1))
    assert np.sqrt(np.mean(np.sum((ref.y[:demo.n_steps] - demo.y) ** 2, 1))) < 1e-3 * path
    runner = dmp.runner()
    ys, yds = [runner.y], [runner.yd]
    for _ in range(ref.n_steps - 1):
        y, yd = runner.step()
        ys.append(y)
        yds.append(yd)
    np.testing.assert_allclose(np.array(ys), ref.y, atol=1e-10, rtol=0)
    np.testing.assert_allclose(np.array(yds), ref.yd, atol=1e-10, rtol=0)


def test_forcing_fit_also_reproduces(demo):
    out = ModifiedDMP(fit_method="forcing-ls").fit(demo).rollout()
    assert np.sqrt(np.mean(np.sum((out.y - demo.y) ** 2, 1))) < 5e-3


def test_spatial_scaling_goal_start_exact():
    t = DT * np.arange(1001)
    demo = Trajectory(t, (min_jerk(t) + 0.2 * np.sin(2 * np.pi * t) * np.hanning(1001))[:, None])
    dmp = ModifiedDMP(scaling="goal-start").fit(demo)
    base, new = dmp.rollout(yd0=[0.0]), dmp.rollout(yd0=[0.0], goal=[-2.5])
    np.testing.assert_allclose(new.y, -2.5 * base.y, atol=1e-12)


def test_rollout_batch_equals_single_rollouts(demo):
    dmp = ModifiedDMP().fit(demo)
    rng = np.random.default_rng(3)
    goals, y0s, taus = rng.normal(size=(4, 2)), rng.normal(size=(4, 2)), [2.0, 3.0, 4.5, 6.0]
    batch = dmp.rollout_batch(goals=goals, y0s=y0s, taus=taus)
    for b in range(4):
        one = dmp.rollout(y0=y0s[b], goal=goals[b], tau=taus[b], dt=DT * taus[b] / 3.0)
        np.testing.assert_allclose(batch[b], one.y, atol=1e-12)


def test_constant_coupling_shifts_equilibrium(demo):
    dmp = ModifiedDMP().fit(demo)
    c = np.array([5.0, -2.0])
    out = dmp.rollout(duration=9.0, coupling=(None, c))
    np.testing.assert_allclose(out.y[-1], dmp.goal_ + c / 100.0, atol=1e-9)


def test_save_load_round_trip_exact(tmp_path, demo):
    dmp = ModifiedDMP(target_shape="sigmoid", scaling="amplitude", n_basis=15).fit(demo)
    same = ModifiedDMP.load(dmp.save(tmp_path / "m.json"))
    assert same.get_params() == dmp.get_params()
    assert same.rollout() == dmp.rollout()
    seq = ModifiedDMP.join(fit_segments(demo, CUTS))
    again = JoinedModifiedDMP.load(seq.save(tmp_path / "j.json"))
    assert [s.gated_ for s in again.segments] == [False, False, True]
    assert again.rollout() == seq.rollout()
    each = JoinedModifiedDMP.from_dict(json.loads(json.dumps({**seq.to_dict(), "gating": "each"})))
    assert each.gating == "each" and not np.allclose(each.rollout().y, seq.rollout().y)


def test_bad_input_raises_motorbase_errors(tmp_path, demo):
    with pytest.raises(ParameterError, match="target_shape"):
        ModifiedDMP(target_shape="cubic")
    with pytest.raises(TrajectoryError, match="more samples than basis"):
        ModifiedDMP(n_basis=30).fit(Trajectory(np.linspace(0, 1, 20), np.zeros((20, 2))))
    with pytest.raises(TrajectoryError, match="non-finite"):
        Trajectory(demo.t, np.where(demo.t[:, None] > 1, np.nan, demo.y))
    with pytest.raises(NotFittedError):
        ModifiedDMP().rollout()
    dmp = ModifiedDMP().fit(demo)
    for kwargs in ({"tau": 0.0}, {"tau": -1.0}, {"goal": [np.nan, 0.0]}, {"y0": [1.0]}):
        with pytest.raises(ParameterError):
            dmp.rollout(**kwargs)
    with pytest.raises(ParameterError, match="goal equals the start"):
        ModifiedDMP(scaling="goal-start").fit(Trajectory(demo.t, np.c_[demo.y[:, 0], 0 * demo.t]))
    with pytest.raises(ParameterError, match="cut_times"):
        fit_segments(demo, [2.0, 1.0])
    with pytest.raises(TrajectoryError, match="segment 1"):
        fit_segments(demo, [1.0, 1.01])
    seq = JoinedModifiedDMP.from_demonstration(demo, CUTS)
    with pytest.raises(ParameterError, match="via_goals"):
        seq.rollout(via_goals=np.full((3, 2), np.nan))
    with pytest.raises(ParameterError, match="durations"):
        seq.rollout(durations=[1.0, 0.0, 1.0])
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**seq.to_dict(), "version": 99}))
    with pytest.raises(SerializationError, match="newer"):
        JoinedModifiedDMP.load(bad)


# ---------------------------------------------------------------------- joining (spec 6.1 e3-4)
def test_joined_reproduction_and_junction_speeds(demo, joined):
    out = joined.rollout()
    v = speed(out)
    idx = out.meta["junction_indices"]
    assert idx == [1000, 2000]
    assert np.all(v[idx] > 0.2 * v.max())
    path = np.sum(np.linalg.norm(np.diff(demo.y, axis=0), axis=1))
    rmse = np.sqrt(np.mean(np.sum((out.y - demo.y) ** 2, axis=1)))
    assert rmse < 0.02 * path


def test_joined_velocity_and_acceleration_continuous(joined):
    """Left limit: a rollout that ends at the junction (segment k's last state); right limit:
    the full rollout's sample there (segment k+1's first state, z rescaled)."""
    full = joined.rollout()
    v_peak, a_peak = speed(full).max(), np.linalg.norm(full.ydd, axis=1).max()
    for j in full.meta["junction_indices"]:
        left = joined.rollout(duration=j * DT)
        assert left.n_steps == j + 1
        assert np.linalg.norm(left.yd[-1] - full.yd[j]) < 1e-6 * v_peak
        assert np.linalg.norm(left.ydd[-1] - full.ydd[j]) < 1e-6 * a_peak


def _joined_reference(seq, t_end, t_eval):
    """solve_ivp (DOP853, rtol 1e-12) on each segment from the carried state (tau_k = 1 s)."""
    x, r0, ys = np.concatenate([seq.y0, seq.yd0]), seq.y0, []
    bounds = [0.0, *CUTS, t_end]
    for k, seg in enumerate(seq.segments):
        g, last = seq.via_goals[k], k == len(seq.segments) - 1

        def rhs(t, s, seg=seg, g=g, r0=r0, last=last):
            u = seg.inputs(np.array([t]), 1.0, r0, g, np.ones(2), gated=last)[0][0]
            return np.concatenate([s[2:], u - 20.0 * (5.0 * s[:2] + s[2:])])

        inside = t_eval[(t_eval >= bounds[k] - 1e-12) & (t_eval < bounds[k + 1] - 1e-12)]
        sol = solve_ivp(rhs, (0.0, bounds[k + 1] - bounds[k]), x, method="DOP853", rtol=1e-12,
                        atol=1e-12, t_eval=inside - bounds[k], dense_output=True)
        ys.append(sol.y[:2].T)
        x = sol.sol(1.0)
        r0 = r0 + (g - r0) * seg.target_system.profile(np.array([1.0]), 1.0)[0][0]
    return np.vstack(ys)


def test_joined_matches_reference_integrator(joined):
    """The exact discretisation (cubic input hold) agrees with solve_ivp through the junctions
    (measured 3e-11 at dt = 1 ms, the reference's own accuracy)."""
    ref = _joined_reference(joined, 3.2, DT * np.arange(3200))
    assert np.abs(joined.rollout(duration=3.2).y[:-1] - ref).max() < 1e-9


def test_standard_dmps_chained_stop_at_junctions(demo, joined):
    """Standard DMPs represent point-to-point movements from rest to rest. Chained as usual:
    one motorbase.DMP (default constants and fit) per stroke, each learned from that stroke
    written on its own from rest to rest (same path piece, same 1 s, minimum-jerk timing), run
    from the previous DMP's end state (position and velocity) to its via-goal for its duration.
    The chain all but stops at each via-goal; the joined modified DMP does not."""
    y0, yd0, parts = demo.y[0], np.zeros(2), []
    for k, g in enumerate(joined.via_goals):
        out = DMP().fit(rest_to_rest_stroke(k)).rollout(y0=y0, yd0=yd0, goal=g)
        parts.append(out.yd[:-1])
        y0, yd0 = out.y[-1], out.yd[-1]
    v = np.linalg.norm(np.vstack(parts + [yd0[None]]), axis=1)
    assert np.all(v[[1000, 2000]] < 0.01 * v.max())
    w = speed(joined.rollout())
    assert np.all(w[[1000, 2000]] > 0.2 * w.max())


def test_standard_dmps_cut_from_the_demo_jump_in_acceleration(demo, joined):
    """Standard DMPs fitted to the demo's cut segments and handed over at each segment end (state
    carried) do not stop (30 %, 46 % of peak speed), but each new DMP starts with its own
    attractor acceleration, so the acceleration jumps (measured 17 %, 9 % of the demo's peak)."""
    a_peak = np.linalg.norm(demo.ydd, axis=1).max()
    y0, yd0, prev, jumps = demo.y[0], demo.yd[0], None, []
    for k, (a, b) in enumerate([(0, 1000), (1000, 2000), (2000, 3000)]):
        part = Trajectory(demo.t[a:b + 1], demo.y[a:b + 1], demo.yd[a:b + 1], demo.ydd[a:b + 1])
        out = DMP().fit(part).rollout(y0=y0, yd0=yd0, goal=demo.y[b])
        if prev is not None:
            jumps.append(np.linalg.norm(out.ydd[0] - prev.ydd[-1]) / a_peak)
        prev, y0, yd0 = out, out.y[-1], out.yd[-1]
    assert min(jumps) > 0.05
    full = joined.rollout()
    left = joined.rollout(duration=1.0)
    assert np.linalg.norm(left.ydd[-1] - full.ydd[1000]) < 1e-6 * a_peak


def test_new_via_goals_compose_a_new_sequence(joined):
    shift = np.array([[0.1, -0.15], [-0.2, 0.1], [0.3, 0.2]])
    new = joined.via_goals + shift
    out = joined.rollout(via_goals=new, duration=4.0)
    v, idx = speed(out), out.meta["junction_indices"]
    assert np.all(v[idx] > 0.2 * v.max())
    for k, j in enumerate(idx):
        assert np.linalg.norm(out.y[j] - new[k]) < 0.01 * np.linalg.norm(shift[k])
    assert np.linalg.norm(out.y[-1] - new[-1]) < 1e-5
    left = joined.rollout(via_goals=new, duration=idx[0] * DT)
    assert np.linalg.norm(left.ydd[-1] - out.ydd[idx[0]]) < 1e-6 * np.abs(out.ydd).max()
    reordered = ModifiedDMP.join([joined.segments[0], joined.segments[2]],
                                 via_goals=[new[0], new[0] + shift[2]]).rollout()
    w = speed(reordered)
    assert w[1000] > 0.2 * w.max()


def test_joined_step_loop_batch_and_changed_durations(joined):
    ref = joined.rollout(durations=[1.3, 0.7, 1.1], duration=3.5)
    runner = joined.runner(durations=[1.3, 0.7, 1.1])
    ys, yds = [runner.y], [runner.yd]
    for _ in range(ref.n_steps - 1):
        y, yd = runner.step()
        ys.append(y)
        yds.append(yd)
    np.testing.assert_allclose(np.array(ys), ref.y, atol=1e-10, rtol=0)
    np.testing.assert_allclose(np.array(yds), ref.yd, atol=1e-10, rtol=0)
    assert runner.segment == 2 and ref.meta["junction_indices"] == [1300, 2000]
    left = joined.rollout(durations=[1.3, 0.7, 1.1], duration=1.3)
    assert np.linalg.norm(left.yd[-1] - ref.yd[1300]) < 1e-12
    rng = np.random.default_rng(5)
    goals, y0s = joined.via_goals + rng.normal(0, 0.1, (4, 3, 2)), rng.normal(0, 0.1, (4, 2))
    batch = joined.rollout_batch(via_goals=goals, y0s=y0s)
    for b in range(4):
        np.testing.assert_allclose(batch[b], joined.rollout(y0=y0s[b], via_goals=goals[b]).y,
                                   atol=1e-12)


# ---------------------------------------------------------------------------------- properties
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), shape=st.sampled_from(["exponential", "linear", "sigmoid"]))
def test_converges_to_random_goals_with_random_weights(seed, shape):
    rng = np.random.default_rng(seed)
    dmp = zero_forcing({"target_shape": shape})
    dmp.weights_ = rng.uniform(-200, 200, dmp.weights_.shape)
    goal, y0 = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
    out = dmp.rollout(y0=y0, goal=goal, duration=3 * dmp.tau_)
    assert np.linalg.norm(out.y[-1] - goal) < 1e-6 * (1 + np.abs(dmp.weights_).max())
    assert np.linalg.norm(out.yd[-1]) < 1e-5 * (1 + np.abs(dmp.weights_).max())


@settings(max_examples=25, deadline=None)
@given(k=st.floats(0.25, 4.0))
def test_temporal_scaling(k):
    """tau' = k tau gives y'(t) = y(t/k) (sampled at dt' = k dt), single and joined."""
    demo = handwriting_demo()
    dmp = ModifiedDMP().fit(Trajectory(demo.t[:1001], demo.y[:1001]))
    np.testing.assert_allclose(dmp.rollout(tau=k, dt=k * DT).y, dmp.rollout().y, atol=1e-9)
    seq = _joined_cache()
    scaled = seq.rollout(durations=k * seq.durations, dt=k * DT)
    np.testing.assert_allclose(scaled.y, seq.rollout().y, atol=1e-9)
    np.testing.assert_allclose(k * scaled.yd, seq.rollout().yd, atol=1e-8)


_CACHE = {}


def _joined_cache():
    if "seq" not in _CACHE:
        _CACHE["seq"] = JoinedModifiedDMP.from_demonstration(handwriting_demo(), CUTS)
    return _CACHE["seq"]


# -------------------------------------------------- past tau: the phase kink (issue 11 item 7)
def _reference_with_kinks(dmp, t_end):
    """solve_ivp (DOP853, rtol 1e-12) of the modified DMP, restarted at each kink of its input."""
    tau, y0, g = dmp.tau_, dmp.y0_, dmp.goal_
    scale = dmp.forcing_scale(y0, g)

    def rhs(t, x):
        u = dmp.inputs(np.array([t]), tau, y0, g, scale)[0][0]
        return np.r_[x[2:] / tau, (u - dmp.alpha_z * (dmp.beta * x[:2] + x[2:])) / tau]

    cuts = sorted({0.0, t_end, *dmp.kinks(tau)})
    x, pieces = np.r_[y0, tau * dmp.yd0_], []
    for a, b in itertools.pairwise(cuts):
        sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=1e-12, atol=1e-13,
                        dense_output=True)
        pieces.append((a, b, sol.sol))
        x = sol.y[:, -1]
    return lambda ts: np.array([next(s(t)[:2] for a, b, s in pieces if a <= t <= b) for t in ts])


@pytest.mark.parametrize("target_shape, stretch", [("exponential", 1.0137), ("linear", 1.0)])
def test_rollout_past_tau_keeps_fourth_order(target_shape, stretch):
    """0.1.0: O(h^2) after tau (5.9e-6 m -> 9.4e-8 m for h = 20 -> 2.5 ms); now the steps
    across the kinks are split and the order stays 4 on both sides, on and off the grid."""
    from conftest import make_demo

    dmp = ModifiedDMP(alpha_z=50.0, target_shape=target_shape).fit(
        make_demo(2, seed=3, duration=2.0, n_steps=2001))
    ref = _reference_with_kinks(dmp, 2.5)
    errors = []
    for h in (0.02, 0.01, 0.005):
        out = dmp.rollout(dt=h * stretch, duration=2.5)
        after = out.t > dmp.tau_
        err = np.abs(out.y - ref(out.t))
        errors.append((err[~after].max(), err[after].max()))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.6), (errors, orders)
    assert errors[-1][1] < 1e-9
    # the step loop splits the same steps: runner == rollout past tau, off the grid too
    out = dmp.rollout(dt=0.0101, duration=2.5)
    runner = dmp.runner(dt=0.0101)
    ys = np.array([runner.y] + [runner.step()[0] for _ in range(out.n_steps - 1)])
    np.testing.assert_allclose(ys, out.y, atol=1e-12, rtol=0)
