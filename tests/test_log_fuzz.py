"""Fuzz test of the log reader and the estimator behind it (hypothesis).

Random damage to a good log (a cell replaced by a number of any size or by text, a line
dropped, repeated or cut, bytes inserted, a comma added) never produces a traceback and never
produces non-finite estimates: the log is either refused with the project's error
(:class:`~sea_multilink.errors.SeaError`), or read, with every impossible encoder or
accelerometer value it holds gated and counted. Bounded: 40 examples of a 300-tick log.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sea_multilink.errors import SeaError
from sea_multilink.estimation.estimator import ONLINE_FIELDS, estimate_log
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.inputs.units import check_units
from sea_multilink.log import read_log, write_log
from sea_multilink.robot import SeaRobot


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> tuple[SeaRobot, list[str], Path]:
    robot = SeaRobot.from_yaml("paper_rig")
    res = run_scenario(robot, excitation(robot, duration=0.6), seed=2)
    path = write_log(tmp_path_factory.mktemp("fuzz") / "good.csv", res.log)
    return robot, path.read_text().splitlines(), path.parent


numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e4, -1e4, 1e300, -1e300, 1e-300, 0.0, 2 * np.pi, 57.3, 9.81]),
).map(repr)
texts = st.sampled_from(["", " ", "abc", "1,2", '"', "nan", "--1", "0x10", "1e", "\x00", "é"])
#: one damage: (kind, line fraction, column fraction, payload)
damage = st.tuples(
    st.sampled_from(["cell", "drop", "repeat", "cut", "bytes", "comma", "swap"]),
    st.floats(0, 1),
    st.floats(0, 1),
    st.one_of(numbers, texts),
)


def apply(lines: list[str], edits: list[tuple[str, float, float, str]]) -> tuple[bytes, set[str]]:
    """The damaged file, and the gated columns that received an impossible value."""
    lines = list(lines)
    header = lines[0].split(",")
    impossible: set[str] = set()
    for kind, fr, fc, payload in edits:
        i = min(int(fr * len(lines)), len(lines) - 1)
        if kind == "cell":
            cells = lines[i].split(",")
            c = min(int(fc * len(cells)), len(cells) - 1)
            cells[c] = payload
            lines[i] = ",".join(cells)
            col = header[c] if c < len(header) and i > 0 else ""
            try:
                v = abs(float(payload))
            except ValueError:
                v = 0.0
            if col.startswith(("q.", "theta.")) and 1e4 <= v < np.inf:
                impossible.add(col)
            if col.startswith("acc.") and 1e4 <= v < np.inf:
                impossible.add(col)
        elif kind == "drop" and len(lines) > 1:
            del lines[i]
        elif kind == "repeat":
            lines.insert(i, lines[i])
        elif kind == "cut":
            lines[i] = lines[i][: int(fc * len(lines[i]))]
            del lines[i + 1 :]
        elif kind == "bytes":
            k = int(fc * len(lines[i]))
            lines[i] = lines[i][:k] + payload + lines[i][k:]
        elif kind == "comma":
            lines[i] += ","
        elif kind == "swap" and i + 1 < len(lines):
            lines[i], lines[i + 1] = lines[i + 1], lines[i]
    return ("\n".join(lines) + "\n").encode("utf-8", errors="surrogateescape"), impossible


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(edits=st.lists(damage, min_size=1, max_size=3))
def test_damaged_logs_are_refused_or_read_with_gated_samples_counted(good, edits):
    robot, lines, folder = good
    data, impossible = apply(lines, edits)
    path = folder / "damaged.csv"
    path.write_bytes(data)
    try:
        log = read_log(path, robot)
        log, _ = check_units(robot, log, str(path))
    except SeaError as e:
        assert str(path.name) in str(e) or "damaged" in str(e), str(e)
        return
    est = estimate_log(robot, log)
    for name, attr in ONLINE_FIELDS:
        assert np.isfinite(est[attr]).all(), name
    for col in impossible:
        values = {"q": log.q, "theta": log.theta}.get(col.split(".")[0])
        if values is not None and np.max(np.abs(values)) >= 1e4:  # the damage survived
            assert est.gated[col] >= 1, (col, est.gated)
        if col.startswith("acc.") and np.nanmax(np.abs(log.acc)) >= 1e4:
            assert est.gated[col] >= 1, (col, est.gated)
