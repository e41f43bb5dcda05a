"""The main job says what failed: on the console, in failures.txt and in the report."""

from __future__ import annotations

import types
from pathlib import Path

import pytest

from sea_multilink import SeaRobot
from sea_multilink.experiments import main_job
from sea_multilink.experiments.force_step import StepMetrics


def _run(overshoot: float, settling: float, sse: float) -> types.SimpleNamespace:
    m = StepMetrics(overshoot, settling, sse, 0.0, 0.0, 0.0, 0.0)
    return types.SimpleNamespace(metrics=m)


@pytest.mark.parametrize(
    ("overshoot", "settling", "sse", "failed"),
    [(0.1, 0.4, 0.02, False), (157.8, float("inf"), 96.9, True), (2.2, 0.5, 0.1, True),
     (0.5, float("inf"), 0.5, True), (0.5, 0.5, 1.5, True)],
)  # fmt: skip
def test_rr_comp_beyond_its_bounds_is_a_failure(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, overshoot: float, settling: float,
    sse: float, failed: bool,
) -> None:  # fmt: skip
    runs = {"pd": _run(37.8, float("inf"), 9.3), "rr": _run(0.0, float("inf"), 110.0),
            "rr+comp": _run(overshoot, settling, sse)}  # fmt: skip
    monkeypatch.setattr(
        main_job, "compare_controllers", lambda robot, seed=None, plant=None, **kw: runs
    )
    monkeypatch.setattr(main_job, "force_step_series", lambda runs: ())
    monkeypatch.setattr(main_job, "plot_force_steps", lambda *a: None)
    monkeypatch.setattr(main_job, "save_figure", lambda fig, path: [])
    failures: list[str] = []
    text = main_job.run_control(
        SeaRobot.from_yaml("paper_rig", calibrated=False), tmp_path, failures=failures
    )
    assert "settling inf" in text and "rr without compensation" in text  # explained
    assert "pole design: poles 1 × ω_link" in text  # designed on the linearised loop
    assert bool(failures) == failed
    if failed:  # designed poles: the linearised loop meets the bars, the miss is what it leaves out
        assert "rr+comp missed its bounds" in failures[0]
        assert "is stable and meets the bars, so what it leaves out makes the miss" in failures[0]
        assert "try slower poles" not in failures[0]
        # poles the user gave: the loop may be unstable there, and slower poles are advised
        given: list[str] = []
        main_job.run_control(
            SeaRobot.from_yaml("paper_rig", calibrated=False), tmp_path, failures=given,
            settings={"poles": (1.0, 1.0, 1.0, 1.0)},
        )  # fmt: skip
        assert "unstable or poorly damped" in given[0] and "--poles" in given[0]
