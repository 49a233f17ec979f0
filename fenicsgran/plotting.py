"""PNG figures of a run, drawn on rank 0 into the writer's output directory.

Problems describe what to draw — curves and labels — and these helpers do the
matplotlib work (Agg backend, no screen):

* :func:`history_plot` — two columns of ``history.csv`` against each other;
* :func:`panels` — one or more side-by-side panels of curves (:class:`Curve`);
* :func:`gather_cell_field` / :func:`field_axes` — a field drawn on the mesh (cell colours
  on the triangles, or contours on scattered points of a 3D section);
* :func:`pyplot` / :func:`save` — for figures of their own (rank 0 only).

All functions return at once on ranks other than 0 (gather first: they are
not collective).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np


def pyplot():
    """matplotlib.pyplot with the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, writer, filename: str, dpi: int = 120) -> None:
    """Save ``fig`` as ``outdir/filename`` (recorded in the run's manifest) and close it."""
    writer.register(filename)
    fig.tight_layout()
    fig.savefig(os.path.join(writer.outdir, filename), dpi=dpi)
    pyplot().close(fig)


@dataclass
class Curve:
    """One curve of a panel: x, y, a matplotlib format string and a legend label."""

    x: object
    y: object
    style: str = "-"
    label: str | None = None
    options: dict = field(default_factory=dict)


@dataclass
class Panel:
    """Axes of a figure: curves, axis labels, reference lines and options."""

    curves: list
    xlabel: str = ""
    ylabel: str = ""
    title: str = ""
    hlines: tuple = ()
    vlines: tuple = ()
    invert_y: bool = False
    xlim: tuple | None = None
    legend: bool = True


def panels(
    writer,
    filename: str,
    items,
    suptitle: str = "",
    figsize=(5.5, 4.0),
    sharey=False,
    dpi: int = 120,
) -> None:
    """A figure of side-by-side :class:`Panel` s (rank 0)."""
    if writer.comm.rank != 0:
        return
    plt = pyplot()
    fig, axes = plt.subplots(1, len(items), figsize=figsize, sharey=sharey, squeeze=False)
    for ax, item in zip(axes[0], items):
        for c in item.curves:
            ax.plot(c.x, c.y, c.style, label=c.label, **c.options)
        for y in item.hlines:
            ax.axhline(y, color="0.6", lw=0.8)
        for x in item.vlines:
            ax.axvline(x, color="k", lw=0.6, ls="--")
        ax.set_xlabel(item.xlabel)
        ax.set_ylabel(item.ylabel)
        if item.title:
            ax.set_title(item.title)
        if item.invert_y:
            ax.invert_yaxis()
        if item.xlim:
            ax.set_xlim(*item.xlim)
        if item.legend and any(c.label for c in item.curves):
            ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    if suptitle:
        fig.suptitle(suptitle)
    save(fig, writer, filename, dpi)


def history_plot(
    writer,
    x_key: str,
    y_key: str,
    filename: str,
    xlabel: str,
    ylabel: str,
    title: str = "",
    marks: dict | None = None,
) -> None:
    """PNG line plot of two history columns (rank 0); ``marks``: label -> (x, y) points."""
    if writer.comm.rank != 0 or not writer.rows:
        return
    x = [r[x_key] for r in writer.rows]
    y = [r[y_key] for r in writer.rows]
    curves = [Curve(x, y, "-", options={"lw": 1.5})]
    curves += [Curve([mx], [my], "o", label) for label, (mx, my) in (marks or {}).items()]
    panels(writer, filename, [Panel(curves, xlabel, ylabel, title, legend=bool(marks))])


def gather_cell_field(mesh, cell_values, comm):
    """On rank 0: (vertex x, vertex y, triangles, values) of the owned cells of a 2D triangle
    mesh, gathered from all ranks (each rank's vertices kept apart); None elsewhere (collective).

    ``cell_values``: one value per owned cell (NaN where there is nothing to draw).
    """
    tdim = mesh.topology.dim
    n_owned = mesh.topology.index_map(tdim).size_local
    dofmap = mesh.geometry.dofmap
    cells = np.asarray(dofmap.array if hasattr(dofmap, "array") else dofmap).reshape(-1, 3)
    cells = cells[:n_owned, :3]
    x = mesh.geometry.x[:, :2]
    parts = comm.gather((x, cells, np.asarray(cell_values, dtype=float)), root=0)
    if comm.rank != 0:
        return None
    xs, tris, vals, offset = [], [], [], 0
    for xp, cp, vp in parts:
        xs.append(xp)
        tris.append(cp + offset)
        vals.append(vp)
        offset += len(xp)
    xy = np.concatenate(xs)
    return xy[:, 0], xy[:, 1], np.concatenate(tris), np.concatenate(vals)


def field_axes(ax, fig, x, y, values, label: str, triangles=None, cmap="viridis", limits=None):
    """Draw a field on ``ax``: flat cell colours on the mesh triangles (``triangles`` given), else
    filled contours on the Delaunay triangulation of scattered points (x, y); with a colour bar.
    ``limits``: (low, high) of the colour scale (an indicator's 0 and 1, which a field that is
    0 everywhere would otherwise stretch to its own range); default the field's range."""
    import matplotlib.tri as mtri
    values = np.asarray(values, dtype=float)
    lo, hi = limits if limits is not None else (None, None)
    if triangles is not None:
        tri = mtri.Triangulation(x, y, triangles)
        tri.set_mask(~np.isfinite(values))
        art = ax.tripcolor(tri, facecolors=np.nan_to_num(values), cmap=cmap, shading="flat",
                           vmin=lo, vmax=hi)
    else:
        keep = np.isfinite(values)
        levels = 20 if limits is None else np.linspace(lo, hi, 21)
        art = ax.tricontourf(mtri.Triangulation(x[keep], y[keep]), values[keep], levels=levels,
                             cmap=cmap, extend="neither" if limits is None else "both")
    ax.set_aspect("equal")
    fig.colorbar(art, ax=ax, label=label)
    return art
