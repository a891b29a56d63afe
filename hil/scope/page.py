"""The scope's page: one Bokeh document per browser tab, fed from the shared ScopeState.

Per axis the reference and the inertial angle, the error (mrad) and the residual zoomed,
commanded (dashed) and applied (solid) torque with the controller's limits, the events
(safe-state entries, faults, re-enables, rejected frames) as marks on the time axis, the
hull motion and the tick-start lateness against the deadline (one period). All time plots
share one x axis. "last N s" streams only the new rows into the page
(``ColumnDataSource.stream`` with a rollover of the window); "whole run" shows the run's
envelope (hil.scope.state.Envelope), refreshed every few seconds while the run goes on.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, row
from bokeh.models import (
    ColumnDataSource,
    CustomJSTickFormatter,
    DataRange1d,
    Div,
    FactorRange,
    HoverTool,
    RadioButtonGroup,
    Range1d,
    Span,
)
from bokeh.plotting import figure

from hil.scope.limits import torque_limits_nm
from hil.scope.state import MAX_EVENTS, ScopeState

UPDATE_MS = 400  # a page's streaming period
WHOLE_REFRESH_S = 3.0  # the whole-run view's refresh while the run goes on
AXES = (("az", "azimuth"), ("el", "elevation"))
SOURCE_NAME = "signals"  # the ColumnDataSource the data endpoint reads
PLOTTED = ("t_s", "tick", "ref_az_rad", "ref_el_rad", "theta_az_rad", "theta_el_rad",
           "err_az_rad", "err_el_rad", "tau_cmd_az_nm", "tau_cmd_el_nm", "tau_applied_az_nm",
           "tau_applied_el_nm", "hull_yaw_rad", "hull_pitch_rad", "tick_late_us")
EVENT_KINDS = ("safe_state", "fault", "reenable", "rejected", "no_dsp", "crash",
               "send_error", "recv_error")
MODES = ("last", "whole")


def page_columns(state: ScopeState, values: np.ndarray) -> dict[str, Any]:
    """The columns the page draws, as the file has them (rad, N*m, us: the axes show mrad
    and kN*m through their tick labels, so no scaled copy is sent to the browser); a
    column the file lacks is NaN, so the page's glyphs always find theirs."""
    have = {name: i for i, name in enumerate(state.columns)}
    return {name: values[:, have[name]] if name in have else np.full(len(values), np.nan)
            for name in PLOTTED}


def _scaled_ticks(factor: float) -> CustomJSTickFormatter:
    return CustomJSTickFormatter(
        args={"k": factor}, code="return Number((tick * k).toPrecision(6)).toString();")


def _time_figure(title: str, y_label: str, x_range: DataRange1d, height: int = 190,
                 y_range: Any = None, y_scale: float = 1.0) -> Any:
    kw: dict[str, Any] = {"y_range": y_range} if y_range is not None else {}
    fig = figure(title=title, height=height, sizing_mode="stretch_width", x_range=x_range,
                 x_axis_label="t [s]", y_axis_label=y_label, tools="xpan,xwheel_zoom,reset,save",
                 **kw)
    fig.toolbar.logo = None
    if y_scale != 1.0:
        fig.yaxis.formatter = _scaled_ticks(y_scale)
    return fig


class Page:
    """One browser tab's document and its streaming cursor."""

    def __init__(self, doc: Document, state: ScopeState) -> None:
        self.doc = doc
        self.state = state
        self.mode = "last"
        self.cursor = 0
        self._whole_at_s = -math.inf
        self._clock_s = 0.0
        # every column from the start: a page opened before the first row (hil loop --scope
        # and a browser already open) must not have glyphs without their columns (Bokeh's
        # E-1001 on the run's console)
        self.source = ColumnDataSource(name=SOURCE_NAME, data={name: [] for name in PLOTTED})
        self.events = ColumnDataSource(name="events",
                                       data={"t_s": [], "kind": [], "detail": []})
        self._events_shown = 0
        self.header = Div(text="", sizing_mode="stretch_width")
        self.choice = RadioButtonGroup(name="mode",
                                       labels=[f"last {state.window_s:g} s", "whole run"],
                                       active=0)
        self.choice.on_change("active", self._on_mode)
        self.residual_ranges: dict[str, Range1d] = {}
        self.limit_spans: list[tuple[str, int, Span]] = []
        self.torque_figures: dict[str, Any] = {}
        self.deadline = Span(dimension="width", location=float("nan"), line_color="red",
                             line_dash="dashed")
        self._limits_known = False
        doc.add_root(column(row(self.header, self.choice, sizing_mode="stretch_width"),
                            self._figures(), sizing_mode="stretch_width"))
        doc.title = f"hil scope: {state.run_dir.name}"
        self.update()
        doc.add_periodic_callback(self.update, UPDATE_MS)

    # ------------------------------------------------------------------------ layout
    def _figures(self) -> Any:
        x = DataRange1d(range_padding=0.0)
        src = self.source
        grid = []
        for axis, label in AXES:
            ang = _time_figure(f"{label}: reference (dashed) and inertial angle", "[mrad]", x,
                               y_scale=1e3)
            ang.line("t_s", f"ref_{axis}_rad", source=src, line_dash="dashed",
                     color="black", legend_label="reference")
            ang.line("t_s", f"theta_{axis}_rad", source=src, color="navy",
                     legend_label="inertial")
            err = _time_figure(f"{label}: error", "[mrad]", x, y_scale=1e3)
            err.line("t_s", f"err_{axis}_rad", source=src, color="firebrick")
            self.residual_ranges[axis] = Range1d(-1e-3, 1e-3)
            res = _time_figure(f"{label}: residual (zoomed)", "[mrad]", x,
                               y_range=self.residual_ranges[axis], y_scale=1e3)
            res.line("t_s", f"err_{axis}_rad", source=src, color="firebrick")
            tau = _time_figure(f"{label}: torque, commanded (dashed) and applied", "[kN*m]", x,
                               y_scale=1e-3)
            tau.line("t_s", f"tau_cmd_{axis}_nm", source=src, line_dash="dashed",
                     color="darkorange", legend_label="commanded")
            tau.line("t_s", f"tau_applied_{axis}_nm", source=src, color="darkgreen",
                     legend_label="applied")
            self.torque_figures[axis] = tau
            for sign in (1, -1):
                span = Span(dimension="width", location=float("nan"), line_color="grey",
                            line_dash="dotted", line_width=2)
                tau.add_layout(span)
                self.limit_spans.append((axis, sign, span))
            for fig in (ang, tau):
                fig.legend.location = "top_left"
                fig.legend.background_fill_alpha = 0.5
            grid.append(column(ang, err, res, tau, sizing_mode="stretch_width"))
        marks = _time_figure("events: safe state, faults, rejected frames", "", x, height=170,
                             y_range=FactorRange(factors=list(EVENT_KINDS)))
        marks.scatter("t_s", "kind", source=self.events, size=9, marker="triangle",
                      color="crimson")
        marks.add_tools(HoverTool(tooltips=[("t", "@t_s{0.000} s"), ("", "@kind: @detail")]))
        hull = _time_figure("hull motion: yaw and pitch", "[mrad]", x, y_scale=1e3)
        hull.line("t_s", "hull_yaw_rad", source=src, color="purple", legend_label="yaw")
        hull.line("t_s", "hull_pitch_rad", source=src, color="teal", legend_label="pitch")
        late = _time_figure("loop: tick start - deadline (dashed: one period)", "[ms]", x,
                            y_scale=1e-3)
        lateness = late.line("t_s", "tick_late_us", source=src, color="black")
        # the time axis spans the signals shown (the window or the whole run), not the
        # events, which go back to the start of the run
        x.renderers = [lateness]
        late.add_layout(self.deadline)
        return column(row(*grid, sizing_mode="stretch_width"), marks, hull, late,
                      sizing_mode="stretch_width")

    # ------------------------------------------------------------------------ updates
    def _on_mode(self, _attr: str, _old: int, new: int) -> None:
        self.mode = MODES[new]
        self._whole_at_s = -math.inf
        self.cursor = -1  # the next update sets the data anew
        self.update()

    def update(self) -> None:
        """Stream what the page has not shown yet (called every UPDATE_MS)."""
        state = self.state
        self._clock_s += UPDATE_MS / 1e3
        if not state.columns:  # no rows yet: the marks and the header still show
            self._events()
            self._header()
            return
        if self.mode == "whole":
            self._update_whole()
        else:
            rows, contiguous = state.rows_since(self.cursor)
            if not contiguous or self.cursor <= 0:
                self.source.data = page_columns(state, state.window)
            elif len(rows):
                self.source.stream(page_columns(state, rows), rollover=state.window_rows or None)
            self.cursor = state.rows_total
            self._zoom(state.window)
        self._events()
        self._limits()
        self._header()

    def _update_whole(self) -> None:
        state = self.state
        due = self._clock_s - self._whole_at_s >= WHOLE_REFRESH_S
        if self.cursor == state.rows_total or not due or state.envelope is None:
            return
        _t, values = state.envelope.trace()
        self.source.data = page_columns(state, values)
        self.cursor = state.rows_total
        self._whole_at_s = self._clock_s
        self._zoom(values)

    def _zoom(self, values: np.ndarray) -> None:
        """The residual panels' y range: the median of the shown error +- 8 median absolute
        deviations, so the step's transient (a small share of the rows) does not squash the
        residual; the transient goes off the panel, the error panel above shows it whole."""
        for axis, _ in AXES:
            name = f"err_{axis}_rad"
            if name not in self.state.columns or not len(values):
                continue
            err = values[:, self.state.columns.index(name)]
            err = err[np.isfinite(err)]
            if not err.size:
                continue
            mid = float(np.median(err))
            half = 8.0 * float(np.median(np.abs(err - mid))) + 1e-6  # at least 1 urad
            rng = self.residual_ranges[axis]
            rng.start, rng.end = mid - half, mid + half

    def _events(self) -> None:
        """Stream the events the page has not shown (all of them anew if it fell behind)."""
        st = self.state
        new = st.events_total - self._events_shown
        if new <= 0:
            return
        behind = new > len(st.events)
        shown = [e for e in (st.events if behind else st.events[-new:])
                 if e["kind"] in EVENT_KINDS]
        data = {"t_s": [e["t_s"] for e in shown], "kind": [e["kind"] for e in shown],
                "detail": [e["detail"][:120] for e in shown]}
        if behind:
            self.events.data = data
        elif shown:
            self.events.stream(data, rollover=MAX_EVENTS)
        self._events_shown = st.events_total

    def _limits(self) -> None:
        state = self.state
        if not math.isnan(state.rate_hz):
            self.deadline.location = 1e6 / state.rate_hz
        if self._limits_known:
            return
        limits = torque_limits_nm(state.source.summary)
        if limits is None:
            return
        for axis, sign, span in self.limit_spans:
            span.location = sign * limits[0 if axis == "az" else 1]
        for i, fig in enumerate(self.torque_figures.values()):
            fig.title.text += f" (dotted: the controller's limit +-{limits[i] / 1e3:.4g} kN*m)"
        self._limits_known = True

    def _header(self) -> None:
        st = self.state
        src = st.source
        loop = src.summary.get("loop") or {}
        status = src.ended or "running (no summary yet)"
        bits = [f"<b>{st.run_dir}</b>", f"run: {status}", f"rows read: {st.rows_total}"]
        if not math.isnan(st.rate_hz):
            bits.append(f"{st.rate_hz:g} Hz, t = {st.rows_total / st.rate_hz:.1f} s")
        if "overruns" in loop:
            bits.append(f"overruns: {loop['overruns']}")
        bits.append(f"events: {len(src.events)}")
        if src.bad_lines:
            bits.append(f"unreadable lines skipped: {src.bad_lines}")
        if self.mode == "whole" and st.envelope is not None and st.envelope.bucket_rows > 1:
            bits.append(f"whole run: min/max per {st.envelope.bucket_rows} rows")
        if src.note:
            bits.append(f"<i>{src.note}</i>")
        self.header.text = " &middot; ".join(bits)
