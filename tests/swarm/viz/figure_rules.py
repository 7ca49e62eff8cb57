"""What every figure of ``swarm plot`` must have, checked on matplotlib's artists (not pixels).

:func:`problems` lists, for one Figure:

- ``title``: the figure has a title (a suptitle, or a title on its first axes); a key to the
  markers in an axes' title (``(o start, ^ end, x goal)``) names only markers that are drawn;
- ``labels``: every axes that shows data labels its axes (x, y, and z in 3D; a colour bar its
  scale), each label with a unit in brackets (``[m]``, ``[-]`` for a number without unit), and
  x and y do not read the same but for subscripts (``e_ij`` / ``e_ji``); an axis whose ticks are named (a mode axis) needs no unit; in a
  column of axes sharing x, the bottom one's x label serves them all;
- ``legend``: an axes with more than one series (data lines of two or more points, scatters
  without a colour map), told apart by colour, has a legend entry of each series' colour;
- ``colours``: within the figure one colour means one thing: no two differently named series
  share a colour (a series is named by its legend label, an unlabelled line by the labelled line
  of its colour in the same axes, else by its axes' y label), and unnamed lines told apart by
  colour in one axes do not share one (lines all of one colour are one series, e.g. tracks);
- ``visible``: every legend entry names something drawn inside the axes' limits (a line of
  non-zero length, or a marker).
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

UNIT = re.compile(r"\[(?!\?\])[^\]]+\]")  # "[?]": a unit nobody declared
KEY = re.compile(r"(?:\(|, )(o|\^|x|\*|s|\+|v|arrow) (start|end|goal|initial positions)\b")  # "(o start, ^ end, x goal)"


def _rgb(c: Any) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    return tuple(round(x, 3) for x in to_rgb(c))


def _is_colorbar(ax: Any) -> bool:
    return ax.get_label() == "<colorbar>"


def _is_3d(ax: Any) -> bool:
    return getattr(ax, "name", "") == "3d"


def _data_lines(ax: Any) -> list[Any]:
    """Visible lines of at least two finite points drawn in data coordinates."""
    out = []
    for ln in ax.get_lines():
        if not ln.get_visible():
            continue
        if not _is_3d(ax) and ln.get_transform() != ax.transData:
            continue  # axhline / axvline: reference lines, not series
        if _finite(ln) >= 2:
            out.append(ln)
    return out


def _scatters(ax: Any) -> list[Any]:
    from matplotlib.collections import PathCollection

    return [c for c in ax.collections if isinstance(c, PathCollection) and c.get_visible() and len(c.get_offsets())]


def _series(ax: Any) -> list[tuple[Any, tuple[float, float, float] | None]]:
    """(artist, colour) of each series; a colour-mapped scatter has colour None (its colour bar)."""
    out = [(ln, _rgb(ln.get_color())) for ln in _data_lines(ax)]
    for c in _scatters(ax):
        if c.get_array() is not None:
            out.append((c, None))
        else:
            fc = c.get_facecolors()
            out.append((c, _rgb(fc[0]) if len(fc) else _rgb(c.get_edgecolors()[0])))
    return out


def _finite(ln: Any) -> int:
    x = np.asarray(ln.get_xdata(), float)
    y = np.asarray(ln.get_ydata(), float)
    return int(np.count_nonzero(np.isfinite(x) & np.isfinite(y)))


def _has_data(ax: Any) -> bool:
    """Whether ``ax`` shows data: a finite point of a line, a scatter, an image."""
    return bool(_series(ax)) or any(ln.get_visible() and _finite(ln) for ln in ax.get_lines()) or bool(ax.images)


def _legends(fig: Any) -> list[Any]:
    legs = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return legs + list(fig.legends)


def _legend_colours(fig: Any) -> dict[str, set[tuple[float, float, float]]]:
    """Legend label -> colours of its entries (lines and markers, over every legend of the figure)."""
    out: dict[str, set] = {}
    for leg in _legends(fig):
        for h, t in zip(leg.legend_handles, leg.get_texts()):
            cols = set()
            if hasattr(h, "get_color") and not hasattr(h, "get_facecolors"):
                cols.add(_rgb(h.get_color()))
            elif hasattr(h, "get_facecolors") and len(h.get_facecolors()):
                cols.add(_rgb(h.get_facecolors()[0]))
            elif hasattr(h, "get_facecolor"):
                cols.add(_rgb(h.get_facecolor()))
            out.setdefault(t.get_text(), set()).update(cols)
    return out


def _bare(label: str) -> str:
    """A label without its subscripts (``e_ij`` -> ``e``): what a reader tells apart at a glance."""
    return re.sub(r"_\{?\w+\}?", "", label)


def _named_ticks(axis: Any) -> bool:
    """Whether the axis' ticks are names (e.g. controller modes), not numbers."""
    def number(text: str) -> bool:
        try:
            float(text.replace("\N{MINUS SIGN}", "-"))
            return True
        except ValueError:
            return text.startswith("$")  # mathtext: 10^k on a log axis

    labels = axis.get_major_formatter().format_ticks(axis.get_majorticklocs())
    return any(t and not number(t) for t in labels)


def _bottom_xlabel(ax: Any, fig: Any) -> str:
    """The x label of ``ax`` or, when it shares x, of the lowest axes of its group."""
    if ax.get_xlabel():
        return ax.get_xlabel()
    group = [a for a in fig.axes if not _is_colorbar(a) and ax.get_shared_x_axes().joined(ax, a)]
    low = min(group, key=lambda a: a.get_position().y0)
    return low.get_xlabel()


def problems(fig: Any, name: str = "figure") -> list[str]:
    """Everything ``fig`` breaks of the module's rules, one line each (empty: it passes)."""
    out: list[str] = []
    axes = [a for a in fig.axes if a.get_visible()]
    plots = [a for a in axes if not _is_colorbar(a)]
    sup = fig._suptitle.get_text() if fig._suptitle is not None else ""
    if not sup and not (plots and plots[0].get_title()):
        out.append(f"{name}: title: no suptitle and no title on the first axes")
    legend_cols = _legend_colours(fig)
    identity: dict[tuple[float, float, float], set[str]] = {}
    for i, ax in enumerate(axes):
        where = f"{name}: axes {i} ({ax.get_title() or ax.get_ylabel() or 'untitled'})"
        if _is_colorbar(ax):
            label = ax.get_ylabel() or ax.get_xlabel()
            if not UNIT.search(label):
                out.append(f"{where}: labels: colour bar {label!r} has no unit")
            continue
        if not _has_data(ax):
            if not ax.get_title() and not sup:
                out.append(f"{where}: an empty axes that does not say why (no title)")
            continue
        checks = [("x", _bottom_xlabel(ax, fig), ax.xaxis), ("y", ax.get_ylabel(), ax.yaxis)]
        if _is_3d(ax):
            checks.append(("z", ax.get_zlabel(), ax.zaxis))
        for which, label, axis in checks:
            if not label:
                out.append(f"{where}: labels: no {which} label")
            elif not UNIT.search(label) and not _named_ticks(axis):
                out.append(f"{where}: labels: {which} label {label!r} has no unit in brackets")
        if ax.get_xlabel() and _bare(ax.get_xlabel()) == _bare(ax.get_ylabel()):
            out.append(f"{where}: labels: x and y read the same but for subscripts ({ax.get_xlabel()!r}, {ax.get_ylabel()!r})")
        series = _series(ax)
        colours = {c for _, c in series if c is not None}
        labelled = {c: a.get_label() for a, c in series if c is not None and not a.get_label().startswith("_")}
        if len(colours) > 1:
            in_legend = {c for cols in legend_cols.values() for c in cols}
            for c in sorted(colours - in_legend):
                out.append(f"{where}: legend: {len(colours)} series and none of colour {c} in a legend")
        unnamed: dict[tuple[float, float, float], int] = {}
        for a, c in series:
            if c is None:
                continue
            own = a.get_label()
            ident = own if not own.startswith("_") else labelled.get(c) or f"<{ax.get_ylabel() or ax.get_title()}>"
            identity.setdefault(c, set()).add(ident)
            if own.startswith("_") and c not in labelled:
                unnamed[c] = unnamed.get(c, 0) + 1
        if len(unnamed) > 1 and max(unnamed.values()) > 1:  # lines told apart by colour, some sharing one
            out.append(f"{where}: colours: {sum(unnamed.values())} unnamed lines in {len(unnamed)} colours")
        for marker, what in KEY.findall(ax.get_title()):
            drawn = any(ln.get_marker() == marker and _finite(ln) for ln in ax.get_lines()) \
                or (marker == "arrow" and bool(ax.patches)) or bool(_scatters(ax))  # a scatter's marker is not read back
            if not drawn:
                out.append(f"{where}: title: names {marker!r} for {what!r}, and none is drawn")
        leg = ax.get_legend()
        if leg is not None:
            for t in leg.get_texts():
                if not _drawn_inside(ax, t.get_text()):
                    out.append(f"{where}: visible: legend entry {t.get_text()!r} names nothing drawn inside the axes")
    for leg in fig.legends:
        for t in leg.get_texts():
            if not any(_drawn_inside(ax, t.get_text()) for ax in plots):
                out.append(f"{name}: visible: figure legend entry {t.get_text()!r} names nothing drawn inside the axes")
    for c, names in identity.items():
        if len(names) > 1:
            out.append(f"{name}: colours: {c} is used for {len(names)} different series: {sorted(names)[:6]}")
    return out


def _drawn_inside(ax: Any, label: str) -> bool:
    """Whether an artist labelled ``label`` in ``ax`` shows inside the axes' limits."""
    if _is_3d(ax):
        return any(a.get_label() == label for a in [*ax.get_lines(), *ax.collections])
    x0, x1 = sorted(ax.get_xlim())
    y0, y1 = sorted(ax.get_ylim())
    for ln in ax.get_lines():
        if ln.get_label() != label or not ln.get_visible():
            continue
        x, y = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
        if ln.get_transform() != ax.transData:
            return True  # a reference line spans the axes
        inside = np.isfinite(x) & np.isfinite(y) & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        has_marker = ln.get_marker() not in (None, "None", "", " ")
        has_line = ln.get_linestyle() not in ("None", "", " ")
        if has_marker and inside.any():
            return True
        if has_line and inside.sum() >= 2 and (np.ptp(x[inside]) > 0 or np.ptp(y[inside]) > 0):
            return True
    for c in ax.collections:
        if c.get_label() == label and c.get_visible():
            off = np.asarray(c.get_offsets(), float).reshape(-1, 2)
            if len(off) and ((off[:, 0] >= x0) & (off[:, 0] <= x1) & (off[:, 1] >= y0) & (off[:, 1] <= y1)).any():
                return True
            if not len(off) or not hasattr(c, "get_offsets"):
                return True
    for p in ax.patches:
        if p.get_label() == label:
            return True
    return False
