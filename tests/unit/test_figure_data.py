"""What the figures of ``quad-vtol plot`` draw (quad_vtol.viz.plots and .overlays): the
series, windows, bands and shaded intervals, read back from the Figure objects of hand-made
run logs whose values are known (no flight, no PNG)."""

from __future__ import annotations

import json

import matplotlib.colors as mcolors
import numpy as np
import pytest

from quad_vtol.log import RunLog
from quad_vtol.viz import overlays, plots

N = 1000                      # samples, 1 kHz: t = k / 1000 s
T = np.arange(N) / 1000.0
#: Gusts of the default log: (1, 1, 0) N on samples 100..299, a vertical 2 N one on
#: 500..599, and (0.5, 0, 0) N from sample 900 to the end.
GUSTS = (((100, 300), (1.0, 1.0, 0.0)), ((500, 600), (0.0, 0.0, 2.0)),
         ((900, N), (0.5, 0.0, 0.0)))


def _toml(**controller) -> str:
    lines = ["name = 'hand'", "[controller]"]
    lines += [f"{key} = {json.dumps(value)}" for key, value in controller.items()]
    return "\n".join(lines) + "\n"


def make_log(n: int = N, gusts=GUSTS, *, z0: float = 0.14, scale: float = 1.0,
             controller: dict | None = None, metadata: dict | None = None,
             toml: str | None = None) -> RunLog:
    """A log of ``n`` periods: state x = t, y = -t, z = z0 + 0.1 t, phi = theta = psi = 3 rad
    against desired -3 rad (raw error 6, wrapped 6 - 2 pi); reference x = 0, y = 0,
    z = 0.1 t; rotor i commands i + 1 and i - 1 alternately (window mean i) and applies 0.5 i;
    the mixer saturated on samples 200..399; ``scale`` multiplies the state's x and y."""
    t = np.arange(n) / 1000.0
    ns = np.arange(n, dtype=np.int64) * 1_000_000
    state = {"log_time_ns": ns, "t": t, "x": scale * t, "y": -scale * t, "z": z0 + 0.1 * t,
             **{a: np.full(n, 3.0) for a in plots.AXES}}
    reference = {"log_time_ns": ns, "x": np.zeros(n), "y": np.zeros(n), "z": 0.1 * t}
    chatter = np.where(np.arange(n) % 2, -1.0, 1.0)
    control = {"log_time_ns": ns, **{f"{a}_d": np.full(n, -3.0) for a in plots.AXES},
               "saturated": (np.arange(n) >= 200) & (np.arange(n) < 400)}
    for i in range(1, 5):
        control[f"f{i}"] = i + chatter
        control[f"f{i}_applied"] = np.full(n, 0.5 * i)
    force = np.zeros((n, 3))
    for (a, b), f in gusts:
        force[a:b] = f
    disturbance = {"log_time_ns": ns, "fx": force[:, 0], "fy": force[:, 1],
                   "fz": force[:, 2]}
    topics = {"/quad/state": state, "/quad/reference": reference, "/quad/control": control,
              "/quad/disturbance": disturbance}
    if controller is not None:
        topics.update(controller)
    record = {"name": "hand", "toml": toml if toml is not None else _toml(kind="pid")}
    return RunLog(topics=topics, summary=None, metadata=metadata or {"scenario": record},
                  complete=True)


def _lines(ax, label: str):
    return [line for line in ax.lines if line.get_label() == label]


# ----------------------------------------------------------------------------- plots: data
def test_envelope_windows_are_at_most_the_number_asked_and_the_last_one_is_partial():
    """1001 samples in at most 10 windows: ceil(1001 / 10) = 101 per window, so 10 windows,
    the last one of 1001 - 9 * 101 = 92 samples with its own mean."""
    t = np.arange(1001) / 1000.0
    y = np.arange(1001, dtype=float)
    env = plots.envelope(t, y, windows=10)
    assert len(env.t) == 10 and env.t[1] == t[101]
    assert env.lo[-1] == 909.0 and env.hi[-1] == 1000.0
    assert env.mean[-1] == pytest.approx((909 + 1000) / 2)
    assert env.mean[0] == pytest.approx(50.0)


def test_wind_intervals_start_at_the_first_sample_on_and_end_at_the_first_off():
    """A force held from sample a up to (not including) sample b is on over [t_a, t_b); a
    vertical force counts too; one still on at the log's end ends at the last sample."""
    assert plots.wind_intervals(make_log()) == [(0.1, 0.3), (0.5, 0.6), (0.9, T[-1])]


def test_fig4_and_fig7_shade_every_gust_labelled_once_with_the_largest_force():
    for draw in (plots.position_response, plots.position_errors):
        for ax in draw(make_log()).axes:
            spans = [(p.get_x(), p.get_x() + p.get_width()) for p in ax.patches]
            assert spans == [pytest.approx(s) for s in ((0.1, 0.3), (0.5, 0.6), (0.9, T[-1]))]
            labels = ax.get_legend_handles_labels()[1]
            assert labels.count("wind force (0, 0, 2) N") == 1, draw.__name__
            assert not any(label.startswith("wind force (") and label != (
                "wind force (0, 0, 2) N") for label in labels)


def test_fig3_plots_the_wrapped_attitude_error():
    """phi = 3 rad against phi_d = -3 rad: e = phi - phi_d = 6 rad, wrapped to 6 - 2 pi."""
    for ax in plots.attitude_errors(make_log()).axes:
        (line,) = [line for line in ax.lines if line.get_label().startswith("e_")]
        np.testing.assert_allclose(line.get_ydata(), 6.0 - 2 * np.pi, atol=1e-12)


def test_fig4_shifts_only_z_by_the_states_start_height():
    """x and y as logged; z and its reference minus the state's z(0) = 0.14 m (the reference
    itself starts at 0)."""
    x_ax, y_ax, z_ax = plots.position_response(make_log()).axes
    np.testing.assert_array_equal(_lines(x_ax, "x")[0].get_ydata(), T)
    np.testing.assert_array_equal(_lines(y_ax, "y")[0].get_ydata(), -T)
    np.testing.assert_array_equal(_lines(x_ax, "x reference")[0].get_ydata(), 0.0)
    np.testing.assert_allclose(_lines(z_ax, "z − z(0)")[0].get_ydata(), 0.1 * T, atol=1e-12)
    np.testing.assert_allclose(_lines(z_ax, "z − z(0) reference")[0].get_ydata(),
                               0.1 * T - 0.14, atol=1e-12)


def test_fig7_errors_are_state_minus_reference():
    """e = p - p_d: (t, -t, 0.14) m for the hand-made log."""
    x_ax, y_ax, z_ax = plots.position_errors(make_log()).axes
    np.testing.assert_array_equal(x_ax.lines[0].get_ydata(), T)
    np.testing.assert_array_equal(y_ax.lines[0].get_ydata(), -T)
    np.testing.assert_allclose(z_ax.lines[0].get_ydata(), 0.14, atol=1e-12)


@pytest.mark.parametrize(("controller", "line_at"), [
    ({"estimator": True, "estimator_start": 2.0}, 2.0),
    ({"estimator": True, "estimator_start": 0.0}, None),    # on from the start: no line
    ({"estimator": False, "estimator_start": 2.0}, None),   # never on
])
def test_the_estimator_line_marks_when_it_is_switched_on(controller, line_at):
    log = make_log(toml=_toml(kind="intsm", **controller))
    for ax in plots.attitude_errors(log).axes:
        lines = _lines(ax, "estimator on")
        assert [line.get_xdata()[0] for line in lines] == ([] if line_at is None else
                                                          [line_at])


def test_rotor_forces_band_means_and_zoom_are_the_commanded_and_applied_forces():
    """Windows of 2 samples (1000 over 500): rotor i's band is i - 1 .. i + 1 and its mean
    i; the applied mean is 0.5 i; the zoom starts at the first gust (0.1 s) with every
    sample of both; saturation is shaded from 0.2 to 0.4 s only."""
    fig = plots.rotor_forces(make_log())
    whole, zoom = fig.axes[:4], fig.axes[4:8]
    for i, (ax, ax_zoom) in enumerate(zip(whole, zoom, strict=True), start=1):
        np.testing.assert_array_equal(_lines(ax, "commanded, window mean")[0].get_ydata(), i)
        np.testing.assert_array_equal(_lines(ax, "applied, window mean")[0].get_ydata(),
                                      0.5 * i)
        band = next(c for c in ax.collections
                    if c.get_label() == "commanded, min..max per window")
        y = np.concatenate([path.vertices[:, 1] for path in band.get_paths()])
        assert (y.min(), y.max()) == (i - 1.0, i + 1.0)
        strip = next(c for c in ax.collections
                     if c.get_label() == "mixer saturated (strip on top)")
        x = np.concatenate([path.vertices[:, 0] for path in strip.get_paths()])
        assert x.min() == pytest.approx(0.2) and x.max() == pytest.approx(0.4, abs=1.5e-3)
        commanded, applied = ax_zoom.lines[:2]
        assert commanded.get_xdata()[0] == 0.1 and commanded.get_xdata()[-1] <= 0.15 + 1e-12
        assert len(commanded.get_xdata()) == 51
        np.testing.assert_array_equal(applied.get_ydata(), 0.5 * i)
        assert set(commanded.get_ydata()) == {i - 1.0, i + 1.0}
    assert "0.100 .. 0.150 s" in zoom[0].get_title()


def test_the_rotor_force_zoom_stays_inside_the_run():
    """A gust 20 ms before the end: the zoom is the run's last ZOOM_S s, not past its end."""
    log = make_log(gusts=[((980, N), (1.0, 0.0, 0.0))])
    zoom = plots.rotor_forces(log).axes[4]
    x = zoom.lines[0].get_xdata()
    assert x[-1] == T[-1] and x[0] == pytest.approx(T[-1] - plots.ZOOM_S)


def test_sliding_and_estimate_of_a_controller_that_logs_only_d_hat():
    """One panel, titled for the estimates, with D-hat_phi, _theta, _psi (1, 2, 3 N m)."""
    topic = {"/quad/controller/mine": {"log_time_ns": np.arange(5, dtype=np.int64) * 10**6,
                                       **{f"dhat_{a}": np.full(5, k + 1.0)
                                          for k, a in enumerate(plots.AXES)}}}
    fig = plots.sliding_and_estimate(make_log(5, gusts=(), controller=topic))
    assert fig.get_suptitle().startswith("Disturbance estimates")
    (ax,) = fig.axes
    assert [line.get_ydata()[0] for line in ax.lines] == [1.0, 2.0, 3.0]


def test_run_title_fills_lines_up_to_the_width():
    """Words are joined while a line stays within ``width`` characters: the 22 of
    ``abcdefghi --set k=1234`` fit in 22, not in 21."""
    record = {"name": "abcdefghi", "overrides": json.dumps(["k=1234"])}
    log = make_log(5, gusts=(), metadata={"scenario": record})
    assert plots.run_title(log, width=22) == "abcdefghi --set k=1234"
    assert plots.run_title(log, width=21) == "abcdefghi\n--set k=1234"


def test_the_model_comparison_overlays_each_series_and_their_wrapped_difference(
        tmp_path, monkeypatch):
    """overlay.png: position and attitude of each log; difference.png: first minus second
    over the shorter log, angles wrapped; three logs give no difference figure."""
    drawn = {}

    def keep(fig, path):                 # the figures, not their PNGs
        drawn[path.name] = fig
        return path

    monkeypatch.setattr(plots, "_save", keep)
    a, b = make_log(), make_log(600, scale=2.0)
    b.topics["/quad/state"]["phi"] = np.full(600, -3.0)
    plots.overlay({"mujoco": a, "analytic": b}, tmp_path)
    assert sorted(drawn) == ["difference.png", "overlay.png"]
    left, right = drawn["overlay.png"].axes[0::2], drawn["overlay.png"].axes[1::2]
    np.testing.assert_array_equal(left[0].lines[1].get_ydata(), 2.0 * T[:600])
    np.testing.assert_array_equal(right[0].lines[1].get_ydata(), -3.0)
    position, attitude = drawn["difference.png"].axes
    dx = _lines(position, "Δx")[0]
    assert len(dx.get_xdata()) == 600
    np.testing.assert_allclose(dx.get_ydata(), -T[:600], atol=1e-12)
    np.testing.assert_allclose(_lines(attitude, "Δphi")[0].get_ydata(), 6.0 - 2 * np.pi)
    drawn.clear()
    plots.overlay({"a": a, "b": b, "c": a}, tmp_path)
    assert sorted(drawn) == ["overlay.png"]


# ----------------------------------------------------------------------------- overlays
def _colour_of(line) -> str:
    return mcolors.to_hex(line.get_color())


def test_controller_kind_names_a_user_controller_by_its_path_and_defaults_to_intsm():
    record = {"name": "s", "controller": json.dumps({"kind": "python", "path": "my.py:C"})}
    assert overlays.controller_kind(make_log(5, gusts=(), metadata={"scenario": record})) == \
        "python:my.py:C"
    record = {"name": "s", "toml": "name = 's'\n[controller]\nks = [1.0, 1.0, 1.0]\n"}
    assert overlays.run_label(make_log(5, gusts=(), metadata={"scenario": record})) == \
        "intsm · s"


def test_runs_with_different_gusts_are_shaded_each_in_its_colour():
    """Same start but another end, or another number of gusts, is not "every run": each
    run's own intervals in its own colour."""
    a, b = mcolors.to_hex("C0"), mcolors.to_hex("C1")
    base = [((100, 300), (1.0, 0.0, 0.0))]
    for other, expected in (
            ([((100, 350), (1.0, 0.0, 0.0))], {(0.1, 0.3, a), (0.1, 0.35, b)}),
            ([*base, ((500, 600), (1.0, 0.0, 0.0))], {(0.1, 0.3, a), (0.1, 0.3, b),
                                                       (0.5, 0.6, b)})):
        fig = overlays.position_errors([make_log(gusts=base), make_log(gusts=other)],
                                       ["a", "b"])
        labels = fig.axes[0].get_legend_handles_labels()[1]
        assert "wind (every run)" not in labels
        assert "wind: a" in labels and "wind: b" in labels
        spans = {(round(p.get_x(), 9), round(p.get_x() + p.get_width(), 9),
                  mcolors.to_hex(p.get_facecolor())) for p in fig.axes[0].patches}
        assert spans == expected


def test_overlay_z_is_above_each_runs_own_start_and_references_split_when_starts_differ():
    """Runs starting at z = 0.14 and 0.5 m: each z line starts at 0, and the references
    (now different above each start) are drawn per run, dashed in the run's colour."""
    logs = [make_log(z0=0.14), make_log(z0=0.5)]
    z_ax = overlays.position_response(logs, ["a", "b"]).axes[2]
    for label in ("a", "b"):
        np.testing.assert_allclose(_lines(z_ax, label)[0].get_ydata(), 0.1 * T, atol=1e-12)
    assert _colour_of(_lines(z_ax, "reference: b")[0]) == mcolors.to_hex("C1")
    np.testing.assert_allclose(_lines(z_ax, "reference: b")[0].get_ydata(), 0.1 * T - 0.5,
                               atol=1e-12)
    assert not _lines(z_ax, "reference")


def test_overlay_attitude_draws_the_desired_attitude_and_the_wrapped_errors():
    """phi = 3 rad solid, phi_d = -3 rad dashed; the error 6 rad wrapped to 6 - 2 pi."""
    logs = [make_log(), make_log()]
    for ax in overlays.attitude(logs, ["a", "b"]).axes:
        np.testing.assert_array_equal(ax.lines[0].get_ydata(), 3.0)
        np.testing.assert_array_equal(ax.lines[1].get_ydata(), -3.0)      # desired, dashed
        assert ax.lines[1].get_linestyle() == "--"
    for ax in overlays.attitude_errors(logs, ["a", "b"]).axes:
        np.testing.assert_allclose(ax.lines[0].get_ydata(), 6.0 - 2 * np.pi, atol=1e-12)


def test_overlay_rotor_forces_band_applied_mean_and_saturated_fraction():
    """Rotor k: band k - 1 .. k + 1 (commanded), line 0.5 k (applied); saturated on 200 of
    1000 periods: 20.0 %."""
    fig = overlays.rotor_forces([make_log(), make_log()], ["a", "b"])
    for k, ax in enumerate(fig.axes, start=1):
        np.testing.assert_array_equal(_lines(ax, "a (saturated 20.0 %)")[0].get_ydata(),
                                      0.5 * k)
        y = np.concatenate([p.vertices[:, 1] for p in ax.collections[0].get_paths()])
        assert (y.min(), y.max()) == (k - 1.0, k + 1.0)


def test_overlay_position_errors_and_their_norm():
    """e = p - p_d: (t, -t, 0.14) m, so |e| = sqrt(2 t^2 + 0.14^2)."""
    fig = overlays.position_errors([make_log(), make_log()], ["a", "b"])
    ex, ey, ez, norm = (ax.lines[0].get_ydata() for ax in fig.axes)
    np.testing.assert_array_equal(ex, T)
    np.testing.assert_array_equal(ey, -T)
    np.testing.assert_allclose(ez, 0.14, atol=1e-12)
    np.testing.assert_allclose(norm, np.sqrt(2 * T**2 + 0.14**2), atol=1e-12)
    assert fig.get_suptitle() == "Position tracking errors: 2 runs"


def test_ten_runs_get_ten_colours():
    """matplotlib's C0..C9: ten runs overlaid are ten colours (none shares run 1's)."""
    logs = [make_log(50, gusts=()) for _ in range(10)]
    ax = overlays.position_errors(logs, [f"r{i}" for i in range(10)]).axes[0]
    assert len({_colour_of(line) for line in ax.lines}) == 10
