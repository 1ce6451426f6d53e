"""
Figures of an operability table: Hs x Tp heat maps per heading, and a polar plot of operability.

The heat maps colour each sea state by its utilisation, the largest of the
3-hour most probable maxima of both wire angles and of the dynamic tension
over their lift limits (<= 1: operable), and write in each cell the share of
the time a predicted lift window was open and held (``lift_window_fraction``,
when the table has time-domain runs).  Failed cases are grey with an ``x``.
The polar plot gives per heading the operability [%]: weighted by the scatter
diagram's occurrence when there is one, else the share of the grid's sea
states that are operable.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _crane_groups(rows: Sequence[dict[str, str]]) -> dict[tuple[str, str], list[dict[str, str]]]:
    groups: dict[tuple[str, str], list[dict[str, str]]] = {}
    for row in rows:
        groups.setdefault((row["wire_length_m"], row["payload_mass_kg"]), []).append(row)
    return groups


def utilisation(row: dict[str, str], params: dict[str, Any]) -> float:
    """Return the largest 3-hour MPM over its lift limit (wire angles, dynamic tension); nan for a failed case."""
    if row["error"]:
        return math.nan
    angle = math.radians(params["lift_max_wire_angle_deg"])
    return max(float(row["wire_angle_x_mpm_3h"]) / angle, float(row["wire_angle_y_mpm_3h"]) / angle,
               float(row["wire_tension_mpm_3h"]) / params["lift_max_dynamic_tension"])


def heat_maps(rows: Sequence[dict[str, str]], params: dict[str, Any], directory: Path) -> list[Path]:
    """One PNG per crane configuration, a panel per heading: ``operability_map_l<L>_m<M>.png``."""
    plt = _pyplot()
    from matplotlib.colors import LogNorm

    out = []
    for (wire, mass), group in _crane_groups(rows).items():
        headings = sorted({float(r["heading_deg"]) for r in group})
        hs = sorted({float(r["hs_m"]) for r in group})
        tp = sorted({float(r["tp_s"]) for r in group})
        fig, axes = plt.subplots(1, len(headings), figsize=(3.2 * len(headings) + 1.5, 3.2 + 0.25 * len(hs)),
                                 squeeze=False, constrained_layout=True)
        norm = LogNorm(vmin=0.1, vmax=10.0)
        image = None
        for ax, heading in zip(axes[0], headings):
            grid = np.full((len(hs), len(tp)), np.nan)
            for r in group:
                if float(r["heading_deg"]) != heading:
                    continue
                i, j = hs.index(float(r["hs_m"])), tp.index(float(r["tp_s"]))
                grid[i, j] = utilisation(r, params)
                if r["error"]:
                    ax.text(j, i, "x", ha="center", va="center", color="0.3")
                elif r.get("lift_window_fraction"):
                    ax.text(j, i, f"{100 * float(r['lift_window_fraction']):.0f}", ha="center", va="center",
                            fontsize=7, color="k")
            ax.set_facecolor("0.85")
            image = ax.imshow(np.clip(grid, 0.1, 10.0), origin="lower", cmap="RdYlGn_r", norm=norm, aspect="auto")
            ax.set_xticks(range(len(tp)), [f"{v:g}" for v in tp])
            ax.set_yticks(range(len(hs)), [f"{v:g}" for v in hs])
            ax.set_xlabel("Tp [s]")
            ax.set_ylabel("Hs [m]")
            ax.set_title(f"heading {heading:g} deg")
        fig.colorbar(image, ax=axes[0].tolist(), label="3-h MPM / lift limit (max of wire angles, tension)")
        fig.suptitle(f"wire {float(wire):g} m, payload {float(mass) / 1000:g} t (cells: % of time in a window "
                     "that held)", fontsize=9)
        path = directory / f"operability_map_l{float(wire):g}_m{float(mass):g}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    return out


def polar_operability(rows: Sequence[dict[str, str]], by_heading: Sequence[dict[str, Any]] | None,
                      path: Path) -> Path:
    """Operability [%] against the heading, one line per crane configuration."""
    plt = _pyplot()
    fig = plt.figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    if by_heading is not None:
        entries = [(e["wire_length_m"], e["payload_mass_kg"], float(e["heading_deg"]), e["operability_pct"])
                   for e in by_heading]
        what = "weighted by the scatter diagram"
    else:
        entries = []
        for (wire, mass), group in _crane_groups(rows).items():
            for heading in sorted({float(r["heading_deg"]) for r in group}):
                cells = [r for r in group if float(r["heading_deg"]) == heading]
                share = 100.0 * sum(r["operable"] == "1" for r in cells) / len(cells)
                entries.append((wire, mass, heading, share))
        what = "share of the grid's sea states"
    for wire, mass in dict.fromkeys((w, m) for w, m, _, _ in entries):
        points = sorted((h, p) for w, m, h, p in entries if (w, m) == (wire, mass))
        theta = np.radians([h for h, _ in points])
        values = [p for _, p in points]
        if len(points) > 2:
            theta, values = np.append(theta, theta[0]), values + values[:1]
        ax.plot(theta, values, "o-", label=f"wire {float(wire):g} m, {float(mass) / 1000:g} t")
    ax.set_rlim(0, 100)
    ax.set_title(f"operability [%] per wave heading [deg]\n({what})", fontsize=9)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.15), fontsize=8)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
