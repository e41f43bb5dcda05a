"""Import of ROS 2 recordings: real bags written with rosbags' writer (sqlite3 and mcap storage)
and plain MCAP files written with the MCAP project's writer, from a simulated paper_rig run.

Round trip: simulated log -> recording (unit changes on the way: motor-side angle and torque,
g, a force at a lever arm) -> import -> the same arrays to a few ulps, the same empty cells.
Then the damage a real recording has: a rate mismatch, a dropped topic, out-of-order and
duplicate stamps, a topic faster than the control rate; and the messages of bad mappings.
"""

from __future__ import annotations

import builtins
import copy
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from ros_recordings import Message, rig_messages, write_recording

from sea_multilink import SeaRobot
from sea_multilink.cli import main
from sea_multilink.errors import MappingError, MissingDependencyError, OutputError, RecordingError
from sea_multilink.estimation.estimates_file import read_estimates
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.experiments.scenarios import run_scenario, seven_stage
from sea_multilink.log import SeaLog, read_log, read_meta
from sea_multilink.ros_import import import_recording, load_mapping, parse_mapping

pytest.importorskip("rosbags", reason="the [ros] extra is part of the [test] extra")
pytest.importorskip("mcap_ros2", reason="the [test] extra has mcap-ros2-support")

MAP_FILE = Path(__file__).resolve().parents[1] / "examples" / "paper_rig_ros_map.yaml"
MAP = yaml.safe_load(MAP_FILE.read_text())
FORMS = ("sqlite3", "mcap", "plain-mcap")


@pytest.fixture(scope="module")
def robot() -> SeaRobot:
    return SeaRobot.from_yaml("paper_rig")


@pytest.fixture(scope="module")
def sim_log(robot: SeaRobot) -> SeaLog:
    """3 s of the seven-stage scenario: approach and press (contact: the reference sensor
    reads a torque), accelerometer every tick, torque sensor every fifth."""
    sc = dataclasses.replace(seven_stage(robot), duration=3.0)
    return run_scenario(robot, sc, seed=1).log


@pytest.fixture(scope="module")
def short_log(sim_log: SeaLog) -> SeaLog:
    """The first 1.2 s (600 ticks), for the damage tests: approach and first contact."""
    return sim_log.ticks(0, 600)


def assert_same_log(imported: SeaLog, original: SeaLog) -> None:
    assert imported.t.shape == original.t.shape
    np.testing.assert_array_equal(imported.t, original.t)
    for name in ("q", "theta", "tau_m", "acc", "tau_ext_ref"):
        a, b = getattr(imported, name), getattr(original, name)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=name)
        # only float64 rounding of the unit changes (x100 / 100, / g * g): a few ulps
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14, err_msg=name)


def record(tmp_path: Path, messages: list[Message], form: str = "mcap") -> Path:
    return write_recording(tmp_path / f"rec_{form}", messages, form)


@pytest.mark.parametrize("form", FORMS)
def test_round_trip_every_form(tmp_path, robot, sim_log, form):
    rec = record(tmp_path, rig_messages(sim_log), form)
    res = import_recording(rec, robot, MAP_FILE)
    assert_same_log(res.log, sim_log)
    rep = res.report
    assert rep.n_ticks == sim_log.n_ticks and rep.cut_start == 0 and rep.cut_end == 0
    assert rep.t0_stamp_ns == 1_765_000_000_123_456_789
    rates = {s.topic: round(s.rate) for s in rep.streams}
    assert rates == {"/joint_states": 500, "/motor_torque": 500, "/imu": 500, "/torque_sensor": 100}
    assert all(s.out_of_order == 0 and s.duplicates == 0 for s in rep.streams)
    cols = {c.column: c for c in rep.columns}
    assert cols["tau_ext_ref.joint"].ticks == sim_log.n_ticks // 5
    assert cols["tau_ext_ref.joint"].gaps == 0  # 100 Hz is its rate, not a gap
    assert cols["tau_m.joint"].offset_median == pytest.approx(3e-4)  # recorded 0.3 ms late
    text = rep.format()
    assert "/torque_sensor" in text and "geometry_msgs/msg/WrenchStamped" in text


def test_round_trip_ros1_bag(tmp_path, robot, sim_log):
    """A ROS 1 bag (rosbags reads those too): the same log as the ROS 2 forms."""
    res = import_recording(record(tmp_path, rig_messages(sim_log), "ros1"), robot, MAP_FILE)
    assert_same_log(res.log, sim_log)
    assert res.report.recording["form"] == ".bag file"


def test_cli_import_then_estimate(tmp_path, robot, sim_log, capsys):
    rec = record(tmp_path, rig_messages(sim_log), "sqlite3")
    out = tmp_path / "imported.csv"
    argv = ["import", str(rec), "--config", "paper_rig", "--map", str(MAP_FILE), "--out", str(out)]
    assert main([*argv, "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "log of 1500 ticks of Ts = 0.002 s" in printed and str(out) in printed
    log = read_log(out, robot)  # a valid log of the robot
    assert_same_log(log, sim_log)
    meta = read_meta(out)
    assert meta is not None and meta["imported_from"] == str(rec)
    assert meta["import"]["n_ticks"] == 1500
    assert main(["estimate", "paper_rig", str(out), "--out", str(tmp_path / "est.csv")]) == 0
    # the imported log gives the estimates of the original, tick for tick
    settings = EstimatorSettings.from_config(robot)
    a = estimate_log(robot, log, settings)
    b = estimate_log(robot, dataclasses.replace(sim_log, truth=None), settings)
    de_a, de_b = a.series["tau_de"], b.series["tau_de"]
    np.testing.assert_allclose(de_a, de_b, rtol=1e-9, atol=1e-9)
    assert sim_log.truth is not None
    rms = float(np.sqrt(np.mean((de_a[:, 0] - sim_log.truth.tau_ext[:, 0]) ** 2)))
    assert rms < 0.5  # DE tracks the true external torque through the press [N·m]


def test_rate_mismatch_slow_accelerometer(tmp_path, robot, short_log):
    """An accelerometer at 250 Hz on the 500 Hz grid: every other acc cell empty, no gap."""
    res = import_recording(record(tmp_path, rig_messages(short_log, imu_every=2)), robot, MAP_FILE)
    acc = res.log.acc[:, 0, 0]
    assert np.all(np.isfinite(acc[::2])) and np.all(np.isnan(acc[1::2]))
    np.testing.assert_allclose(res.log.acc[::2], short_log.acc[::2], rtol=1e-14, atol=1e-14)
    col = {c.column: c for c in res.report.columns}["acc.acc"]
    assert col.ticks == short_log.n_ticks // 2 and col.gaps == 0
    assert {s.topic: round(s.rate) for s in res.report.streams}["/imu"] == 250


def test_rate_mismatch_slow_encoders_empty_or_held(tmp_path, robot, short_log):
    """Encoders at 250 Hz on the 500 Hz grid: every other q and theta cell empty and counted
    (it was refused); with hold, each repeats the one before (counted as held)."""
    rec = record(tmp_path, rig_messages(short_log, joint_every=2))
    res = import_recording(rec, robot, MAP_FILE)
    q = res.log.q[:, 0]
    assert np.isnan(q[1::2]).all() and np.isnan(res.log.theta[1::2]).all()
    np.testing.assert_array_equal(q[::2], short_log.q[:-1:2, 0])
    cols = {c.column: c for c in res.report.columns}
    assert cols["q.joint"].ticks == 300 and cols["q.joint"].held == 0
    text = res.report.format()
    assert (
        "q.joint: no sample in 299 of 599 ticks: empty cells, which the estimators predict "
        "through (--hold repeats the previous value instead)" in text
    )
    res = import_recording(rec, robot, MAP_FILE, hold=True)
    cols = {c.column: c for c in res.report.columns}
    assert cols["q.joint"].held == 299 and cols["theta.joint"].held == 299
    q = res.log.q[:, 0]
    np.testing.assert_array_equal(q[1::2], q[0:-1:2])  # each held tick repeats the one before
    np.testing.assert_array_equal(q[::2], short_log.q[:-1:2, 0])


def test_fast_stream_keeps_the_nearest_sample(tmp_path, robot, short_log):
    """An extra Imu sample 0.9 ms after each tick (a 1 kHz stream): the on-tick one is kept."""
    msgs = rig_messages(short_log)
    extra = []
    for m in msgs:
        if m.topic == "/imu":
            f = copy.deepcopy(m.fields)
            ns = f["header"]["stamp"]["sec"] * 10**9 + f["header"]["stamp"]["nanosec"] + 900_000
            f["header"]["stamp"] = {"sec": ns // 10**9, "nanosec": ns % 10**9}
            f["linear_acceleration"] = {"x": 99.0, "y": 99.0, "z": 99.0}
            extra.append(Message(m.topic, m.msgtype, m.log_time + 900_000, f))
    msgs = sorted(msgs + extra, key=lambda m: m.log_time)
    res = import_recording(record(tmp_path, msgs), robot, MAP_FILE)
    assert_same_log(res.log, short_log)
    col = {c.column: c for c in res.report.columns}["acc.acc"]
    assert col.extra == short_log.n_ticks and col.outside == 0


def test_dropped_topics(tmp_path, robot, short_log):
    """The Imu stops at 0.4 s: empty acc cells and a reported gap. The motor torque stops at
    1 s: the log ends there, and the report says how much was cut and why."""
    msgs = rig_messages(short_log, drop={"/imu": 0.4, "/motor_torque": 1.0})
    res = import_recording(record(tmp_path, msgs, "sqlite3"), robot, MAP_FILE)
    log, rep = res.log, res.report
    assert log.n_ticks == 500 and rep.cut_end == pytest.approx(0.2)
    np.testing.assert_allclose(log.q, short_log.q[:500], rtol=0, atol=0)
    assert np.all(np.isnan(log.acc[200:])) and np.all(np.isfinite(log.acc[:200]))
    col = {c.column: c for c in rep.columns}["acc.acc"]
    assert col.gaps == 1
    assert col.longest_gap == pytest.approx(0.6) and col.longest_gap_at == pytest.approx(0.4)
    text = rep.format()
    assert "cut 0.000 s at the start and 0.200 s at the end" in text
    assert "tau_m.joint 0.000..0.998 s" in text
    assert "0.600 s at 0.400" in text


def test_out_of_order_and_duplicate_stamps(tmp_path, robot, short_log):
    msgs = rig_messages(short_log, swap_imu=(100, 300, 301 + 200), duplicate_imu=(50, 51))
    res = import_recording(record(tmp_path, msgs, "plain-mcap"), robot, MAP_FILE)
    assert_same_log(res.log, short_log)  # placed by stamp: nothing lost, nothing moved
    imu = {s.topic: s for s in res.report.streams}["/imu"]
    assert imu.out_of_order == 3 and imu.max_back == pytest.approx(0.002)
    assert imu.duplicates == 2
    assert "/imu [acc]" in res.report.format()


def test_jittered_stamps_land_on_their_ticks(tmp_path, robot, short_log):
    """Header stamps jittered by up to ±0.8 ms (below Ts/2) and a grid phase that is not a
    multiple of Ts: every sample still lands on its own tick."""
    rng = np.random.default_rng(3)
    msgs = rig_messages(short_log)
    for m in msgs:
        h = m.fields.get("header")
        if h is not None:
            ns = (
                h["stamp"]["sec"] * 10**9
                + h["stamp"]["nanosec"]
                + int(rng.integers(-8, 9)) * 100_000
            )
            m.fields = {
                **m.fields,
                "header": {**h, "stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}},
            }
    res = import_recording(record(tmp_path, msgs), robot, MAP_FILE)
    assert_same_log(res.log, short_log)


def test_frame_id_selects_the_sensor(tmp_path, robot, short_log):
    """A second Imu on the same topic (another frame_id) is skipped and counted."""
    msgs = rig_messages(short_log)
    other = [
        Message(
            m.topic,
            m.msgtype,
            m.log_time + 5,
            {**m.fields, "header": {**m.fields["header"], "frame_id": "wrist"}},
        )
        for m in msgs
        if m.topic == "/imu"
    ]
    res = import_recording(
        record(tmp_path, sorted(msgs + other, key=lambda m: m.log_time)), robot, MAP_FILE
    )
    assert_same_log(res.log, short_log)
    assert {s.topic: s for s in res.report.streams}["/imu"].skipped == len(other)


def _imu_changed(msgs: list[Message], change: Any) -> list[Message]:
    return [
        Message(m.topic, m.msgtype, m.log_time, change(copy.deepcopy(m.fields)))
        if m.topic == "/imu"
        else m
        for m in msgs
    ]


def test_imu_with_another_frame_id_names_the_frame_ids_it_has(tmp_path, robot, short_log):
    """The IMU driver publishes frame_id 'imu_link' where the mapping says 'acc': the error
    names the mapping key, the value and the frame_ids the topic does carry."""

    def rename(f: dict[str, Any]) -> dict[str, Any]:
        f["header"]["frame_id"] = "imu_link"
        return f

    rec = record(tmp_path, _imu_changed(rig_messages(short_log), rename))
    with pytest.raises(RecordingError) as e:
        import_recording(rec, robot, MAP_FILE)
    msg = str(e.value)
    assert "acc.acc (topic '/imu', 0 samples in all)" in msg
    assert f"frame_id 'acc' (mapping key 'accelerometers.acc.frame_id' in {MAP_FILE})" in msg
    assert "the frame_ids on the topic: 'imu_link' (600 messages)" in msg


def test_imu_stamped_by_another_clock_says_so(tmp_path, robot, short_log):
    """The IMU's header stamps count from its boot (0.12 s) while the encoders carry wall-clock
    stamps: the error gives both ranges and the way out (stamp: log)."""

    def boot_clock(f: dict[str, Any]) -> dict[str, Any]:
        f["header"]["stamp"]["sec"] -= 1_765_000_000
        return f

    rec = record(tmp_path, _imu_changed(rig_messages(short_log), boot_clock))
    with pytest.raises(RecordingError) as e:
        import_recording(rec, robot, MAP_FILE)
    msg = str(e.value)
    assert "acc.acc (topic '/imu', 600 samples in all): every stamp (stamp: header" in msg
    assert "they run from 0.123456789 to 1.321456789 s, the log from 1765000000.123456789" in msg
    assert "needs stamp: log" in msg
    # and the way out works: the receive times put the samples on their ticks
    mapping = copy.deepcopy(MAP)
    mapping["accelerometers"]["acc"]["stamp"] = "log"
    path = tmp_path / "map_log.yaml"
    path.write_text(yaml.safe_dump(mapping))
    res = import_recording(rec, robot, path)
    np.testing.assert_allclose(res.log.acc, short_log.acc, rtol=1e-14, atol=1e-14)


def test_encoders_and_torque_on_two_clocks_say_so(tmp_path, robot, short_log):
    """The motor torques' receive times count from the recorder's boot while the encoders'
    header stamps carry the wall clock: no overlap, the error gives both spans in seconds."""
    msgs = [
        Message(m.topic, m.msgtype, m.log_time - 1_765_000_000 * 10**9, m.fields)
        if m.topic == "/motor_torque"
        else m
        for m in rig_messages(short_log)
    ]
    with pytest.raises(RecordingError) as e:
        import_recording(record(tmp_path, sorted(msgs, key=lambda m: m.log_time)), robot, MAP_FILE)
    msg = str(e.value)
    assert "q, theta and tau_m do not overlap in time: q.joint from 0.000 to 1.198 s" in msg
    assert "tau_m.joint from -1765000000.000 to" in msg and "stamp: log per source" in msg


# ---------------------------------------------------------------------------- mappings
def mapping_with(tmp_path: Path, change: Any) -> Path:
    data = copy.deepcopy(MAP)
    change(data)
    p = tmp_path / "map.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


@pytest.mark.parametrize(
    ("change", "key", "fragments"),
    [
        (lambda d: d["q"].update(unit="degree"), "q.unit", ["'degree'", "'rad' or 'deg'"]),
        (lambda d: d["q"].update(topicc="/x"), "q.topicc", ["unknown key", "'prefix'", "'unit'"]),
        (lambda d: d["accelerometers"]["acc"].update(unit="G"), "accelerometers.acc.unit",
         ["'G'", "'m/s^2' or 'g'"]),
        (lambda d: d["tau_m"].update(scale=0), "tau_m.scale", ["value 0", "non-zero"]),
        (lambda d: d.update(stamp="receive"), "stamp", ["'receive'", "'header' or 'log'"]),
        (lambda d: d.pop("theta"), "theta", ["required key is missing", "'q'", "'tau_m'"]),
        (lambda d: d["tau_ext_ref"]["joint"].pop("topic"), "tau_ext_ref.joint.topic",
         ["required key is missing", "['topic']"]),
        (lambda d: d.update(q=5), "q", ["value 5", "one source for every joint"]),
        (lambda d: d.update(q={"joint": {"topic": "/j", "nme": "x"}}), "q.joint.nme",
         ["unknown key 'nme'", "'name'", "'index'"]),
    ],
)  # fmt: skip
def test_bad_mapping_schema(tmp_path, change, key, fragments):
    path = mapping_with(tmp_path, change)
    with pytest.raises(MappingError) as info:
        load_mapping(path)
    err = info.value
    assert isinstance(err, ValueError) and err.file == str(path) and err.key == key
    for f in fragments:
        assert f in str(err), (f, str(err))


@pytest.mark.parametrize(
    ("change", "key", "fragments"),
    [
        (lambda d: d["q"].update(names={"elbow": "x"}), "q.names.elbow",
         ["joint ['elbow'] not in the robot", "['joint']"]),
        (lambda d: d.update(accelerometers={}), "accelerometers",
         ["no source for accelerometers ['acc']"]),
        (lambda d: d["tau_ext_ref"].update(elbow=d["tau_ext_ref"]["joint"]), "tau_ext_ref.elbow",
         ["['elbow'] not in the robot"]),
        (lambda d: d["q"].update(side="motor"), "q.side", ["q is the link encoder"]),
        (lambda d: d.update(theta={"other": {"topic": "/x"}}), "theta.other",
         ["['other'] not in the robot"]),
    ],
)  # fmt: skip
def test_mapping_against_the_robot(tmp_path, robot, change, key, fragments):
    path = mapping_with(tmp_path, change)
    with pytest.raises(MappingError) as info:
        import_recording(tmp_path / "never-read", robot, path)
    assert info.value.key == key
    for f in fragments:
        assert f in str(info.value), (f, str(info.value))


@pytest.fixture(scope="module")
def small_recording(tmp_path_factory, sim_log) -> Path:
    return record(tmp_path_factory.mktemp("small"), rig_messages(sim_log.ticks(0, 50)), "mcap")


@pytest.mark.parametrize(
    ("change", "key", "fragments"),
    [
        (lambda d: d["tau_ext_ref"]["joint"].update(field="wrench.force.w"),
         "tau_ext_ref.joint.field",
         ["'wrench.force.w' is not a number", "'wrench.force.y'", "'wrench.torque.z'"]),
        (lambda d: d["tau_m"].pop("stamp"), "tau_m.stamp",
         ["std_msgs/msg/Float64MultiArray, which has no header", "set stamp: log"]),
        (lambda d: d["accelerometers"]["acc"].update(field="angular_velocity.x"),
         "accelerometers.acc.field", ["is not a 3-vector", "'linear_acceleration'"]),
    ],
)  # fmt: skip
def test_mapping_against_the_recording(tmp_path, robot, small_recording, change, key, fragments):
    path = mapping_with(tmp_path, change)
    with pytest.raises(MappingError) as info:
        import_recording(small_recording, robot, path)
    assert info.value.key == key and info.value.file == str(path)
    for f in fragments:
        assert f in str(info.value), (f, str(info.value))


def test_missing_topic_lists_the_recording(tmp_path, robot, small_recording):
    path = mapping_with(tmp_path, lambda d: d["q"].update(topic="/joint_state"))
    with pytest.raises(RecordingError, match=r"no topic '/joint_state' \(mapping key 'q.topic'"):
        import_recording(small_recording, robot, path)
    with pytest.raises(RecordingError, match=r"/joint_states \(sensor_msgs/msg/JointState\)"):
        import_recording(small_recording, robot, path)


def test_jointstate_without_the_name(tmp_path, robot, small_recording):
    path = mapping_with(tmp_path, lambda d: d["theta"].update(prefix="motor_"))
    with pytest.raises(RecordingError, match=r"theta\.joint: no finite sample on topic"):
        import_recording(small_recording, robot, path)
    with pytest.raises(
        RecordingError,
        match=r"none of its 50 messages has the element named "
        r"'motor_joint' \(`sea-multilink recording-info` lists",
    ):
        import_recording(small_recording, robot, path)


def test_not_a_recording(tmp_path, robot):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n garbage")
    with pytest.raises(RecordingError, match="cannot be read as a ROS 2 recording"):
        import_recording(junk, robot, MAP_FILE)
    with pytest.raises(RecordingError, match="recording not found"):
        import_recording(tmp_path / "absent", robot, MAP_FILE)


@pytest.mark.parametrize("form", ["mcap", "plain-mcap"])
def test_a_truncated_mcap_says_so_and_how_to_recover_it(tmp_path, robot, short_log, form):
    """A recording whose recorder was killed ends without MCAP's footer: said so, with the
    mcap CLI's recover command, for a bag directory's .mcap and a plain .mcap alike."""
    rec = record(tmp_path, rig_messages(short_log), form)
    f = rec if rec.is_file() else next(rec.glob("*.mcap"))
    with open(f, "r+b") as fh:
        fh.truncate(int(f.stat().st_size * 0.6))
    with pytest.raises(RecordingError) as e:
        import_recording(rec, robot, MAP_FILE)
    assert str(e.value).startswith(f"{f}: the MCAP file is truncated")
    assert f"`mcap recover -o recovered.mcap {f}`" in str(e.value)


def test_without_rosbags_the_error_names_the_pip_command(monkeypatch, robot, small_recording):
    real_import = builtins.__import__

    def no_rosbags(name: str, *args: Any, **kw: Any) -> Any:
        if name.startswith("rosbags"):
            raise ModuleNotFoundError(f"No module named '{name}'")
        return real_import(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", no_rosbags)
    with pytest.raises(MissingDependencyError, match=r"pip install 'sea-multilink\[ros\]'"):
        import_recording(small_recording, robot, MAP_FILE)


# ---------------------------------------------------------------------------- outputs
def test_cli_refuses_outputs_before_reading(tmp_path, small_recording, capsys):
    base = ["import", "--config", "paper_rig", "--map", str(MAP_FILE), "--quiet"]
    cases = [
        (str(small_recording), str(small_recording / "metadata.yaml"), "would replace the input"),
        (str(small_recording), str(MAP_FILE), "would replace the input"),
        (str(small_recording), str(tmp_path), "is a directory"),
        # a garbage recording: the output is checked first, so this is the error
        (str(tmp_path / "junk.mcap"), str(tmp_path / "afile" / "log.csv"), "is not a directory"),
    ]
    (tmp_path / "junk.mcap").write_bytes(b"junk")
    (tmp_path / "afile").write_text("")
    for rec, out, fragment in cases:
        assert main([*base, rec, "--out", out]) == 2
        err = capsys.readouterr().err
        assert fragment in err and "Traceback" not in err, err
    assert (small_recording / "metadata.yaml").read_text().startswith("rosbag2_bagfile_information")


def test_check_outputs_refuses_a_hard_link(tmp_path):
    from sea_multilink.cli.guards import check_outputs

    src = tmp_path / "in.csv"
    src.write_text("x")
    link = tmp_path / "link.csv"
    link.hardlink_to(src)
    with pytest.raises(OutputError, match="would replace the input"):
        check_outputs([("--out", link)], [src], force=True)
    check_outputs(
        [("--out", tmp_path / "new.csv")], [src], force=False
    )  # a new file next to it is fine


def test_example_mapping_parses():
    m = parse_mapping(MAP, MAP_FILE)
    assert m.theta.side == "motor" and m.accelerometers["acc"].unit == "g"


def test_two_encoder_topics_degrees_effort_and_a_scalar_topic(tmp_path, robot, short_log):
    """The other message layouts of the issue, in the per-joint form of the mapping: link and
    motor encoders on two JointState topics in degrees, τ_m as the motor topic's effort, the
    reference torque as a header-less std_msgs/Float64 topic."""
    deg = 180.0 / np.pi
    msgs = []
    for k, t in enumerate(short_log.t):
        ns = 1_700_000_000_000_000_000 + round(t * 1e9)
        hdr = {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": ""}
        msgs.append(
            Message(
                "/link_encoders",
                "sensor_msgs/msg/JointState",
                ns,
                {
                    "header": hdr,
                    "name": ["shoulder"],
                    "position": [short_log.q[k, 0] * deg],
                    "velocity": [],
                    "effort": [],
                },
            )
        )
        msgs.append(
            Message(
                "/motor_states",
                "sensor_msgs/msg/JointState",
                ns + 1,
                {
                    "header": hdr,
                    "name": ["m1"],
                    "position": [short_log.theta[k, 0] * 100 * deg],
                    "velocity": [0.0],
                    "effort": [short_log.tau_m[k, 0] / 100],
                },
            )
        )
        a = short_log.acc[k, 0]
        msgs.append(
            Message(
                "/imu",
                "sensor_msgs/msg/Imu",
                ns + 2,
                {
                    "header": {**hdr, "frame_id": "acc"},
                    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                    "orientation_covariance": [0.0] * 9,
                    "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0},
                    "angular_velocity_covariance": [0.0] * 9,
                    "linear_acceleration": {"x": a[0], "y": a[1], "z": a[2]},
                    "linear_acceleration_covariance": [0.0] * 9,
                },
            )
        )
        assert short_log.tau_ext_ref is not None
        if np.isfinite(short_log.tau_ext_ref[k, 0]):
            msgs.append(
                Message(
                    "/ref_torque",
                    "std_msgs/msg/Float64",
                    ns + 3,
                    {"data": -short_log.tau_ext_ref[k, 0]},
                )
            )
    mapping = {
        "q": {"joint": {"topic": "/link_encoders", "name": "shoulder", "unit": "deg"}},
        "theta": {"joint": {"topic": "/motor_states", "name": "m1", "unit": "deg",
                            "side": "motor"}},
        "tau_m": {"joint": {"topic": "/motor_states", "name": "m1", "side": "motor"}},
        "accelerometers": {"acc": {"topic": "/imu"}},
        "tau_ext_ref": {"joint": {"topic": "/ref_torque", "stamp": "log", "scale": -1.0}},
    }  # fmt: skip
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(mapping))
    res = import_recording(record(tmp_path, msgs, "sqlite3"), robot, path)
    assert_same_log(res.log, short_log)
    assert {s.topic: s.stamp for s in res.report.streams}["/ref_torque"] == "log"


def test_recording_info_lists_what_a_mapping_can_use(small_recording, capsys):
    from sea_multilink.ros_import import describe_recording

    info = describe_recording(small_recording)
    js = info["topics"]["/joint_states"]
    assert js["type"] == "sensor_msgs/msg/JointState" and js["messages"] == 50
    assert js["names"] == ["joint", "motor/joint"] and js["fields"]["position"] == "sequence"
    assert info["topics"]["/motor_torque"]["header"] is False
    assert info["topics"]["/imu"]["fields"]["linear_acceleration"] == "vector3"
    # the last message is the last motor torque, 0.3 ms after its tick; rosbags counts the end
    # time as exclusive (+1 ns)
    assert info["duration_ns"] == 49 * 2_000_000 + 300_000 + 1
    assert main(["recording-info", str(small_recording)]) == 0
    out = capsys.readouterr().out
    assert "/motor_torque  std_msgs/msg/Float64MultiArray  50 messages  (no header" in out
    assert "names (first message): joint, motor/joint" in out


def test_nearest_tick_rule_at_half_a_period():
    """Stamps at tick + 0.999 ms, + 1 ms (exactly half: the later tick) and − 1 ms + 1 ns,
    for Ts = 2 ms, placed by hand against the grid module."""
    from sea_multilink.ros_import.grid import Grid, place
    from sea_multilink.ros_import.mapping import Channel
    from sea_multilink.ros_import.recording import StreamSamples

    ch = Channel("acc.x", "tau_ext_ref", 0, "k", "/t", None, None, "header", None, None, 1.0, 0.0)
    base = 10**18
    stamps = np.array([0, 2_000_000 + 999_999, 6_000_000 + 1_000_000, 10_000_000 - 999_999])
    s = StreamSamples("/t", None, "header", "std_msgs/msg/Float64", base + stamps,
                      {"acc.x": np.array([1.0, 2.0, 3.0, 4.0])}, {"acc.x": 0})  # fmt: skip
    col, stats = place(s, ch, Grid(base, 0.0, 2e6, 0, 5), hold=False)
    np.testing.assert_array_equal(col, [1.0, 2.0, np.nan, np.nan, 3.0, 4.0])
    assert stats.offset_max == pytest.approx(-0.001)  # the half-period one: 1 ms before tick 4


def test_a_duplicate_key_in_a_mapping_is_refused(tmp_path):
    """YAML's default keeps the last of two equal keys: a mapping that names a topic twice
    would silently lose one. It is refused with both lines."""
    text = MAP_FILE.read_text()
    first = next(line for line in text.splitlines() if line and not line.startswith(("#", " ")))
    bad = tmp_path / "dup.yaml"
    bad.write_text(text + "\n" + first + "\n")
    with pytest.raises(MappingError, match="duplicate key"):
        load_mapping(bad)


@pytest.mark.parametrize("form", ("sqlite3", "plain-mcap"))
def test_a_glitch_and_a_unit_mistake_in_a_recording_reach_the_estimator_checks(
    tmp_path, sim_log, form, capsys
):
    """Issue 14, parts 2-3, on real recordings: a link-encoder message of 1e4 rad (a wrapped
    int32 counter) is imported as recorded and gated by `estimate` (counted, estimates finite,
    exit 0); an IMU published in g while the mapping says m/s^2 is refused by `estimate`
    naming the column and the likely unit."""
    glitch = sim_log.q.copy()
    glitch[800, 0] = 1e4
    damaged = dataclasses.replace(sim_log, q=glitch)
    rec = record(tmp_path, rig_messages(damaged), form)
    log_csv, est_csv = tmp_path / "log.csv", tmp_path / "est.csv"
    base = ["--config", "paper_rig", "--quiet"]
    assert main(["import", str(rec), *base, "--map", str(MAP_FILE), "--out", str(log_csv)]) == 0
    assert main(["estimate", "paper_rig", str(log_csv), "--out", str(est_csv), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "gated q.joint: 1 of 1500 samples" in out and "0 non-finite" in out
    est = read_estimates(est_csv, ("joint",))
    assert np.isfinite(est["tau_de"]).all() and est["gated"][800, 0] == 1

    in_ms2 = copy.deepcopy(MAP)
    in_ms2["accelerometers"]["acc"]["unit"] = "m/s^2"  # the recording holds g
    wrong_map = tmp_path / "wrong_unit.yaml"
    wrong_map.write_text(yaml.safe_dump(in_ms2))
    (tmp_path / "clean").mkdir()
    rec = record(tmp_path / "clean", rig_messages(sim_log), form)
    log_g = tmp_path / "log_g.csv"
    assert main(["import", str(rec), *base, "--map", str(wrong_map), "--out", str(log_g)]) == 0
    argv = ["estimate", "paper_rig", str(log_g), "--out", str(est_csv), "--quiet", "--force"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "log_g.csv: acc.acc.x/y/z: the median magnitude is" in err
    assert "look like they are in g; multiply them by 9.80665" in err


def test_imu_angular_velocity_to_gyro_columns(tmp_path):
    """sensor_msgs/Imu angular_velocity (recorded in deg/s) → gyro.<sensor>.x|y|z with a
    ``gyros:`` entry in the mapping; without one the log has no gyro columns."""
    from sea_multilink.config import load_config, with_gyros

    robot = SeaRobot(with_gyros(load_config("paper_rig"), {"noise": 0.01, "range": 35.0}))
    sc = dataclasses.replace(seven_stage(robot), duration=3.0)
    log = run_scenario(robot, sc, seed=2).log
    assert log.gyro is not None and np.nanmax(np.abs(log.gyro)) > 0.1  # it moves
    rec = record(tmp_path, rig_messages(log))
    mapping = copy.deepcopy(MAP)
    mapping["gyros"] = {"acc": {"topic": "/imu", "frame_id": "acc", "unit": "deg/s"}}
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(mapping))
    got = import_recording(rec, robot, path).log
    assert got.gyro is not None
    np.testing.assert_array_equal(np.isnan(got.gyro), np.isnan(log.gyro))
    np.testing.assert_allclose(got.gyro, log.gyro, rtol=1e-14, atol=1e-14)
    assert import_recording(rec, robot, MAP_FILE).log.gyro is None
    mapping["gyros"] = {"imu9": {"topic": "/imu"}}
    path.write_text(yaml.safe_dump(mapping))
    with pytest.raises(MappingError, match=r"imu9.*not in the robot"):
        import_recording(rec, robot, path)
