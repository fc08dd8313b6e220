"""The thesis' figure set for one run, as PNG files (matplotlib, no display needed).

From a run's time series (`mjdmc.run`, one sample per control step):

- `trajectories_2d.png`, `trajectories_3d.png`: paths from MuJoCo, a circle
  at each start, a star at each final position, red markers where an agent
  was closer than 2 r_s to another agent, green where its clearance to an
  obstacle's surface was below r_s (the thesis' Figs. 6.x convention);
  obstacles drawn as spheres;
- `distances.png`: every pair's distance `Qi-j` with the 2 r_s line, and every
  agent-obstacle clearance `Qi-Oo` with the r_s line when there are obstacles
  (`mjdmc.sim.distances.pair_label`, `obstacle_label`);
  beyond ALL_PAIRS_MAX pairs (N > 6), the closest-pair envelope (the minimum
  over all pairs at each instant) and the CLOSEST_SHOWN pairs that came
  closest, and likewise per obstacle for the clearances, so that a figure
  costs O(N) lines, not O(N^2); the distance axes are symlog, ticked at 1, 1.5, 2, 3, 5, 7 x 10^k;
- `inputs.png`: the axis commands per axis with the Table 6.1 limits: each control step's thin and
  light, their AVERAGE_S moving average over them (the commands alternate between the limits while
  an avoidance constraint holds, which alone draws a solid block);
- `angles.png`: roll, pitch, yaw per agent.

Beyond LEGEND_AGENTS_MAX agents, a colour bar numbers the agents instead of
one legend entry each.

Markers and distances use the control-rate samples; the metrics' minima
use the physics rate (`mjdmc.sim.distances`), so a violation shorter than
one control period can be missing from a figure but never from the metrics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mjdmc.plant.linear_model import AXES
from mjdmc.sim.distances import (ALL_PAIRS_MAX, CLOSEST_SHOWN, obstacle_label, pair_distances, pair_label,
                                 surface_clearances)

FIGSIZE = (10.0, 7.0)  # [in]
DPI = 100  # every figure is 1000 x 700 pixels
FIGURES = ("trajectories_2d", "trajectories_3d", "distances", "inputs", "angles")
LEGEND_AGENTS_MAX = 12  # agents named one by one in the legends
AVERAGE_S = 1.0  # [s] the moving average drawn over each control action
RAW_ALPHA = 0.25  # the opacity of the control actions of each step, under their average
TICK_MANTISSAS = (1, 1.5, 2, 3, 5, 7)  # the distance axes' ticks, times powers of ten [m]
CHUNK = 2_000_000  # distances computed at once (time samples x pairs), to bound memory
INPUT_LABELS = {"x": r"$\bar\tau_\theta$ (x) [rad/s$^2$]", "y": r"$\bar\tau_\phi$ (y) [rad/s$^2$]",
                "z": r"$\bar T$ (z) [N]", "psi": r"$\bar\tau_\psi$ (yaw) [rad/s$^2$]"}


def _save(fig: Figure, path: Path) -> None:
    from mjdmc.interrupt import check_stop

    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI)
    check_stop()  # a stop signal caught meanwhile is acted on before the next figure is drawn


def _colors(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "turbo"]
    return [cmap(k % 10) if n <= 10 else cmap(k / max(n - 1, 1)) for k in range(n)]


def write_figures(folder: Path, trajectory: dict, safety_radius: float, limits: np.ndarray,
                  obstacle_centers: np.ndarray, obstacle_radii: np.ndarray, title: str) -> list[Path]:
    """Write the figure set into `folder`; returns the files written.  `obstacle_centers`: (M, 3) [m],
    or (T, M, 3) at the trajectory's times for spheres that move (drawn where they start, their paths
    dashed)."""
    folder = Path(folder)
    t, pos = trajectory["time"], trajectory["position"]
    n = pos.shape[1]
    colors = _colors(n)
    radii = np.asarray(obstacle_radii, float).reshape(-1)
    path = np.asarray(obstacle_centers, float).reshape(-1, len(radii), 3) if len(radii) else np.zeros((1, 0, 3))
    # (T, M, 3) or (1, M, 3)
    centers = path[0]
    first, second = np.triu_indices(n, k=1)
    envelope, pair_min, near_agent = _pair_closeness(pos, first, second, 2 * safety_radius)
    clearance = surface_clearances(pos, path if len(path) > 1 else centers, radii)
    near_obstacle = (clearance < safety_radius).any(axis=2) if len(radii) else np.zeros_like(near_agent)
    written = []

    def out(name: str) -> Path:
        written.append(folder / f"{name}.png")
        return written[-1]

    # 2-D trajectories
    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot()
    for k, (c, r) in enumerate(zip(centers, radii)):
        ax.add_patch(_circle(c[:2], r))
        ax.annotate(f"O{k + 1}", c[:2], ha="center", va="center")
        if np.ptp(path[:, k], axis=0).any():
            ax.plot(path[:, k, 0], path[:, k, 1], "--", color="tab:green", lw=1)
    handles = _trajectory_lines(ax, pos, colors, near_agent, near_obstacle, len(radii) > 0, planar=True)
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{title}: trajectories (x-y)", aspect="equal")
    ax.legend(handles=handles, loc="best", fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    _save(fig, out("trajectories_2d"))

    # 3-D trajectories
    fig = Figure(figsize=FIGSIZE)
    ax = fig.add_subplot(projection="3d")
    u, v = np.mgrid[0:2 * np.pi:24j, 0:np.pi:12j]
    for c, r in zip(centers, radii):
        ax.plot_surface(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v),
                        color="tab:green", alpha=0.3, linewidth=0)
    handles = _trajectory_lines(ax, pos, colors, near_agent, near_obstacle, len(radii) > 0, planar=False)
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title=f"{title}: trajectories (3-D)")
    ax.legend(handles=handles, loc="upper left", fontsize=8, ncol=2)
    _save(fig, out("trajectories_3d"))

    # distances
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    axes = fig.subplots(2 if len(radii) else 1, 1, squeeze=False)[:, 0]
    shown = _closest(pair_min, ALL_PAIRS_MAX, CLOSEST_SHOWN)
    if len(shown) < len(first):
        axes[0].plot(t, envelope, color="black", linewidth=3, label=f"closest of all {len(first)} pairs")
    for p in shown:
        i, j = first[p], second[p]
        axes[0].plot(t, pair_distances(pos, first[p:p + 1], second[p:p + 1])[:, 0], label=pair_label(i + 1, j + 1))
    axes[0].axhline(2 * safety_radius, color="red", linestyle="--", label=f"2 r_s = {2 * safety_radius:g} m")
    axes[0].set(ylabel="relative distance [m]", title=f"{title}: relative distances")
    if len(radii):
        flat = clearance.reshape(len(t), -1)  # column i * M + o: agent i, obstacle o
        shown = _closest(flat.min(axis=0), ALL_PAIRS_MAX, CLOSEST_SHOWN)
        if len(shown) < flat.shape[1]:
            for o in range(len(radii)):
                axes[1].plot(t, clearance[:, :, o].min(axis=1), linewidth=3, label=f"closest of all {n} to O{o + 1}")
        for c in shown:
            i, o = divmod(int(c), len(radii))
            axes[1].plot(t, clearance[:, i, o], label=obstacle_label(i + 1, o + 1))
        axes[1].axhline(safety_radius, color="green", linestyle="--", label=f"r_s = {safety_radius:g} m")
        axes[1].set(ylabel="clearance to obstacle surface [m]")
    for ax in axes:
        ax.set_yscale("symlog", linthresh=2.0)
        _distance_ticks(ax)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=1 + len(ax.get_lines()) // 8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    _save(fig, out("distances"))

    # control actions
    inputs = trajectory["inputs"]
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    window = moving_average_window(t)
    for k, (ax, axis) in enumerate(zip(axes, AXES)):
        for i in range(n):  # the signal thin and light, its moving average over it
            ax.plot(t, inputs[:, i, k], color=colors[i], linewidth=0.5, alpha=RAW_ALPHA)
            ax.plot(t, moving_average(inputs[:, i, k], window), color=colors[i], label=_agent_label(i, n),
                    linewidth=1.6)
        for sign in (1, -1):
            ax.axhline(sign * limits[k], color="red", linestyle="--", label="limit" if sign > 0 else None)
        ax.set(ylabel=INPUT_LABELS[axis], xlabel="time [s]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2, loc="upper right")
    _agent_colorbar(fig, axes, n)
    fig.suptitle(f"{title}: control actions (thin: each control step; thick: their {AVERAGE_S:g} s moving average)")
    _save(fig, out("inputs"))

    # angles
    euler = trajectory["euler"]
    fig = Figure(figsize=FIGSIZE, layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes, ("roll φ", "pitch θ", "yaw ψ"))):
        for i in range(n):
            ax.plot(t, euler[:, i, k], color=colors[i], label=_agent_label(i, n), linewidth=1)
        ax.set(ylabel=f"{name} [rad]")
        ax.grid(alpha=0.3)
    if n <= LEGEND_AGENTS_MAX:
        axes[0].legend(fontsize=7, ncol=min(n, 8), loc="upper right")
    _agent_colorbar(fig, axes, n)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}: attitude")
    _save(fig, out("angles"))
    return written


def moving_average_window(t: np.ndarray) -> int:
    """Samples in AVERAGE_S seconds of the time series `t` (one per control step), at least 1."""
    step = float(t[1] - t[0]) if len(t) > 1 else AVERAGE_S
    return max(1, round(AVERAGE_S / step))


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """The centred moving average of `x` over `window` samples, the same length as `x` (the window shrinks at
    the ends, so the first and last values average only what exists)."""
    kernel = np.ones(window)
    return np.convolve(x, kernel, mode="same") / np.convolve(np.ones(len(x)), kernel, mode="same")


def distance_ticks(low: float, high: float) -> list[float]:
    """Ticks of the series TICK_MANTISSAS x 10^k (and 0) between `low` and `high` [m]: several on any span of a
    symlog axis."""
    ticks = [0.0] if low <= 0 <= high else []
    decade = 10.0 ** np.floor(np.log10(max(low, 1e-3)))
    while decade <= high:
        ticks += [m * decade for m in TICK_MANTISSAS if low <= m * decade <= high]
        decade *= 10
    return ticks


def _distance_ticks(ax) -> None:
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    low, high = ax.get_ylim()
    ax.yaxis.set_major_locator(FixedLocator(distance_ticks(low, high)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_locator(NullLocator())


def _pair_closeness(pos: np.ndarray, first: np.ndarray, second: np.ndarray, threshold: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Over the pairs (first[p], second[p]) of positions (T, N, 3), in chunks of time: the closest
    pair's distance at each instant (T,), each pair's closest approach (P,), and whether each agent is
    closer than `threshold` to another (T, N)."""
    steps, n = pos.shape[:2]
    envelope = np.full(steps, np.inf)
    pair_min = np.full(len(first), np.inf)
    near = np.zeros((steps, n), dtype=bool)
    if len(first) == 0:
        return envelope, pair_min, near
    rows = max(1, CHUNK // len(first))
    for start in range(0, steps, rows):
        d = pair_distances(pos[start:start + rows], first, second)
        envelope[start:start + len(d)] = d.min(axis=1)
        np.minimum(pair_min, d.min(axis=0), out=pair_min)
        when, pair = np.nonzero(d < threshold)
        near[start + when, first[pair]] = True
        near[start + when, second[pair]] = True
    return envelope, pair_min, near


def _closest(minima: np.ndarray, all_max: int, k: int) -> np.ndarray:
    """Indices to draw: all of them up to `all_max`, else the `k` smallest `minima` (closest first)."""
    if len(minima) <= all_max:
        return np.arange(len(minima))
    return np.argsort(minima, kind="stable")[:k]


def _agent_label(i: int, n: int) -> str | None:
    return f"Q{i + 1}" if n <= LEGEND_AGENTS_MAX else None


def _agent_colorbar(fig: Figure, axes, n: int) -> None:
    """Beyond LEGEND_AGENTS_MAX agents, a colour bar of the agent numbers replaces the legend entries."""
    if n <= LEGEND_AGENTS_MAX:
        return
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    fig.colorbar(ScalarMappable(Normalize(1, n), colormaps["turbo"]), ax=axes, label="agent Q1..Q" + str(n))


def _circle(center, radius):
    from matplotlib.patches import Circle

    return Circle(center, radius, color="tab:green", alpha=0.3)


def _trajectory_lines(ax, pos, colors, near_agent, near_obstacle, obstacles: bool, planar: bool) -> list:
    """Paths, start circles, final stars and violation markers; returns the legend handles."""
    from matplotlib.lines import Line2D

    dims = 2 if planar else 3
    for i, c in enumerate(colors):
        p = pos[:, i, :dims].T
        ax.plot(*p, color=c, linewidth=1.2)
        ax.scatter(*pos[0, i, :dims], color=c, marker="o", s=25)
        ax.scatter(*pos[-1, i, :dims], color=c, marker="*", s=160, edgecolors="black", linewidths=0.5, zorder=5)
        for mask, mc in ((near_agent[:, i], "red"), (near_obstacle[:, i], "green")):
            if mask.any():
                ax.scatter(*pos[mask, i, :dims].T, color=mc, s=6, zorder=4)
    handles = [Line2D([], [], color=c, label=f"Q{i + 1}") for i, c in enumerate(colors)
               if len(colors) <= LEGEND_AGENTS_MAX]
    _agent_colorbar(ax.figure, ax, len(colors))
    handles += [Line2D([], [], color="black", marker="*", linestyle="", markersize=10, label="final position"),
                Line2D([], [], color="red", marker=".", linestyle="", label="< 2 r_s to an agent")]
    if obstacles:
        handles.append(Line2D([], [], color="green", marker=".", linestyle="", label="< r_s to an obstacle"))
    return handles
