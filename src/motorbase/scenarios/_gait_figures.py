"""Figures of the gait scenario (:mod:`motorbase.scenarios.gait`): one function per PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import viz
from ..core.quaternion import quat_conjugate, quat_multiply, rotvec_from_quat

__all__ = ["plot_periodic", "plot_transient", "plot_transitions"]


def _relative_rotvec_deg(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Rotation vector (deg) of ``q * conj(ref)``: the joint's swing about its mean pose."""
    return np.degrees(rotvec_from_quat(quat_multiply(q, quat_conjugate(ref))))


def plot_periodic(fits: list[dict[str, Any]], out_dir: Path) -> Path:
    """Per clip: hip and ankle rotation (deg) and knee angle, recorded vs DMP; root height."""
    fig, axes = viz.new_figure(len(fits), 3, size=(14.0, 3.4 * len(fits) + 0.6),
                               title="Gait: periodic DMPs of DeepMimic walking and running "
                                     "(dots: motion capture key frames, lines: DMP)")
    for row, fit in enumerate(fits):
        short = fit["name"].replace("humanoid3d_", "").replace("walker/0walk_forward", "walker")
        shown = [j for j in ("right_hip", "right_ankle", "root") if j in fit["joints"]][:2]
        for ax in axes[row, len(shown):2]:
            ax.set_visible(False)
        for col, joint in enumerate(shown):
            ax = axes[row, col]
            item = fit["joints"][joint]
            ref = item["demo"].y[0, 3:]
            rec = _relative_rotvec_deg(item["demo"].y[:, 3:], ref)
            dmp = _relative_rotvec_deg(item["rollout"].y[:, 3:], ref)
            for c in range(3):
                color = viz.PALETTE[c]
                ax.plot(item["demo"].t, rec[:, c], ".", color=color, ms=3)
                ax.plot(item["rollout"].t, dmp[:, c], "-", color=color, lw=1.1,
                        label=f"r{'xyz'[c]}")
            ax.set_title(f"{short}: {joint} rotation vs first frame "
                         f"(RMS {np.sqrt(np.mean(item['deg'] ** 2)):.2f} deg)", fontsize="small")
            ax.set_xlabel("time (s)")
            ax.set_ylabel("rotation vector (deg)")
            ax.legend(fontsize="x-small", ncols=3)
            ax.grid(alpha=0.3)
        ax = axes[row, 2]
        demo, out = fit["hinge_demo"], fit["hinge_rollout"]
        names = fit["hinge_names"]
        h = next((i for i, n in enumerate(names) if "knee" in n or "lower" in n), 0)
        ax.plot(demo.t, np.degrees(demo.y[:, h]), ".", color=viz.PALETTE[0], ms=3)
        ax.plot(out.t, np.degrees(out.y[:, h]), "-", color=viz.PALETTE[0], lw=1.1)
        root, up = next(iter(fit["joints"].values())), fit["up"]
        ax2 = ax.twinx()
        ax2.plot(root["demo"].t, root["demo"].y[:, up], ".", color=viz.PALETTE[1], ms=3)
        ax2.plot(root["rollout"].t, root["rollout"].y[:, up], "-", color=viz.PALETTE[1],
                 lw=1.1)
        ax2.set_ylabel("root height (m)", color=viz.PALETTE[1])
        ax.set_ylabel(f"{names[h]} angle (deg)", color=viz.PALETTE[0])
        ax.set_xlabel("time (s)")
        ax.set_title(f"{short}: {names[h]} and root height, period {fit['period']:.3f} s",
                     fontsize="small")
        ax.grid(alpha=0.3)
    return viz.save_figure(fig, out_dir / "periodic.png")


def plot_transient(tr: dict[str, Any], out_dir: Path) -> Path:
    """Constructed start-up (rest -> walk) and the TransientRhythmicDMP rollout."""
    demo, out = tr["demo"], tr["rollout"]
    columns = demo.meta["columns"]
    shown = [c for c in ("root_height", "right_hip_rx", "right_hip_rz", "right_knee",
                         "left_knee", "right_ankle_rx") if c in columns]
    fig, axes = viz.new_figure(2, 3, size=(14.0, 7.0),
                               title="Gait: transient DMP on a start-up from rest into walk "
                                     "(constructed: get-up end posture blended into the walk)")
    for ax, name in zip(axes.ravel(), shown):
        d = columns.index(name)
        scale, unit = (1.0, "m") if name == "root_height" else (180.0 / np.pi, "deg")
        ax.plot(demo.t, scale * demo.y[:, d], ".", color="0.35", ms=3, label="constructed demo")
        ax.plot(out.t, scale * out.y[:, d], "-", color=viz.PALETTE[1], lw=1.2,
                label="TransientRhythmicDMP")
        ax.axvline(tr["ramp"], color="k", lw=0.8, ls=":", label="end of ramp")
        ax.set_title(name, fontsize="small")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(shown):]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize="x-small")
    return viz.save_figure(fig, out_dir / "transient.png")


def plot_transitions(db: dict[str, Any], cfg: dict[str, Any], out_dir: Path) -> Path:
    """Peak speed ratio of every answered transition, and one example (walk -> run)."""
    rows = db["rows"]
    answered = [r for r in rows if r["answered"]]
    fig, axes = viz.new_figure(1, 2, size=(13.0, 4.2),
                               title=f"Gait: {len(answered)} of {len(rows)} new transitions "
                                     "between the 15 humanoid clips answered")
    ax = axes[0, 0]
    ratios = np.array([r["peak_speed_ratio"] for r in answered])
    if ratios.size:
        ax.hist(ratios, bins=min(30, max(5, ratios.size // 4)), color=viz.PALETTE[0])
    ax.axvline(cfg["speed_factor"], color=viz.PALETTE[1], lw=1.2,
               label=f"stated factor {cfg['speed_factor']:g}")
    ax.set_xlabel("peak speed / demonstrations' peak speed (worst joint)")
    ax.set_ylabel("transitions")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    ax = axes[0, 1]
    pick = next((r for r in answered if r["from"].endswith("walk") and r["to"].endswith("run")),
                answered[0] if answered else None)
    if pick is not None:
        traj, columns = pick["traj"], db["columns"]
        a, b = db["clips"][pick["from"]], db["clips"][pick["to"]]
        for c, name in enumerate(n for n in ("right_hip_rx", "right_knee", "left_knee")
                                 if n in columns):
            d = columns.index(name)
            color = viz.PALETTE[c]
            ax.plot(a.t - a.t[-1], np.degrees(a.y[:, d]), color=color, lw=0.9, alpha=0.6)
            ax.plot(traj.t, np.degrees(traj.y[:, d]), color=color, lw=1.6, label=name)
            ax.plot(traj.t[-1] + b.t, np.degrees(b.y[:, d]), color=color, lw=0.9, alpha=0.6)
        ax.axvline(0.0, color="k", lw=0.6, ls=":")
        ax.axvline(traj.t[-1], color="k", lw=0.6, ls=":")
        ax.set_title(f"{pick['from']} (end) -> new -> {pick['to']} (start); peak speed ratio "
                     f"{pick['peak_speed_ratio']:.2f}", fontsize="small")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("joint angle (deg)")
        ax.legend(fontsize="x-small")
        ax.grid(alpha=0.3)
    return viz.save_figure(fig, out_dir / "transitions.png")
