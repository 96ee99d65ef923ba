"""The explorer page: a Bokeh document per browser tab, and the server that serves it.

Imported only by ``dampedra explore`` (and by :class:`ExplorerServer` users); needs the
optional ``[explore]`` extra (Bokeh).

Every edit on the page (a drag of a player or of a velocity arrow's tip, a slider)
redraws at once at :data:`~dampedra.explore.DRAG_RESOLUTION` (while a drag is under
way too: the page sends the markers' positions during the drag, at most every 60 ms),
and once the state has stopped changing for a moment, again at
:data:`~dampedra.explore.FINE_RESOLUTION`. A state the library rejects, or a player
dropped onto the target, shows a message and keeps the last valid picture.
"""

from __future__ import annotations

import asyncio
import html
import json
import math
import os
import socket
import threading
import traceback
from typing import Any, Callable, Optional, cast

import numpy as np

try:
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.document import Document
    from bokeh.events import Pan, RangesUpdate
    from bokeh.layouts import column, row
    from bokeh.models import ColumnDataSource, CustomJS, PointDrawTool, Range1d
    from bokeh.models.annotations import Arrow, Legend, LegendItem
    from bokeh.models.annotations.arrows import VeeHead
    from bokeh.models.widgets import Button, Checkbox, Div, Select, Slider
    from bokeh.plotting import figure
    from bokeh.server.server import Server
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("dampedra explore needs bokeh: pip install 'dampedra[explore]'") from exc

from ..game import Game
from ..plot import COLORS
from ..reach import isochrone
from ..simulate import ROLE_STRATEGIES, simulate
from ..solve import Solution, caveat_text
from . import (
    DRAG_RESOLUTION,
    FINE_RESOLUTION,
    Frame,
    checked_game,
    compute_frame,
    default_extent,
    state_to_json,
)

__all__ = ["Explorer", "ExplorerServer", "ATTACKER_STRATEGIES", "DEFENDER_STRATEGIES"]

#: Strategies offered in the play drop-downs (see :mod:`dampedra.simulate`).
ATTACKER_STRATEGIES = ROLE_STRATEGIES["attacker"]
DEFENDER_STRATEGIES = ROLE_STRATEGIES["defender"]

#: The velocity arrow of a player ends at ``position + VELOCITY_SCALE * velocity`` (as in
#: :func:`dampedra.plot.region_map`).
VELOCITY_SCALE = 0.25
#: Milliseconds without a change before the fine map is drawn.
FINE_DELAY_MS = 300
#: Animation frames of a play, and milliseconds per frame.
PLAY_FRAMES = 120
PLAY_PERIOD_MS = 50

ATTACKER_COLOR = "#d62728"  # matplotlib's tab:red, the attacker in dampedra.plot
DEFENDER_COLOR = "#1f77b4"  # tab:blue, the defender
TARGET_COLOR = "#2ca02c"  # the paper's green target dot
CIRCLE = np.linspace(0.0, 2.0 * math.pi, 241)

STRATEGY_TEXT = {
    "target": "the target is in R_I: the attacker heads for it along its earliest safe Normal path, "
              "safe against any defender",
    "ADR": "both players at full thrust with constant headings to the terminal point, arriving together",
    "MRR": "the terminal point is in R_III: the defender at full thrust arrives when its disk leaves the "
           "point (t_D2), the attacker with reduced thrust u_hat at the same time",
}


def _hex(rgba: tuple) -> str:
    return "#%02x%02x%02x" % tuple(int(round(255 * c)) for c in rgba[:3])


def _circle(c: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    return c[0] + r * np.cos(CIRCLE), c[1] + r * np.sin(CIRCLE)


def _finite_lines(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The x and y columns of an ``(n, 2)`` polyline as contiguous arrays (sent to the page
    as binary buffers; NaN rows kept: Bokeh breaks lines at NaN)."""
    return np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])


def solution_html(sol: Solution, frame: Optional[Frame] = None) -> str:
    """The solution panel: outcome, strategy, value, terminal time, index pair,
    certificate and caveats in plain words, tied alternatives."""
    e = html.escape
    who = "Attacker wins" if sol.attacker_wins else "Defender wins"
    x, y = sol.terminal_point
    out = [f"<h3 style='margin:0 0 6px 0'>{who}</h3>", "<table style='font-size:13px'>"]

    def rowh(k: str, v: str) -> None:
        out.append(f"<tr><td style='padding-right:8px;vertical-align:top'><b>{e(k)}</b></td><td>{v}</td></tr>")

    rowh("strategy", f"{e(sol.strategy)}: {e(STRATEGY_TEXT.get(sol.strategy, ''))}")
    rowh("value", f"{sol.value:.6f} (distance from the terminal point to the target)")
    rowh("terminal point", f"({x:.6f}, {y:.6f})")
    rowh("terminal time", f"{sol.terminal_time:.6f}")
    rowh("index pair", f"{sol.index_pair} (attacker's, defender's reaching-time index)")
    rowh("thrusts", f"attacker {sol.attacker_thrust:.6g}, defender {sol.defender_thrust:.6g}")
    if frame is not None:
        rowh("tangencies", f"first external {frame.t_external:.6f}, T* {frame.t_star:.6f}")
    out.append("</table>")
    if sol.certified:
        out.append("<p style='color:#1a7f37;margin:6px 0'><b>Certified</b>: the paper's theory vouches for this "
                   "answer.</p>")
    else:
        out.append("<p style='color:#b35900;margin:6px 0'><b>Not certified</b>: the paper's theory does not "
                   "vouch for this answer:</p><ul style='margin:0'>")
        out += [f"<li>{e(caveat_text(sol, c))}</li>" for c in sol.caveats]
        out.append("</ul>")
    for a in sol.alternatives:
        ax, ay = a.terminal_point
        out.append(f"<p style='margin:4px 0'>tied terminal point ({ax:.6f}, {ay:.6f}), value {a.value:.6f}, "
                   f"t = {a.terminal_time:.6f}, {e(a.strategy)}, index pair {a.index_pair}</p>")
    if frame is not None:
        out += [f"<p style='color:#666'>{e(n)}</p>" for n in frame.notes]
    return "\n".join(out)


class Explorer:
    """The explorer of one browser tab, built into the Bokeh document ``doc``.

    Parameters
    ----------
    doc : bokeh.document.Document
    game : Game
        The initial state.
    export_dir : str
        Where "export" writes ``dampedra-state.json``, ``dampedra-solution.json`` and
        ``dampedra-map.png``.
    """

    def __init__(self, doc: Document, game: Game, export_dir: str = ".") -> None:
        self.doc = doc
        self.game = game
        self.export_dir = export_dir
        self.extent = default_extent(game)
        self.frame: Optional[Frame] = None
        self.resolution = 0
        self.updates = 0
        self._writing = False
        self._error_shown = False
        self._fine_cb: Any = None
        self._play_cb: Any = None
        self._play: Optional[dict] = None
        self._build()
        self.update(fine=True)

    # ------------------------------------------------------------------ layout

    def _build(self) -> None:
        g = self.game
        x0, x1, y0, y1 = self.extent
        side = 620
        w = x1 - x0
        h = y1 - y0
        p = figure(
            x_range=Range1d(start=x0, end=x1), y_range=Range1d(start=y0, end=y1),
            frame_width=side if w >= h else int(side * w / h),
            frame_height=side if h >= w else int(side * h / w), tools="pan,wheel_zoom,reset,save",
            name="map", title="dominance regions",
        )
        p.xaxis.axis_label = "x"
        p.yaxis.axis_label = "y"
        self.fig = p
        self.img_src = ColumnDataSource(dict(image=[], x=[], y=[], dw=[], dh=[]), name="image_source")
        p.image_rgba(image="image", x="x", y="y", dw="dw", dh="dh", source=self.img_src, name="regions")
        self.bi_src = ColumnDataSource(dict(xs=[], ys=[], color=[]))
        self.bii_src = ColumnDataSource(dict(xs=[], ys=[], color=[]))
        bi = p.multi_line("xs", "ys", color="color", line_width=1.5, source=self.bi_src)
        bii = p.multi_line("xs", "ys", color="color", line_width=1.5, line_dash="dashed", source=self.bii_src)
        self.l_src = ColumnDataSource(dict(xs=[], ys=[]))
        curve_l = p.multi_line("xs", "ys", color="black", line_width=2, source=self.l_src)
        self.iso_src = ColumnDataSource(dict(xs=[], ys=[], color=[]))
        iso = p.multi_line("xs", "ys", color="color", line_width=1.2, line_alpha=0.9, source=self.iso_src)
        # play: trails, isochrones of the current state, moving players and terminal point
        self.trail_src = ColumnDataSource(dict(xs=[], ys=[], color=[]))
        p.multi_line("xs", "ys", color="color", line_width=2, source=self.trail_src)
        self.play_iso_src = ColumnDataSource(dict(xs=[], ys=[], color=[]))
        p.multi_line("xs", "ys", color="color", line_width=1, line_dash="dotted", source=self.play_iso_src)
        self.play_src = ColumnDataSource(dict(x=[], y=[], marker=[], color=[]))
        p.scatter("x", "y", marker="marker", color="color", size=12, alpha=0.8, source=self.play_src)
        self.arrow_src = {k: ColumnDataSource(dict(x_start=[], y_start=[], x_end=[], y_end=[]))
                          for k in ("attacker", "defender")}
        for k, col in (("attacker", ATTACKER_COLOR), ("defender", DEFENDER_COLOR)):
            body: dict[str, Any] = {"line_color": col, "line_width": 2}  # the arrow's body line
            p.add_layout(Arrow(end=VeeHead(size=10, fill_color=col, line_color=col), source=self.arrow_src[k],
                               x_start="x_start", y_start="y_start", x_end="x_end", y_end="y_end", **body))
        self.target_src = ColumnDataSource(dict(x=[g.target[0]], y=[g.target[1]]))
        target = p.scatter("x", "y", marker="circle", size=12, color=TARGET_COLOR, source=self.target_src)
        self.term_src = ColumnDataSource(dict(x=[], y=[]))
        term = p.scatter("x", "y", marker="star", size=20, fill_color="black", line_color="white",
                         source=self.term_src)
        self.alt_src = ColumnDataSource(dict(x=[], y=[]))
        alt = p.scatter("x", "y", marker="star", size=18, fill_color=None, line_color="black", line_width=2,
                        source=self.alt_src)
        # draggable markers: the players, and the tips of their velocity arrows, each with
        # its own tool (a tip of a player at rest lies under the player's marker)
        self.players = ColumnDataSource(dict(
            x=[0.0, 0.0], y=[0.0, 0.0], marker=["triangle", "circle"], color=[ATTACKER_COLOR, DEFENDER_COLOR],
            role=["attacker", "defender"]), name="players")
        self.tips = ColumnDataSource(dict(x=[0.0, 0.0], y=[0.0, 0.0], color=[ATTACKER_COLOR, DEFENDER_COLOR],
                                          role=["attacker velocity", "defender velocity"]), name="tips")
        self._written: list = []
        self._write_handles(g)
        tr = p.scatter("x", "y", marker="circle", fill_color="white", line_color="color", size=11, line_width=2,
                       source=self.tips, name="tip_markers")
        pr = p.scatter("x", "y", marker="marker", fill_color="color", line_color="black", size=17, line_width=1.5,
                       source=self.players, name="player_markers")
        draw = PointDrawTool(renderers=[pr], add=False,  # type: ignore[list-item]
                             drag=True, description="drag the players (velocities stay)")
        draw_tips = PointDrawTool(renderers=[tr], add=False,  # type: ignore[list-item]
                                  drag=True, description="drag the tips of the velocity arrows")
        p.add_tools(draw, draw_tips)
        p.toolbar.active_drag = draw
        self._add_legend(dict(bi=bi, bii=bii, curve_l=curve_l, iso=iso, target=target, term=term, alt=alt,
                              players=pr, tips=tr))
        # positions during a drag (a tool sends its source only when the drag ends)
        self.live = ColumnDataSource(dict(x=[], y=[]), name="live")
        p.js_on_event(Pan, CustomJS(args=dict(players=self.players, tips=self.tips, live=self.live), code="""
            const now = Date.now();
            if (window._dampedra_live != null && now - window._dampedra_live < 60) { return; }
            window._dampedra_live = now;
            live.data = {x: [...players.data.x, ...tips.data.x], y: [...players.data.y, ...tips.data.y]};
        """))
        self.players.on_change("data", self._on(lambda: self._on_markers()))
        self.tips.on_change("data", self._on(lambda: self._on_markers()))
        p.on_event(RangesUpdate, lambda ev: self._guard(lambda: self._on_ranges(ev))())
        self.live.on_change("data", self._on(lambda: self._on_live()))

        def slider(title: str, start: float, end: float, value: float, step: float, name: str) -> Slider:
            s = Slider(title=title, start=start, end=end, value=value, step=step, name=name, width=300)
            s.on_change("value", self._on(lambda: self._on_slider()))
            return s

        top = max(5.0, 2.0 * g.defender.max_accel)
        self.ua = slider("u_A (attacker's thrust bound)", min(0.05, g.attacker.max_accel), top, g.attacker.max_accel,
                         0.01, "ua")
        self.ud = slider("u_D (defender's thrust bound)", 0.05, top, g.defender.max_accel, 0.01, "ud")
        self.mu = slider("mu (damping)", 0.0, max(5.0, 2.0 * g.damping), g.damping, 0.01, "mu")
        self.tx = slider("target x", min(x0, g.target[0]), max(x1, g.target[0]), g.target[0], 0.01, "target_x")
        self.ty = slider("target y", min(y0, g.target[1]), max(y1, g.target[1]), g.target[1], 0.01, "target_y")
        self.time = Slider(title="isochrone time t", start=0.0, end=1.0, value=0.5, step=0.001, name="time",
                           width=300)
        self.time.on_change("value", self._on(lambda: self._on_time()))
        self.follow = Checkbox(label="isochrones at the terminal time", active=True, name="follow")
        self.follow.on_change("active", self._on(lambda: self._on_time(follow_toggled=True)))
        self.solution = Div(text="", width=430, name="solution")
        self.message = Div(text="", width=430, name="message")
        self.status = Div(text="", width=430, name="status")
        self.attacker_strategy = Select(title="attacker's strategy", value="optimal",
                                        options=cast(Any, list(ATTACKER_STRATEGIES)), name="attacker_strategy",
                                        width=150)
        self.defender_strategy = Select(title="defender's strategy", value="optimal",
                                        options=cast(Any, list(DEFENDER_STRATEGIES)), name="defender_strategy",
                                        width=150)
        self.play_button = Button(label="play", button_type="success", name="play", width=90)
        self.play_button.on_click(self._guard(lambda: self.toggle_play()))
        self.export_button = Button(label="export", name="export", width=90)
        self.export_button.on_click(self._guard(lambda: self.export()))
        controls = column(
            self.solution, self.message,
            row(self.attacker_strategy, self.defender_strategy),
            row(self.play_button, self.export_button), self.status,
            self.ua, self.ud, self.mu, self.tx, self.ty, self.time, self.follow,
        )
        self.doc.add_root(row(p, controls, name="explorer"))
        self.doc.title = "dampedra explore"

    # ------------------------------------------------------------------ helpers

    def _guard(self, f: Callable[[], Any]) -> Callable[[], None]:
        """Wraps a callback: a programmatic write does not re-enter, and any error shows on
        the page instead of reaching the server."""

        def wrapped() -> None:
            if self._writing:
                return
            try:
                f()
            except Exception as exc:  # the server never dies on bad input
                traceback.print_exc()
                self.show_error(f"internal error: {type(exc).__name__}: {exc}")

        return wrapped

    def _add_legend(self, r: dict) -> None:
        """One legend, below the map (none of it over the map): the regions' colours,
        both players (their markers, velocity tips and isochrones, in their colours), the
        curves and the points. Entries of a renderer that draws both players
        take their player's row, so each shows its own colour and marker."""
        p = self.fig

        def swatch(rgba: tuple) -> Any:
            # a swatch for a colour of the region image: one point at NaN, drawn in the
            # legend (which skips renderers without data) and nowhere on the map
            r8, g8, b8 = (int(round(255 * c)) for c in rgba[:3])
            return p.scatter([math.nan], [math.nan], marker="square", size=12,
                             fill_color=f"#{r8:02x}{g8:02x}{b8:02x}", line_color="#555555")

        # the tied terminal points are often none: their entry shows their marker all the same
        tied = p.scatter([math.nan], [math.nan], marker="star", size=14, fill_color=None, line_color="black",
                         line_width=2)
        r["alt"].js_link("visible", tied, "visible")

        regions = [("R_I: the attacker arrives first, safely", "R_I"),
                   ("R_II: first, but may be captured earlier", "R_II"),
                   ("R_III: first, inside the defender's MRR", "R_III"),
                   ("ADR inside an MRR", "overlap"), ("multiple reachable region", "MRR")]
        items = [LegendItem(label=label, renderers=[swatch(COLORS[key])]) for label, key in regions]
        items += [
            LegendItem(label="attacker (drag it)", renderers=[r["players"]], index=0),
            LegendItem(label="attacker's velocity tip", renderers=[r["tips"]], index=0),
            LegendItem(label="attacker's isochrone", renderers=[r["iso"]], index=0),
            LegendItem(label="defender (drag it)", renderers=[r["players"]], index=1),
            LegendItem(label="defender's velocity tip", renderers=[r["tips"]], index=1),
            LegendItem(label="defender's isochrone", renderers=[r["iso"]], index=1),
            LegendItem(label="MRR boundary B_I", renderers=[r["bi"]]),
            LegendItem(label="MRR boundary B_II", renderers=[r["bii"]]),
            LegendItem(label="curve L", renderers=[r["curve_l"]]),
            LegendItem(label="target", renderers=[r["target"]]),
            LegendItem(label="terminal point", renderers=[r["term"]]),
            LegendItem(label="tied terminal point", renderers=[r["alt"], tied]),  # type: ignore[list-item]
        ]
        legend = Legend(items=items, location="top_left", name="legend", label_text_font_size="9pt",
                        glyph_width=16, spacing=1, ncols=3, click_policy="hide", margin=4)
        p.add_layout(legend, "below")

    def _on(self, f: Callable[[], Any]) -> Callable[[str, Any, Any], None]:
        """:meth:`_guard` with the ``(attr, old, new)`` signature of ``on_change``."""
        g = self._guard(f)

        def changed(attr: str, old: Any, new: Any) -> None:
            g()

        return changed

    def _write(self, f: Callable[[], None]) -> None:
        self._writing = True
        try:
            f()
        finally:
            self._writing = False

    def _write_handles(self, g: Game) -> None:
        a, d = g.attacker, g.defender
        xs = [a.position[0], d.position[0], a.position[0] + VELOCITY_SCALE * a.velocity[0],
              d.position[0] + VELOCITY_SCALE * d.velocity[0]]
        ys = [a.position[1], d.position[1], a.position[1] + VELOCITY_SCALE * a.velocity[1],
              d.position[1] + VELOCITY_SCALE * d.velocity[1]]
        for src, i in ((self.players, 0), (self.tips, 2)):
            data = dict(src.data)
            data["x"], data["y"] = xs[i:i + 2], ys[i:i + 2]
            src.data = data
        self._written = list(zip(xs, ys))

    def _markers(self) -> tuple[list, list]:
        """x and y of the four markers: attacker, defender, then their arrow tips."""
        p, t = self.players.data, self.tips.data
        return [*p["x"], *t["x"]], [*p["y"], *t["y"]]

    def show_error(self, text: str) -> None:
        """Shows ``text`` as the page's error message (the picture stays as it is)."""
        self.message.text = f"<div style='color:#b00020;font-weight:bold'>&#9888; {html.escape(text)}</div>"
        self._error_shown = True

    def show_info(self, text: str) -> None:
        """Shows ``text`` as a note (e.g. the files written by export)."""
        self.message.text = f"<div style='color:#1a5e20'>{html.escape(text)}</div>"
        self._error_shown = False

    # ------------------------------------------------------------------ state from the page

    def _page_game(self, xs: list, ys: list) -> Game:
        """The state shown on the page: the four markers (players, then their arrow tips)
        and the sliders; a ``ValueError`` in words when it is not a valid state. A player
        whose tip was not moved keeps its velocity (the tip follows the player)."""
        old = self.game
        players = []
        for i, p in enumerate((old.attacker, old.defender)):
            pos = (float(xs[i]), float(ys[i]))
            tip = (float(xs[2 + i]), float(ys[2 + i]))
            if tip == self._written[2 + i]:
                vel = p.velocity
            else:
                vel = ((tip[0] - pos[0]) / VELOCITY_SCALE, (tip[1] - pos[1]) / VELOCITY_SCALE)
            players.append((pos, vel))
        ua, ud = float(self.ua.value), float(self.ud.value)
        return checked_game(
            (players[0][0], players[0][1], ua), (players[1][0], players[1][1], ud), float(self.mu.value),
            (float(self.tx.value), float(self.ty.value)), self.extent,
        )

    def _apply(self, xs: list, ys: list) -> bool:
        """Takes the page's state: redraws (coarse now, fine later) when it changed, shows
        the message and keeps the picture when it is invalid. A running play stops when
        the state changes."""
        if len(xs) != 4 or len(ys) != 4:
            return False
        try:
            game = self._page_game(xs, ys)
        except ValueError as exc:
            self.stop_play(clear=True)
            self.show_error(str(exc))
            return False
        if game == self.game and self.frame is not None and self.frame.game == game:
            if self._error_shown:  # back to the state on the picture
                self.message.text = ""
                self._error_shown = False
            return True  # nothing changed (e.g. the end of a drag already drawn, a pan of the view)
        self.stop_play(clear=True)
        self.update(fine=False, game=game)
        self._schedule_fine()
        return True

    def _on_markers(self) -> None:
        """A drag ended (the tool sent the markers): redraw, and put the tips at the ends
        of the velocity arrows."""
        if self._apply(*self._markers()):
            self._write(lambda: self._write_handles(self.game))

    def _on_live(self) -> None:
        d = self.live.data
        self._apply(list(d["x"]), list(d["y"]))

    def _on_slider(self) -> None:
        self._apply(*self._markers())

    def _on_time(self, follow_toggled: bool = False) -> None:
        if not follow_toggled:
            self._write(lambda: setattr(self.follow, "active", False))
        self._draw_isochrones()

    def _on_ranges(self, ev: Any) -> None:
        """Zoom or pan of the view: the map follows it (at the fine resolution)."""
        try:
            ext = (float(ev.x0), float(ev.x1), float(ev.y0), float(ev.y1))
        except (TypeError, ValueError):
            return
        if not all(math.isfinite(v) for v in ext) or not (ext[0] < ext[1] and ext[2] < ext[3]):
            return
        if np.allclose(ext, self.extent, rtol=0.0, atol=1e-9 * max(ext[1] - ext[0], ext[3] - ext[2])):
            return
        self.extent = ext
        self.resolution = 0
        self._schedule_fine()

    def _schedule_fine(self) -> None:
        if self._fine_cb is not None:
            try:
                self.doc.remove_timeout_callback(self._fine_cb)
            except ValueError:
                pass
        self._fine_cb = self.doc.add_timeout_callback(self._guard(self._fine), FINE_DELAY_MS)

    def _fine(self) -> None:
        self._fine_cb = None
        if self.resolution != FINE_RESOLUTION:
            self.update(fine=True)

    # ------------------------------------------------------------------ drawing

    def update(self, fine: bool = False, game: Optional[Game] = None) -> Frame:
        """Recomputes and redraws the page (map, solution, curves) for ``game``, which
        becomes :attr:`game` once it is drawn (default: the current :attr:`game`)."""
        g = self.game if game is None else game
        res = FINE_RESOLUTION if fine else DRAG_RESOLUTION
        iso_time = None if self.follow.active else float(self.time.value)
        frame = compute_frame(g, self.extent, res, iso_time)
        self.game, self.frame, self.resolution = g, frame, res
        self.updates += 1
        self._write(lambda: self._draw(frame))
        return frame

    def _draw(self, f: Frame) -> None:
        x0, x1, y0, y1 = f.map.extent
        self.img_src.data = dict(image=[f.image], x=[x0], y=[y0], dw=[x1 - x0], dh=[y1 - y0])
        bi: dict = dict(xs=[], ys=[], color=[])
        bii: dict = dict(xs=[], ys=[], color=[])
        for who, col in (("attacker", ATTACKER_COLOR), ("defender", DEFENDER_COLOR)):
            b = f.mrr[who]
            if b is None:
                continue
            for k in range(2):
                for src, arr in ((bi, b.b_i[k]), (bii, b.b_ii[k])):
                    xs, ys = _finite_lines(arr)
                    src["xs"].append(xs)
                    src["ys"].append(ys)
                    src["color"].append(col)
        self.bi_src.data, self.bii_src.data = bi, bii
        if f.l_curve is not None:
            lines = [_finite_lines(f.l_curve.points[k]) for k in range(2)]
            self.l_src.data = dict(xs=[x for x, _ in lines], ys=[y for _, y in lines])
        else:
            self.l_src.data = dict(xs=[], ys=[])
        s = f.solution
        self.term_src.data = dict(x=[s.terminal_point[0]], y=[s.terminal_point[1]])
        self.alt_src.data = dict(x=[a.terminal_point[0] for a in s.alternatives],
                                 y=[a.terminal_point[1] for a in s.alternatives])
        self.target_src.data = dict(x=[f.game.target[0]], y=[f.game.target[1]])
        for who, p in (("attacker", f.game.attacker), ("defender", f.game.defender)):
            self.arrow_src[who].data = dict(
                x_start=[p.position[0]], y_start=[p.position[1]],
                x_end=[p.position[0] + VELOCITY_SCALE * p.velocity[0]],
                y_end=[p.position[1] + VELOCITY_SCALE * p.velocity[1]],
            )
        self.time.end = max(1.5 * f.t_star, f.iso_time, 1e-3)
        self.time.value = f.iso_time
        self._set_iso(f.iso_centers, f.iso_radii)
        self.solution.text = solution_html(s, f)
        self.message.text = ""
        self._error_shown = False
        cast(Any, self.fig.title).text = (f"dominance regions ({f.map.shape[1]} x {f.map.shape[0]} cells; "
                                          "yellow R_I/R_II, pink R_III, orange ADR in MRR)")

    def _set_iso(self, centers: np.ndarray, radii: np.ndarray) -> None:
        xs, ys = [], []
        for c, r in zip(centers, radii):
            x, y = _circle(c, float(r))
            xs.append(x)
            ys.append(y)
        self.iso_src.data = dict(xs=xs, ys=ys, color=[ATTACKER_COLOR, DEFENDER_COLOR])

    def _draw_isochrones(self) -> None:
        g = self.game
        if self.follow.active and self.frame is not None:
            sol = self.frame.solution
            t = sol.terminal_time if sol.terminal_time > 0 else self.frame.t_star
            self._write(lambda: setattr(self.time, "value", t))
        else:
            t = float(self.time.value)
        centers = np.empty((2, 2))
        radii = np.empty(2)
        for i, p in enumerate((g.attacker, g.defender)):
            c, r = isochrone(p, g.damping, max(0.0, t))
            centers[i], radii[i] = c, r
        self._write(lambda: self._set_iso(centers, radii))

    # ------------------------------------------------------------------ play

    def prepare_play(self) -> dict:
        """Simulates the current state with the chosen strategies and the animation frames:
        both players, and each frame's re-solved terminal point with the isochrones of
        that frame's state at its terminal time (the paper's moving terminal point)."""
        g = self.game
        ts = g.first_internal_tangency()
        t_max = min(20.0, 2.0 * ts + 1.0)
        sim = simulate(g, self.attacker_strategy.value, self.defender_strategy.value, t_max=t_max)
        n = len(sim.times)
        idx = np.unique(np.linspace(0, n - 1, min(n, PLAY_FRAMES)).round().astype(int))
        frames = []
        from ..game import Player

        for i in idx:
            a = Player(tuple(sim.attacker_positions[i]), tuple(sim.attacker_velocities[i]), g.attacker.max_accel)
            d = Player(tuple(sim.defender_positions[i]), tuple(sim.defender_velocities[i]), g.defender.max_accel)
            term, iso = None, None
            if i < n - 1 and math.dist(a.position, d.position) > 0 and math.dist(a.position, g.target) > 0:
                try:
                    gi = Game(a, d, g.damping, g.target)
                    sol = gi.solve()
                    term = sol.terminal_point
                    tt = sol.terminal_time if sol.terminal_time > 0 else gi.first_internal_tangency()
                    iso = [(isochrone(p, g.damping, tt)) for p in (a, d)]
                except ValueError:
                    pass
            frames.append(dict(i=int(i), t=float(sim.times[i]), term=term, iso=iso))
        return dict(sim=sim, frames=frames, k=0)

    def toggle_play(self) -> None:
        """"play" starts the animation (or stops a running one)."""
        if self._play_cb is not None:
            self.stop_play(clear=False)
            return
        try:
            self._play = self.prepare_play()
        except (ValueError, TypeError) as exc:
            self.show_error(f"play: {exc}")
            return
        self.play_button.label = "stop"
        self._play_step()
        self._play_cb = self.doc.add_periodic_callback(self._guard(self._play_step), PLAY_PERIOD_MS)

    def stop_play(self, clear: bool) -> None:
        if self._play_cb is not None:
            try:
                self.doc.remove_periodic_callback(self._play_cb)
            except ValueError:
                pass
            self._play_cb = None
        self.play_button.label = "play"
        if clear and self._play is not None:
            self._play = None
            for src in (self.trail_src, self.play_iso_src):
                src.data = dict(xs=[], ys=[], color=[])
            self.play_src.data = dict(x=[], y=[], marker=[], color=[])
            self.status.text = ""

    def _play_step(self) -> None:
        pl = self._play
        if pl is None:
            return
        sim, frames = pl["sim"], pl["frames"]
        k = pl["k"]
        fr = frames[k]
        i = fr["i"]
        xa, xd = sim.attacker_positions[: i + 1], sim.defender_positions[: i + 1]
        (ax_, ay_), (dx_, dy_) = _finite_lines(xa), _finite_lines(xd)
        self.trail_src.data = dict(xs=[ax_, dx_], ys=[ay_, dy_],
                                   color=[ATTACKER_COLOR, DEFENDER_COLOR])
        pts = dict(x=[xa[-1, 0], xd[-1, 0]], y=[xa[-1, 1], xd[-1, 1]], marker=["triangle", "circle"],
                   color=[ATTACKER_COLOR, DEFENDER_COLOR])
        xs, ys, cs = [], [], []
        if fr["iso"] is not None:
            for (c, r), col in zip(fr["iso"], (ATTACKER_COLOR, DEFENDER_COLOR)):
                x, y = _circle(np.asarray(c), float(r))
                xs.append(x)
                ys.append(y)
                cs.append(col)
        if fr["term"] is not None:
            pts["x"].append(fr["term"][0])
            pts["y"].append(fr["term"][1])
            pts["marker"].append("star")
            pts["color"].append("#555555")
        self.play_iso_src.data = dict(xs=xs, ys=ys, color=cs)
        self.play_src.data = pts
        last = k == len(frames) - 1
        end = f"; {sim.ending.replace('_', ' ')} at t = {sim.end_time:.4f}" if last else ""
        self.status.text = (f"play ({html.escape(self.attacker_strategy.value)} vs "
                            f"{html.escape(self.defender_strategy.value)}): t = {fr['t']:.4f}, "
                            f"frame {k + 1} of {len(frames)}{end}")
        if last:
            self.stop_play(clear=False)
        else:
            pl["k"] = k + 1

    # ------------------------------------------------------------------ export

    def export(self) -> list[str]:
        """Writes the state (JSON state format), the solution (JSON, with its state under
        ``"game"``) and the figure (PNG, at the fine resolution) to :attr:`export_dir`.
        Returns the paths written."""
        g = self.game
        sol = g.solve()
        paths = []
        p_state = os.path.join(self.export_dir, "dampedra-state.json")
        with open(p_state, "w", encoding="utf-8") as f:
            json.dump(state_to_json(g), f, indent=2)
        paths.append(p_state)
        p_sol = os.path.join(self.export_dir, "dampedra-solution.json")
        with open(p_sol, "w", encoding="utf-8") as f:
            json.dump({"game": state_to_json(g), "solution": sol.to_dict()}, f, indent=2)
        paths.append(p_sol)
        note = ""
        try:
            from ..plot import require_pyplot

            plt = require_pyplot()
            from ..regions import region_map

            from . import grid_shape

            m = region_map(g, self.extent, grid_shape(self.extent, FINE_RESOLUTION), progress=False)
            who = "attacker wins" if sol.attacker_wins else "defender wins"
            iso = [self.frame.iso_time] if self.frame is not None and self.frame.game == g else None
            ax = m.plot(title=f"{who}: {sol.strategy}, value {sol.value:.6f}, t = {sol.terminal_time:.6f}",
                        isochrone_times=iso)
            p_png = os.path.join(self.export_dir, "dampedra-map.png")
            ax.figure.savefig(p_png, dpi=150, bbox_inches="tight")
            plt.close(ax.figure)
            paths.append(p_png)
        except ImportError as exc:
            note = f" (no PNG: {exc})"
        self.show_info("exported " + ", ".join(paths) + note)
        return paths


class ExplorerServer:
    """A Bokeh server with the explorer at ``/`` (one :class:`Explorer` per tab).

    Parameters
    ----------
    game : Game
        The initial state of every new tab.
    port : int
        0 picks a free port.
    host : str
        Listening address (default 127.0.0.1: this machine only).
    export_dir : str
    io_loop : tornado.ioloop.IOLoop, optional
        The loop to run on (default: the current thread's).
    """

    def __init__(self, game: Game, port: int = 5006, host: str = "127.0.0.1", export_dir: str = ".",
                 io_loop: Any = None) -> None:
        self.game = game
        self.export_dir = export_dir
        self.host = host
        if port == 0:
            with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
                s.bind((host, 0))
                port = s.getsockname()[1]
        origins = [f"{host}:{port}"]
        if host in ("127.0.0.1", "localhost", "::1"):
            origins += [f"localhost:{port}", f"127.0.0.1:{port}"]
        elif host in ("0.0.0.0", "::", ""):  # every interface, asked for explicitly
            origins = [f"*:{port}"]
        self.origins = sorted(set(origins))
        self.explorers: list[Explorer] = []
        app = Application(FunctionHandler(self._make_doc))
        self.server = Server({"/": app}, port=port, address=host, allow_websocket_origin=self.origins,
                             io_loop=io_loop)
        self.port = int(self.server.port or port)

    @property
    def url(self) -> str:
        h = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{h}:{self.port}/"

    def _make_doc(self, doc: Document) -> None:
        ex = Explorer(doc, self.game, self.export_dir)
        self.explorers.append(ex)

        def closed(context: Any) -> None:  # a tab closed: forget its explorer
            if ex in self.explorers:
                self.explorers.remove(ex)

        doc.on_session_destroyed(closed)

    def run(self, open_browser: bool = True) -> None:
        """Serves until Ctrl-C (or :meth:`stop` from another thread)."""
        self.server.start()
        if open_browser:
            self.server.io_loop.add_callback(self.server.show, "/")
        try:
            self.server.io_loop.start()
        except KeyboardInterrupt:
            print("\nstopped", flush=True)
        finally:
            self.server.stop()

    def stop(self) -> None:
        """Stops a server running in another thread (see :meth:`start_in_thread`)."""
        loop = self.server.io_loop
        loop.add_callback(loop.stop)

    @classmethod
    def start_in_thread(cls, game: Game, **kwargs: Any) -> "ExplorerServer":
        """Starts a server on its own event loop in a daemon thread and returns it once it
        listens (for tests and notebooks); :meth:`stop` ends it."""
        ready = threading.Event()
        box: dict = {}

        def main() -> None:
            asyncio.set_event_loop(asyncio.new_event_loop())
            try:
                srv = cls(game, **kwargs)
                srv.server.start()
            except BaseException as exc:  # reported to the caller
                box["error"] = exc
                ready.set()
                return
            box["server"] = srv
            ready.set()
            try:
                srv.server.io_loop.start()
            finally:
                srv.server.stop()
                srv.server.io_loop.close()

        th = threading.Thread(target=main, name="dampedra-explore", daemon=True)
        th.start()
        ready.wait(60)
        if "error" in box:
            raise box["error"]
        if "server" not in box:
            raise RuntimeError("the explorer server did not start within 60 s")
        srv = box["server"]
        srv.thread = th
        return srv
