"""Interaction learning for spring-coupled agents: displacement ``D`` paired with force ``F``.

Seed report D2.2.1 sec. 2.5 (Kulvicius et al. 2013, RAS 61(12)): the force felt through the
object is *predictive* of the displacement that follows (position lags acceleration), so the
displacement signal ``D`` teaches a weight ``rho`` that shapes the agent's response ``u^I`` to the
force signal ``F``; learning stops as soon as the displacement sensor is no longer triggered
(``D = 0``). Learning rate ``mu = 0.04`` [SEED]. The exact rule of the paper was not available;
this is the D2.2.1 spec sec. 6.2 reconstruction [DES], per agent ``a`` and DOF ``i``:

Signals (the first observed trial, normally the control trial T0, sets the references
``D_ref``, ``F_ref`` = their peak magnitudes per agent and DOF)::

    F_a(t)  = F^S_a(t)                                   spring force on agent a (N)
    D_a(t)  = (|y_1 - y_2| - d) e_a   ("deformation", default; e_a points to the partner)
            | response of a's DMP spring-damper to F^S_a/m alone  ("plan": drag off its plan)
    T_a(t)  = [ |D_a(t)| >= max(tolerance D_ref, resolution) ]    displacement sensor triggered
    G_a(t)  = T_a(t) F_a(t) / F_ref                      force while the sensor is triggered
    W[x](t_i) = (dt / cycle) sum_{t_j in [t_i, t_i + window)} x(t_j)

Weights and output (``weights=``, ``output=``), updates after each trial unless in-trial::

    "time" + "feedforward" (default)  u^I_a(t_i) = rho_a(t_i) F_ref / m,  rho_a += mu W[G_a]
    "time" + "gain"                   u^I_a(t) = rho_a(t) F^S_a(t) / m,   rho_a += mu W[|G_a|]
    "scalar" + "gain"                 one rho_a per DOF, rho_a += mu (dt/cycle) sum_j |G_a(t_j)|
    "ico" + "gain"                    in-trial ICO (Porr & Woergoetter 2006), scalar rho_a:
                                      d rho_a = mu |F_a|/F_ref d|D^_a|,  D^ = T |D| / D_ref

The response at ``t_i`` is credited with the force felt while the displacement sensor is
triggered during the following ``window`` (0.1 s): acting at ``t_i`` is what would have
prevented that later displacement (position lags force) -- the seed's predictive pairing; the
window also low-passes the update (a lead-lag iterative-learning update). ``rho`` changes
nowhere the sensor stays silent: learning stops once ``D = 0``. When both agents learn a DOF each
takes half of the step (the deformation is shared, so the loop gain stays). ``mu`` is per
control cycle ``cycle = 1 ms`` (the spec's 1 kHz), so ``mu window / cycle = 4`` is the gain of
the default rule; the result does not depend on the simulation step ``dt``.

Why not the spec's literal ``rho(t_i) += mu |D^(t_i)| |F^(t_i)|`` with signals normalised to 1
and ``u^I = rho F^S/m``: it changes ``rho`` by at most ``mu = 0.04`` per trial (measured in the
scenario: peak ``D`` still 97 % of T0 at T5), and any gain on the felt force needs ``rho`` ~ 30
to cut ``D`` tenfold. The default rule gives 28 % and 7.9 % after T1 and T2 in the ``coupled_agents``
scenario, then stops (docs/coupled_agents.md compares all variants).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.lti import discretize
from ..core.validation import as_float
from ..errors import ParameterError
from ..primitives._base import as_positive
from .spring_pair import AgentPlan, PairRollout, SpringPair

__all__ = ["DISPLACEMENTS", "OUTPUTS", "WEIGHTS", "InteractionLearner", "TrialRecord"]

WEIGHTS = ("time", "scalar", "ico")
OUTPUTS = ("feedforward", "gain")
DISPLACEMENTS = ("deformation", "plan")


@dataclass(frozen=True)
class TrialRecord:
    """Signals of one trial (arrays shape (T, 2, n): time, agent, DOF).

    Attributes
    ----------
    index : int
        Trial number (0 = first). ``learning``: whether ``u^I`` was active.
    displacement, force : ndarray
        ``D`` (m) and ``F`` (N) as defined in the module docstring.
    triggered : ndarray of bool
        Displacement sensor state ``T``.
    rho, interaction : ndarray
        Weights in effect (dimensionless) and output ``u^I`` (m/s^2).
    peak_displacement : float
        ``max |D|`` over learning agents and DOFs (m).
    peak_force : float
        ``max_t |F^S_1(t)|`` (N), the spring force magnitude both agents feel.
    rho_change : float
        ``max |delta rho|`` caused by this trial (0 once ``D = 0``).
    """

    index: int
    learning: bool
    displacement: np.ndarray
    force: np.ndarray
    triggered: np.ndarray
    rho: np.ndarray
    interaction: np.ndarray
    peak_displacement: float
    peak_force: float
    rho_change: float


class _InTrialICO:
    """:class:`~motorbase.agents.spring_pair.InteractionTerm` of the in-trial ICO rule."""

    def __init__(self, learner: InteractionLearner, learning: bool) -> None:
        self.ln, self.learning = learner, learning
        self.rho = learner.rho_.copy()
        self.trace = np.empty((learner.n_steps, 2, learner.n_dims))
        self.trace[0] = self.rho
        self.d_prev = np.zeros((2, learner.n_dims))
        self.x = np.zeros((2, 2, learner.n_dims))  # plan-displacement state [y, z] per agent

    def coefficients(self, k: int):
        return self.rho, None

    def observe(self, k: int, y: np.ndarray, spring: np.ndarray) -> None:
        ln = self.ln
        force = np.stack([spring[0], -spring[0]])
        if ln.displacement == "plan":
            disc = ln._disc
            self.x = np.einsum("ij,jan->ian", disc.Ad, self.x) + disc.acc_zoh[:, None, None] * (
                force / ln.pair.m)
            disp = self.x[0]
        else:
            disp = _deformation(y[0][None], ln._rest)[0]
        if self.learning and ln.references_ is not None:
            d_ref, f_ref = ln.references_
            trig = np.abs(disp) >= ln.threshold
            d_hat = np.where(trig, np.abs(disp) / _safe(d_ref), 0.0)
            self.rho = self.rho + ln.mu * ln._mask * np.abs(force) / _safe(f_ref) * (
                d_hat - self.d_prev)
            self.d_prev = d_hat
        self.trace[k + 1] = self.rho


def _safe(ref: np.ndarray) -> np.ndarray:
    return np.where(ref > 0, ref, np.inf)


def _deformation(y: np.ndarray, rest: float) -> np.ndarray:
    """``(|D| - d) e_a`` per agent, shape (T, 2, n), ``e_a`` the unit vector towards the partner."""
    delta = y[:, 1] - y[:, 0]
    sep = np.linalg.norm(delta, axis=-1, keepdims=True)
    vec = (sep - rest) * delta / np.where(sep > 0, sep, 1.0)
    return np.stack([vec, -vec], axis=1)


def _window_sum(values: np.ndarray, width: int) -> np.ndarray:
    """``sum_{j in [i, i + width)} values[j]`` along axis 0 (cumulative sums, no loop)."""
    c = np.concatenate([np.zeros((1,) + values.shape[1:]), np.cumsum(values, axis=0)])
    idx = np.arange(values.shape[0])
    return c[np.minimum(idx + width, values.shape[0])] - c[idx]


class InteractionLearner:
    """Learns ``u^I`` over repeated trials of a :class:`SpringPair` (rules: module docstring).

    Parameters
    ----------
    pair : SpringPair
        The coupled system (its ``m``, ``alpha``, ``beta``, ``dt``, scalar ``k``).
    n_steps : int
        Samples per trial T. ``n_dims``: spatial dimension n.
    mu : float, default 0.04
        Learning rate per control cycle [SEED].
    weights : {"time", "scalar", "ico"}
        Time-indexed ``rho(t_i)`` updated after each trial, one ``rho`` per agent and DOF
        updated after each trial, or in-trial ICO.
    output : {"feedforward", "gain"}
        ``u^I = rho F_ref/m`` or ``u^I = rho F^S/m``; "feedforward" needs ``weights="time"``.
    displacement : {"deformation", "plan"}
        Definition of ``D``.
    tolerance : float, default 0.1
        Sensor threshold relative to ``D_ref``; learning stops once ``max |D| < tolerance D_ref``.
    window : float, default 0.1
        Prediction window (s). ``cycle``: control cycle the rate refers to (s), default 1e-3.
    resolution : float, default 1e-9
        Displacement sensor resolution (m): smaller ``|D|`` reads as 0 (rounding noise of
        agents that already agree never triggers learning).
    learners : sequence of int, default (0, 1)
        Agents that learn (0 = agent 1). ``dofs``: DOFs that learn (default all), e.g. ``(1,)``
        for Y only as in the seed's robot experiment.
    """

    def __init__(self, pair: SpringPair, n_steps: int, n_dims: int, mu: float = 0.04,
                 weights: str = "time", output: str = "feedforward",
                 displacement: str = "deformation", tolerance: float = 0.1,
                 window: float = 0.1, cycle: float = 1e-3, learners: Sequence[int] = (0, 1),
                 dofs: Sequence[int] | None = None, resolution: float = 1e-9) -> None:
        if not isinstance(pair, SpringPair) or np.ndim(pair.k) != 0 or pair.d is None \
                or np.ndim(pair.d) != 0:
            raise ParameterError("pair must be a SpringPair with scalar k and an explicit scalar "
                                 "rest length d (the learner follows one pair)")
        for name, value, allowed in (("weights", weights, WEIGHTS), ("output", output, OUTPUTS),
                                     ("displacement", displacement, DISPLACEMENTS)):
            if not isinstance(value, str) or value not in allowed:
                raise ParameterError(f"{name} must be one of {allowed}, got {value!r}")
        if output == "feedforward" and weights != "time":
            raise ParameterError("output='feedforward' needs weights='time' (a scalar "
                                 "feed-forward would be a constant push); use output='gain'")
        if not 0.0 < float(tolerance) < 1.0:
            raise ParameterError(f"tolerance must lie in (0, 1), got {tolerance!r}")
        for name, value, low in (("n_steps", n_steps, 2), ("n_dims", n_dims, 1)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ParameterError(f"{name} must be an integer >= {low}, got {value!r}")
        self.pair, self.n_steps, self.n_dims = pair, int(n_steps), int(n_dims)
        self.mu = as_positive(mu, "mu")
        self.weights, self.output, self.displacement = weights, output, displacement
        self.tolerance = as_float(tolerance, "tolerance")
        self.window, self.cycle = as_positive(window, "window"), as_positive(cycle, "cycle")
        self.resolution = as_positive(resolution, "resolution")
        self._mask = _mask(learners, dofs, self.n_dims)
        # the deformation is shared: agents learning the same DOF split the step between them
        self._share = self._mask / np.maximum(self._mask.sum(axis=0, keepdims=True), 1)
        self._disc = discretize(pair.alpha, pair.beta, 1.0, pair.dt)
        self._rest = float(pair.d)
        shape = (self.n_steps, 2, self.n_dims) if weights == "time" else (2, self.n_dims)
        self.rho_ = np.zeros(shape)
        self.references_: tuple[np.ndarray, np.ndarray] | None = None
        self.history: list[TrialRecord] = []

    # ------------------------------------------------------------- per trial
    @property
    def converged(self) -> bool:
        """Whether the last learning trial left ``rho`` unchanged (sensor never triggered)."""
        return bool(self.history) and self.history[-1].learning and \
            self.history[-1].rho_change == 0.0

    def interaction(self, learning: bool = True):
        """The interaction term for the next trial (``None`` for a control trial)."""
        if self.weights == "ico":
            return _InTrialICO(self, learning)
        if not learning or self.references_ is None:
            return None
        return _Fixed(self.rho_, self._scale(), self.output)

    @property
    def threshold(self) -> np.ndarray:
        """Sensor threshold ``max(tolerance D_ref, resolution)`` (m), shape (2, n)."""
        d_ref = 0.0 if self.references_ is None else self.references_[0]
        return np.maximum(self.tolerance * d_ref, self.resolution)

    def _scale(self) -> np.ndarray:
        return self.references_[1] / self.pair.m if self.references_ is not None else 0.0

    def signals(self, rollout: PairRollout) -> tuple[np.ndarray, np.ndarray]:
        """``D`` (m) and ``F`` (N) of an unbatched rollout, each shape (T, 2, n)."""
        if rollout.y.shape != (self.n_steps, 2, self.n_dims):
            raise ParameterError(f"expected an unbatched rollout of {self.n_steps} samples of 2 "
                                 f"agents in {self.n_dims} dimensions (the learner's n_steps, "
                                 f"n_dims), got y of shape {rollout.y.shape}")
        force = np.stack([rollout.spring, -rollout.spring], axis=1)
        if self.displacement == "deformation":
            return _deformation(rollout.y, float(rollout.rest_length)), force
        acc = force / self.pair.m
        flat = acc.reshape(self.n_steps, -1)
        rate = np.gradient(flat, self.pair.dt, axis=0, edge_order=2)
        resp = self._disc.simulate(np.zeros((2, flat.shape[1])),
                                   self._disc.input_terms(flat, rate))[:, 0]
        return resp.reshape(force.shape), force

    def update(self, rollout: PairRollout, term=None) -> TrialRecord:
        """Record a trial, calibrate the references on the first one and apply the rule.

        Parameters
        ----------
        rollout : PairRollout
            The trial (unbatched).
        term : object, optional
            The interaction term the trial ran with (from :meth:`interaction`; ``None`` for a
            control trial). The per-trial rules learn from every trial, the control trial
            included; in-trial ICO has already learned during the trial.
        """
        disp, force = self.signals(rollout)
        mask = self._mask
        if self.references_ is None:
            self.references_ = (np.abs(disp).max(axis=0) * mask, np.abs(force).max(axis=0) * mask)
        f_ref = self.references_[1]
        trig = (np.abs(disp) >= self.threshold) & mask
        used = self._rho_trace(term)
        before = self.rho_.copy()
        if isinstance(term, _InTrialICO):
            self.rho_ = term.rho.copy()
        elif self.weights != "ico":
            self.rho_ = self.rho_ + self._delta(force / _safe(f_ref), trig)
        change = float(np.abs(self.rho_ - before).max())
        sel = mask[None] & np.ones_like(trig)
        active = term is not None and getattr(term, "learning", True)
        record = TrialRecord(
            len(self.history), active, disp, force, trig, used, rollout.interaction,
            float(np.abs(disp[sel]).max(initial=0.0)),
            float(np.linalg.norm(rollout.spring, axis=-1).max()), change)
        self.history.append(record)
        return record

    def _rho_trace(self, term) -> np.ndarray:
        if isinstance(term, _InTrialICO):
            return term.trace.copy()
        shape = (self.n_steps, 2, self.n_dims)
        return np.broadcast_to(self.rho_ if term is not None else 0.0, shape).copy()

    def _delta(self, f_hat: np.ndarray, trig: np.ndarray) -> np.ndarray:
        cycles = self.pair.dt / self.cycle
        if self.weights == "scalar":
            return self.mu * cycles * np.sum(np.abs(f_hat) * trig, axis=0) * self._share
        width = max(int(round(self.window / self.pair.dt)), 1)
        signal = f_hat if self.output == "feedforward" else np.abs(f_hat)
        return self.mu * cycles * _window_sum(signal * trig, width) * self._share

    def run_trials(self, plans: Sequence[AgentPlan], n_trials: int, control: bool = True,
                   **simulate_kwargs) -> list[PairRollout]:
        """Run ``n_trials`` trials (the first without ``u^I`` if ``control``), learning after each.

        ``simulate_kwargs`` go to :meth:`SpringPair.simulate` (``y0``, ``yd0``, ``avoidance``).
        """
        for a, plan in enumerate(plans):
            if (plan.n_steps, plan.n_dims) != (self.n_steps, self.n_dims):
                raise ParameterError(
                    f"plan {a} has {plan.n_steps} samples in {plan.n_dims} dimensions but the "
                    f"learner was made for n_steps={self.n_steps}, n_dims={self.n_dims}; build "
                    f"it as InteractionLearner(pair, {plan.n_steps}, {plan.n_dims})")
        rollouts = []
        for i in range(int(n_trials)):
            learning = not (control and i == 0)
            term = self.interaction(learning)
            out = self.pair.simulate(plans, interaction=term, **simulate_kwargs)
            self.update(out, term)
            rollouts.append(out)
        return rollouts


class _Fixed:
    """Per-trial term: ``u^I = rho F_ref/m`` (feedforward) or ``rho F^S/m`` (gain)."""

    def __init__(self, rho: np.ndarray, scale: np.ndarray, output: str) -> None:
        self.rho, self.scale, self.output = rho, scale, output
        self.timed = rho.ndim == 3

    def coefficients(self, k: int):
        rho = self.rho[k] if self.timed else self.rho
        return (None, rho * self.scale) if self.output == "feedforward" else (rho, None)

    def observe(self, k: int, y: np.ndarray, spring: np.ndarray) -> None:
        return None


def _mask(learners: Sequence[int], dofs: Sequence[int] | None, n_dims: int) -> np.ndarray:
    mask = np.zeros((2, n_dims), dtype=bool)
    agents = sorted({int(a) for a in learners})
    if not agents or any(a not in (0, 1) for a in agents):
        raise ParameterError(f"learners must list agents 0 and/or 1, got {learners!r}")
    cols = range(n_dims) if dofs is None else sorted({int(i) for i in dofs})
    if not cols or any(not 0 <= i < n_dims for i in cols):
        raise ParameterError(f"dofs must be indices in [0, {n_dims}), got {dofs!r}")
    for a in agents:
        mask[a, list(cols)] = True
    return mask
