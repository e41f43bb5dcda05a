"""The paper's figures and the run report: the matplotlib objects, not just the files."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sea_multilink import InputError, SeaRobot
from sea_multilink.estimation.estimates_file import write_estimates
from sea_multilink.log import write_log
from sea_multilink.viz.plots import plot_external_torque, plot_link_state, save_figure
from sea_multilink.viz.report import write_report


@pytest.fixture(scope="module")
def run(tmp_path_factory, rig_seven_stage, rig_seven_stage_estimates):
    """The rig's seven-stage run and its estimates (tests/conftest.py), and as files."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    res, est = rig_seven_stage, rig_seven_stage_estimates
    run_dir = tmp_path_factory.mktemp("run")
    write_log(run_dir / "log.csv", res.log, meta={**res.meta, "config": "paper_rig"})
    write_estimates(run_dir / "estimates.csv", est)
    return robot, res, est, run_dir


def _labels(ax):
    return [line.get_label() for line in ax.get_lines()]


def test_link_state_figure(run, tmp_path):
    _, res, est, _ = run
    fig = plot_link_state(res.log, est, res.meta["stages"])
    axes = fig.get_axes()
    assert len(axes) == 6  # q, q̇, q̈: whole run and stage-3 zoom
    ylabels = [ax.get_ylabel() for ax in axes if ax.get_ylabel()]
    assert ylabels == [
        "link angle q [rad]",
        "link velocity q̇ [rad/s]",
        "link acceleration q̈ [rad/s²]",
    ]
    assert _labels(axes[0]) == ["truth", "EKF", "encoder"]
    for ax in axes[2:4]:
        assert _labels(ax) == ["truth", "EKF", "differentiation + filtering", "offline smooth"]
    t0 = res.meta["stages"][2][0]
    assert axes[1].get_xlim()[0] == pytest.approx(t0 - 0.05)
    assert axes[-1].get_xlabel() == "time t [s]"
    paths = save_figure(fig, tmp_path / "fig15")
    assert [p.suffix for p in paths] == [".png", ".pdf"] and all(
        p.stat().st_size > 10_000 for p in paths
    )


def test_external_torque_figure(run):
    _, res, est, _ = run
    fig = plot_external_torque(res.log, est, res.meta["stages"])
    top, zoom3, zoom6 = fig.get_axes()
    for ax in (top, zoom3, zoom6):
        # on one joint at equal gains the MOB and the RTOB are one filter: one curve, said so
        assert _labels(ax) == ["truth", "force sensor", "DE (EKF)", "MOB = RTOB (equal gains)"]
        assert ax.get_ylabel() == "external torque τ_ext [N·m]"
    assert zoom3.get_xlim()[0] < res.meta["stages"][2][0] < zoom3.get_xlim()[1]
    assert zoom6.get_xlim()[0] < res.meta["stages"][5][0] < zoom6.get_xlim()[1]
    # the plotted DE series is the estimate itself
    de = next(line for line in top.get_lines() if line.get_label() == "DE (EKF)")
    assert (de.get_ydata() == est["tau_de"][:, 0]).all()
    with pytest.raises(InputError, match="unknown methods"):
        plot_external_torque(res.log, est, methods=("de", "kalman"))


def test_report_holds_the_figures_and_the_table(run):
    _, _, _, run_dir = run
    page = write_report(run_dir)
    text = page.read_text()
    assert "<h2>Estimation</h2>" in text and "max false τ, stage 6" in text
    assert text.count("<img ") == 2
    for name in ("link_state", "external_torque_joint"):
        assert f"figures/{name}.png" in text
        assert (run_dir / "figures" / f"{name}.png").is_file()
        assert (run_dir / "figures" / f"{name}.pdf").is_file()
    assert "7 stationary" in text


def test_report_refuses_a_recorded_config_of_another_robot(run, tmp_path):
    """An old log records its config relative to where it was run; read from elsewhere the path
    can load another robot's config, whose figures would be drawn without a word: refused."""
    from sea_multilink.config import bundled_config_path

    _, res, est, _ = run
    rig = bundled_config_path("paper_rig")
    other = tmp_path / "other_rig.yaml"  # the same columns, another robot
    (tmp_path / "cal").mkdir()
    other.write_text(
        rig.read_text()
        .replace("name: paper_rig", "name: other_rig")
        .replace("urdf: ../urdf/", f"urdf: {rig.parent.parent}/urdf/")
        .replace("calibration: ../calibration/paper_rig", "calibration: cal")
    )
    write_log(tmp_path / "log.csv", res.log, meta={**res.meta, "config": str(other)})
    write_estimates(tmp_path / "estimates.csv", est)
    assert res.meta["robot"] == "paper_rig"
    with pytest.raises(InputError, match=r"records robot 'paper_rig' and config '.*other_rig"):
        write_report(tmp_path)
    assert write_report(tmp_path, "paper_rig").is_file()  # named explicitly: the user's choice


def test_report_needs_a_run_directory(tmp_path):
    with pytest.raises(InputError, match=r"no log\.csv"):
        write_report(tmp_path)


def test_other_figures_have_their_series():
    import numpy as np

    from sea_multilink.viz.plots import (
        plot_calibration_residuals,
        plot_force_steps,
        plot_torque_validation,
    )

    t = np.linspace(0, 1, 200)
    meas = np.column_stack([np.sin(t), np.cos(t)])
    fig = plot_torque_validation(t, meas, meas + 0.01, ["a", "b"], side="motor")
    axes = fig.get_axes()
    assert len(axes) == 4 and [ln.get_label() for ln in axes[0].get_lines()] == [
        "measured",
        "model",
    ]
    assert "RMS 0.01 N·m" in axes[1].get_lines()[0].get_label()
    assert axes[0].get_ylabel() == "a τ [N·m]"
    fig = plot_force_steps(t, {"pd": t, "rr+comp": t**2}, np.ones_like(t), "joint")
    assert [ln.get_label() for ln in fig.get_axes()[0].get_lines()] == [
        "reference",
        "pd",
        "rr+comp",
    ]
    used = t > 0.1
    fig = plot_calibration_residuals(t, np.zeros((200, 3)), "acc", used)
    labels = [ln.get_label() for ln in fig.get_axes()[0].get_lines()]
    assert labels == ["x (used)", "left out"]
    with pytest.raises(InputError, match="must both be"):
        plot_torque_validation(t, meas, meas[:10], ["a", "b"])


def _boxes_overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_external_torque_labels_do_not_collide(run):
    """Short stages (50 ms of 11 s) number in staggered rows, clear of each other, of the
    title and of the legend (their drawn bounding boxes, in pixels)."""
    _, res, est, _ = run
    stages = [[0, 1], [1, 1.05], [1.05, 1.1], [1.1, 5], [5, 5.05], [5.05, 8], [8, 11]]
    fig = plot_external_torque(res.log, est, stages)
    top = fig.get_axes()[0]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    numbers = [t for t in top.texts if t.get_text().isdigit()]
    assert [t.get_text() for t in numbers] == [str(i) for i in range(1, 8)]
    boxes = [t.get_window_extent(renderer) for t in top.texts]
    boxes += [top.title.get_window_extent(renderer), top.get_legend().get_window_extent(renderer)]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not _boxes_overlap(a, b), (a, b)
    # and the legend is clear of the plotted data
    assert not _boxes_overlap(top.get_legend().get_window_extent(renderer),
                              top.get_window_extent(renderer))  # fmt: skip


def test_curves_that_nearly_coincide_are_said_to(run):
    _, res, est, _ = run
    series = dict(est.series)
    rng = np.random.default_rng(0)
    series["tau_rtob"] = series["tau_mob"] + 1e-4 * rng.standard_normal(series["tau_mob"].shape)
    near = dataclasses.replace(est, series=series)
    labels = _labels(plot_external_torque(res.log, near).get_axes()[0])
    assert labels[-1].startswith("MOB ≈ RTOB (max |Δ| ") and len(labels) == 4
    series["tau_rtob"] = series["tau_mob"] + 0.5  # clearly apart: both drawn, plainly named
    apart = dataclasses.replace(est, series=series)
    assert _labels(plot_external_torque(res.log, apart).get_axes()[0])[-2:] == ["MOB", "RTOB"]
