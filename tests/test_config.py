"""Bad robot configs and URDFs: each is refused with a ConfigError (a ValueError) whose message
names the file, the key (where one applies), the wrong value and what is allowed.

The bad files are written into tmp_path: the YAML is the bundled rig's (or arm3's) dict, mutated
and dumped with yaml.safe_dump; the URDF is the bundled text, mutated.
"""

from __future__ import annotations

import copy
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from sea_multilink import ConfigError, ModelError, SeaRobot, bundled_names, load_config
from sea_multilink.config import bundled_config_path, parse_config
from sea_multilink.robot import resolve_urdf

ROOT = Path(__file__).resolve().parents[1]
RIG_YAML = yaml.safe_load((ROOT / "configs" / "paper_rig.yaml").read_text())
RIG_URDF = (ROOT / "urdf" / "paper_rig.urdf").read_text()
ARM_YAML = yaml.safe_load((ROOT / "configs" / "arm3.yaml").read_text())
ARM_URDF = (ROOT / "urdf" / "arm3.urdf").read_text()
RIG_MASS = '<mass value="3.99054026503568"/>'


def write(
    tmp_path: Path,
    mutate: Callable[[dict[str, Any]], Any] | None = None,
    urdf: str | bytes = RIG_URDF,
    base: dict[str, Any] = RIG_YAML,
) -> tuple[Path, Path]:
    """Write robot.urdf and robot.yaml into tmp_path; return (yaml path, urdf path)."""
    data = copy.deepcopy(base)
    data["urdf"] = "robot.urdf"
    data.pop("calibration", None)  # the bundled rig's results are not beside the copy
    if mutate is not None:
        mutate(data)
    urdf_path = tmp_path / "robot.urdf"
    if isinstance(urdf, bytes):
        urdf_path.write_bytes(urdf)
    else:
        urdf_path.write_text(urdf)
    yaml_path = tmp_path / "robot.yaml"
    yaml_path.write_text(yaml.safe_dump(data, sort_keys=False))
    return yaml_path, urdf_path


def refused(path: Path, cls: type[ConfigError] = ConfigError) -> ConfigError:
    """Load the robot, expect ``cls``; check the exception is also a ValueError."""
    with pytest.raises(cls) as info:
        SeaRobot.from_yaml(path)
    err = info.value
    assert isinstance(err, ValueError)
    return err


def assert_names(err: ConfigError, file: Path, key: str | None, *fragments: str) -> None:
    msg = str(err)
    assert err.file == str(file.resolve()) or err.file == str(file), msg
    assert str(file.name) in msg, msg
    if key is not None:
        assert err.key == key, msg
        assert f"key '{key}'" in msg, msg
    for f in fragments:
        assert f in msg, f"{f!r} not in {msg!r}"


def at(path: list[str | int], value: Any) -> Callable[[dict[str, Any]], None]:
    """A mutation setting data[path...] = value."""

    def mutate(data: dict[str, Any]) -> None:
        node: Any = data
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return mutate


# --------------------------------------------------------------------- the bundled robots load
@pytest.mark.parametrize("name", bundled_names())
def test_bundled_configs_validate(name: str) -> None:
    cfg = load_config(name)
    assert cfg.name == name
    assert cfg.path == bundled_config_path(name)


def test_bundled_names_are_the_robots_that_load_by_name() -> None:
    """``sea_multilink.bundled_names()``: sorted, the four robots of docs/robots.md at least,
    and each one's config and URDF tracked by git in a source checkout (a configs/ or urdf/
    file that .gitignore hides is bundled here and missing from every clone)."""
    names = bundled_names()
    assert names == sorted(names)
    assert {"paper_rig", "arm3", "panda", "tilt3"} <= set(names)
    files = [bundled_config_path(n) for n in names]
    files += [
        u.resolve()
        for u in map(resolve_urdf, map(load_config, names))
        if ROOT / "urdf" in u.resolve().parents  # not example-robot-data in a .venv here
    ]
    assert all(f.is_file() for f in files)
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    ignored = subprocess.run(
        ["git", "check-ignore", "--no-index", *map(str, files)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert ignored == []


def test_unknown_bundled_robot_lists_the_bundled_ones() -> None:
    with pytest.raises(ConfigError, match=r"no bundled robot called 'nope'.*'arm3'.*'panda'"):
        load_config("nope")


def test_a_config_round_trips_through_parse_config() -> None:
    cfg = load_config("arm3")
    again = parse_config(cfg.model_dump(mode="json"), cfg.path)
    assert again == cfg


# --------------------------------------------------------------------- the URDF file itself
def test_missing_urdf_file(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["urdf"], "no_such_robot.urdf"))
    err = refused(y)
    assert_names(err, y, "urdf", "'no_such_robot.urdf'", "not found", "relative to the YAML")
    assert str(tmp_path / "no_such_robot.urdf") in str(err)
    assert "example-robot-data:" in str(err)  # the other allowed form


def test_unreadable_urdf(tmp_path: Path) -> None:
    (tmp_path / "adir.urdf").mkdir()
    y, _ = write(tmp_path, at(["urdf"], "adir.urdf"))
    err = refused(y)
    assert_names(err, y, "urdf", "cannot read", "'adir.urdf'", "existing URDF file")


def test_malformed_urdf_xml_surfaces_the_parser_message(tmp_path: Path) -> None:
    y, u = write(tmp_path, urdf=RIG_URDF.replace("</robot>", ""))
    err = refused(y)
    assert_names(err, u, None, "XML parser", "no element found", "line ", "well-formed XML")


def test_urdf_with_bytes_that_are_not_utf8(tmp_path: Path) -> None:
    bad = RIG_URDF.encode().replace(b'<robot name="paper_rig">', b'<robot name="rig\xff\xfe">')
    y, u = write(tmp_path, urdf=bad)
    err = refused(y)
    assert_names(err, u, None, "XML parser", "invalid token", "line ")


def test_urdf_root_must_be_robot(tmp_path: Path) -> None:
    y, u = write(tmp_path, urdf='<?xml version="1.0"?><model name="x"/>')
    assert_names(refused(y), u, None, "<model>", "<robot>")


def test_example_robot_data_path_that_does_not_exist(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["urdf"], "example-robot-data:nope_description/urdf/nope.urdf"))
    assert_names(refused(y), y, "urdf", "'nope_description/urdf/nope.urdf'", "example-robot-data")


# --------------------------------------------------------------------- names against the URDF
def test_joint_name_not_in_urdf_lists_the_valid_ones(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["joints", 0, "name"], "knee"))
    err = refused(y)
    assert_names(err, y, "joints[0].name", "'knee'", "not in the URDF", "['joint']")


def test_joint_name_not_in_urdf_lists_all_movable_joints(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["joints", 1, "name"], "shouldr"), urdf=ARM_URDF, base=ARM_YAML)
    err = refused(y)
    assert_names(err, y, "joints[1].name", "'shouldr'", "['base_yaw', 'elbow', 'shoulder']")


@pytest.mark.parametrize("section", ["accelerometers", "contacts"])
def test_link_name_not_in_urdf_lists_the_valid_ones(tmp_path: Path, section: str) -> None:
    y, _ = write(tmp_path, at([section, 0, "link"], "forearm"))
    err = refused(y)
    assert_names(err, y, f"{section}[0].link", "'forearm'", "not in the URDF", "['base', 'link']")


def test_prismatic_joint_listed_as_sea(tmp_path: Path) -> None:
    urdf = RIG_URDF.replace('type="revolute"', 'type="prismatic"')
    y, _ = write(tmp_path, urdf=urdf)
    err = refused(y)
    assert_names(err, y, "joints[0].name", "is prismatic", "revolute or continuous")


@pytest.mark.parametrize("axis", ["0 0 0", "0 0 nan", "0 1"])
def test_a_joint_axis_that_is_not_a_direction(tmp_path: Path, axis: str) -> None:
    """Pinocchio normalises the axis: a zero one made every quantity of the joint NaN (the
    simulator's controller returned NaN at t = 0), and `check` passed."""
    urdf = RIG_URDF.replace('<axis xyz="0 0 1"/>', f'<axis xyz="{axis}"/>')
    y, u = write(tmp_path, urdf=urdf)
    err = refused(y, ModelError)
    assert_names(err, u, None, "joint 'joint'", f'<axis xyz="{axis}">', "not all zero")


@pytest.mark.parametrize(
    "mount, key, fragment",
    [
        ({"theta_S": 30.0, "d_S": 0.0, "r_S": 0.2, "alpha_S": 0.0}, "mount.theta_S", "30° is"),
        ({"xyz": [0.2, 0.0, 0.0], "rpy": [0.0, 90.0, 0.0]}, "mount.rpy", "90° is 1.5708 rad"),
        ({"theta_S": 0.5, "d_S": 15.0, "r_S": 5.0, "alpha_S": 0.3}, "mount", "in cm or degrees"),
    ],
)
def test_a_mount_in_degrees_or_centimetres_is_refused(
    tmp_path: Path, mount: dict[str, Any], key: str, fragment: str
) -> None:
    """Angles beyond ±2π and a sensor further from its joint than twice the robot's size (a
    user's DH mount in degrees and cm passed `check` as a sensor 16 m from a 0.4 m link)."""
    y, _ = write(tmp_path, at(["accelerometers", 0, "mount"], mount))
    err = refused(y)
    assert_names(err, y, f"accelerometers[0].{key}", fragment)


def test_a_mount_mixing_both_forms_is_named_as_such(tmp_path: Path) -> None:
    """It read "unknown key 'theta_S'; allowed ['rpy', 'xyz']", as if DH keys were wrong."""
    mount = {"theta_S": 0.3, "d_S": 0.15, "r_S": 0.05, "alpha_S": 0.2, "xyz": [0, 0, 0]}
    y, _ = write(tmp_path, at(["accelerometers", 0, "mount"], mount))
    err = refused(y)
    assert_names(err, y, "accelerometers[0].mount", "not keys of both")


def test_a_control_period_in_milliseconds_is_refused(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["Ts"], 2))
    err = refused(y)
    assert_names(err, y, "Ts", "2 s is not a control period", "0.002")


def test_a_mimic_joint_is_not_an_sea_joint(tmp_path: Path) -> None:
    """``<mimic>`` couples a joint to another; sea_multilink does not model the coupling, so a
    mimic listed as an SEA joint (or locked while its leader is one) is refused, not run as
    an independent joint."""
    urdf = ARM_URDF.replace(
        '<axis xyz="0 0.8660254037844386 0.5"/>',
        '<axis xyz="0 0.8660254037844386 0.5"/><mimic joint="shoulder" multiplier="1"/>',
    )
    assert urdf != ARM_URDF
    y, _ = write(tmp_path, urdf=urdf, base=ARM_YAML)
    err = refused(y)
    assert_names(err, y, "joints[2].name", "'elbow' mimics 'shoulder'", "locked_joints")

    def lock_elbow(d: dict[str, Any]) -> None:
        d["joints"] = [j for j in d["joints"] if j["name"] != "elbow"]
        d["locked_joints"] = {"elbow": 0.0}
        d["accelerometers"] = [a for a in d["accelerometers"] if a["joint"] != "elbow"]
        d.pop("contacts", None)

    y, _ = write(tmp_path, lock_elbow, urdf=urdf, base=ARM_YAML)
    err = refused(y)
    assert_names(err, y, "locked_joints.elbow", "mimics the SEA joint 'shoulder'")


def test_fixed_joint_listed_as_sea_is_not_told_to_lock_it(tmp_path: Path) -> None:
    """A fixed joint cannot be locked (it does not move): the message says to remove it."""
    urdf = RIG_URDF.replace('type="revolute"', 'type="fixed"')
    y, _ = write(tmp_path, urdf=urdf)
    err = refused(y)
    assert_names(err, y, "joints[0].name", "is fixed in the URDF", "remove it from 'joints'")
    assert "locked_joints instead" not in str(err)


def test_duplicate_yaml_key_is_refused(tmp_path: Path) -> None:
    """PyYAML keeps the last of two equal keys (stiffness 280, then 28): refused instead."""
    y, _ = write(tmp_path)
    text = y.read_text()
    assert "  stiffness: 280.0\n" in text
    y.write_text(text.replace("  stiffness: 280.0\n", "  stiffness: 280.0\n  stiffness: 28.0\n"))
    err = refused(y)
    assert_names(err, y, None, "duplicate key 'stiffness'", "first given on line")


def test_latin1_yaml_is_refused_with_the_encoding_named(tmp_path: Path) -> None:
    y, _ = write(tmp_path)
    y.write_bytes(("# Réglage du banc d'essai\n" + y.read_text()).encode("latin-1"))
    err = refused(y)
    assert_names(err, y, None, "not UTF-8 text", "byte 0xe9", "save the file as UTF-8")


def test_movable_joint_neither_listed_nor_locked(tmp_path: Path) -> None:
    def drop_shoulder(data: dict[str, Any]) -> None:
        data["joints"] = [j for j in data["joints"] if j["name"] != "shoulder"]
        data["accelerometers"] = [a for a in data["accelerometers"] if a["joint"] != "shoulder"]

    y, _ = write(tmp_path, drop_shoulder, urdf=ARM_URDF, base=ARM_YAML)
    err = refused(y)
    assert_names(err, y, "joints", "['shoulder']", "neither", "locked_joints")


def test_locking_a_joint_removes_it_from_the_model(tmp_path: Path) -> None:
    def lock_shoulder(data: dict[str, Any]) -> None:
        data["joints"] = [j for j in data["joints"] if j["name"] != "shoulder"]
        data["accelerometers"] = [a for a in data["accelerometers"] if a["joint"] != "shoulder"]
        data["locked_joints"] = {"shoulder": 0.3}

    y, _ = write(tmp_path, lock_shoulder, urdf=ARM_URDF, base=ARM_YAML)
    robot = SeaRobot.from_yaml(y)
    assert robot.joint_names == ("base_yaw", "elbow")


def test_locked_joint_not_in_urdf(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["locked_joints"], {"wrist": 0.0}))
    err = refused(y)
    assert_names(err, y, "locked_joints.wrist", "'wrist'", "['joint']")


def test_joint_both_sea_and_locked(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["locked_joints"], {"joint": 0.0}))
    assert_names(refused(y), y, "locked_joints", "['joint']", "either one or the other")


# --------------------------------------------------------------------- signs and ranges
POSITIVE = [
    (["joints", 0, "stiffness"], "joints[0].stiffness"),
    (["joints", 0, "motor_inertia"], "joints[0].motor_inertia"),
    (["accelerometers", 0, "rate"], "accelerometers[0].rate"),
    (["joints", 0, "torque_sensor", "rate"], "joints[0].torque_sensor.rate"),
    (["Ts"], "Ts"),
]


@pytest.mark.parametrize("value", [-1.5, 0.0])
@pytest.mark.parametrize(("path", "key"), POSITIVE, ids=[k for _, k in POSITIVE])
def test_non_positive_values(tmp_path: Path, path: list[str | int], key: str, value: float) -> None:
    y, _ = write(tmp_path, at(path, value))
    err = refused(y)
    assert_names(err, y, key, f"value {value!r} is not allowed", "greater than 0")


def test_encoder_bits_out_of_range(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["joints", 0, "link_encoder_bits"], 40))
    assert_names(refused(y), y, "joints[0].link_encoder_bits", "40", "less than or equal to 32")


def test_non_numeric_value(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["joints", 0, "stiffness"], "stiff"))
    assert_names(refused(y), y, "joints[0].stiffness", "'stiff'", "valid number")


BOOLEAN_NUMBERS = [
    (["joints", 0, "stiffness"], True, "joints[0].stiffness"),
    (["joints", 0, "motor_encoder_bits"], True, "joints[0].motor_encoder_bits"),
    (["accelerometers", 0, "bias"], [True, 0.0, 0.0], "accelerometers[0].bias"),
    (["sim", "seed"], False, "sim.seed"),
    (["home"], [True], "home"),
]


@pytest.mark.parametrize(
    ("path", "value", "key"), BOOLEAN_NUMBERS, ids=[k for *_, k in BOOLEAN_NUMBERS]
)
def test_a_yaml_boolean_is_not_a_number(
    tmp_path: Path, path: list[str | int], value: Any, key: str
):
    """``stiffness: yes`` is a YAML boolean; pydantic alone would load it as K = 1 N·m/rad."""
    y, _ = write(tmp_path, at(path, value))
    assert_names(refused(y), y, key, "is not allowed", "boolean")


def test_a_boolean_key_still_takes_a_boolean(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["estimation", "sensor_delay"], True))
    assert SeaRobot.from_yaml(y).config.estimation.sensor_delay is True


def test_substeps_below_two(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["sim", "substeps"], 1))
    assert_names(refused(y), y, "sim.substeps", "value 1", "greater than or equal to 2")


# --------------------------------------------------------------------- duplicates
def test_duplicate_joint_names(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["joints", 1, "name"], "base_yaw"), urdf=ARM_URDF, base=ARM_YAML)
    err = refused(y)
    assert_names(err, y, "joints", "duplicate name 'base_yaw'", "joints[0]", "joints[1]", "unique")
    assert "stiffness" not in str(err)  # the message does not dump the whole file


def test_duplicate_accelerometer_names(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["accelerometers", 2, "name"], "acc_link1"), ARM_URDF, ARM_YAML)
    err = refused(y)
    assert_names(err, y, "accelerometers", "duplicate name 'acc_link1'", "accelerometers[2]")


# --------------------------------------------------------------------- accelerometers and contacts
def test_accelerometer_on_the_base_link(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["accelerometers", 0, "link"], "base"))
    err = refused(y)
    assert_names(err, y, "accelerometers[0].link", "'base'", "no SEA joint moves")


def test_accelerometer_joint_that_does_not_move_its_link(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["accelerometers", 0, "joint"], "elbow"), ARM_URDF, ARM_YAML)
    err = refused(y)
    assert_names(err, y, "accelerometers[0].joint", "'elbow'", "'link1'", "['base_yaw']")


def test_accelerometer_joint_that_is_not_an_sea_joint(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["accelerometers", 0, "joint"], "hip"))
    assert_names(refused(y), y, "accelerometers[0].joint", "'hip'", "SEA joints are ['joint']")


def test_contact_on_the_base_link(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["contacts", 0, "link"], "base"))
    assert_names(refused(y), y, "contacts[0].link", "'base'", "no SEA joint moves")


def test_plate_normal_zero(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["contacts", 0, "plate", "normal"], [0.0, 0.0, 0.0]))
    err = refused(y)
    assert_names(err, y, "contacts[0].plate.normal", "[0.0, 0.0, 0.0]", "non-zero vector")


def test_mount_that_is_no_mapping(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["accelerometers", 0, "mount"], 3))
    err = refused(y)
    assert_names(err, y, "accelerometers[0].mount", "value 3", "theta_S", "xyz, rpy")


def test_dh_mount_missing_a_parameter(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["accelerometers", 0, "mount"], {"theta_S": 0, "r_S": 0.3}))
    err = refused(y)
    assert_names(err, y, "accelerometers[0].mount.d_S", "missing", "'alpha_S'")


def test_xyz_mount_with_two_coordinates(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["accelerometers", 0, "mount"], {"xyz": [0.1, 0.2]}))
    err = refused(y)
    assert_names(err, y, "accelerometers[0].mount.xyz[2]", "3-vector")


# --------------------------------------------------------------------- YAML
@pytest.mark.parametrize(
    ("path", "key", "allowed"),
    [
        (["foo"], "foo", "'Ts', 'accelerometers'"),
        (["Stiffness"], "Stiffness", "'joints', 'locked_joints'"),
        (["joints", 0, "stifness"], "joints[0].stifness", "'stiffness', 'torque_limit'"),
        (["accelerometers", 0, "mount", "beta_S"], "accelerometers[0].mount.beta_S", "'alpha_S'"),
        (["sim", "dt"], "sim.dt", "['seed', 'substeps']"),
    ],
)
def test_unknown_key_lists_the_allowed_ones(
    tmp_path: Path, path: list[str | int], key: str, allowed: str
) -> None:
    y, _ = write(tmp_path, at(path, 1))
    err = refused(y)
    assert_names(err, y, key, f"unknown key '{path[-1]}'", "allowed keys here", allowed)


def test_unknown_key_in_an_xyz_mount_lists_the_xyz_keys(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["accelerometers", 1, "mount", "yaw"], 0.0), ARM_URDF, ARM_YAML)
    err = refused(y)
    assert_names(err, y, "accelerometers[1].mount.yaw", "['rpy', 'xyz']")
    assert "theta_S" not in str(err)


def test_missing_required_key(tmp_path: Path) -> None:
    y, _ = write(tmp_path, lambda d: d.pop("Ts"))
    assert_names(refused(y), y, "Ts", "required key is missing", "'name', 'urdf', 'Ts', 'joints'")


def test_a_misspelt_required_key_is_named(tmp_path: Path) -> None:
    """`stifness` for `stiffness`: the key is both missing and unknown; the message names the
    misspelling (it said only "required key is missing ... (and 2 more problems)")."""

    def misspell(d: dict) -> None:  # type: ignore[type-arg]
        d["joints"][0]["stifness"] = d["joints"][0].pop("stiffness")

    y, _ = write(tmp_path, misspell)
    assert_names(
        refused(y), y, "joints[0].stiffness", "required key is missing",
        "the unknown key 'stifness': 'stiffness' misspelt?",
    )  # fmt: skip


def test_yaml_syntax_error(tmp_path: Path) -> None:
    y = tmp_path / "robot.yaml"
    y.write_text("name: rig\njoints: [\n  {name: joint, stiffness: 280\nTs: 0.002\n")
    err = refused(y)
    assert_names(err, y, None, "not valid YAML", "line ")


def test_yaml_that_is_not_a_mapping(tmp_path: Path) -> None:
    y = tmp_path / "robot.yaml"
    y.write_text("- just\n- a list\n")
    assert_names(refused(y), y, None, "mapping", "got list")


def test_missing_yaml_file(tmp_path: Path) -> None:
    y = tmp_path / "absent.yaml"
    assert_names(refused(y), y, None, "cannot read the robot config")


# --------------------------------------------------------------------- masses and inertias
def test_mass_that_is_not_a_number(tmp_path: Path) -> None:
    # Pinocchio itself would load this as mass 0.0 without a word.
    y, u = write(tmp_path, urdf=RIG_URDF.replace(RIG_MASS, '<mass value="abc"/>'))
    err = refused(y, ModelError)
    assert_names(err, u, None, "link 'link'", "'abc'", "finite number >= 0")


def test_negative_mass(tmp_path: Path) -> None:
    y, u = write(tmp_path, urdf=RIG_URDF.replace(RIG_MASS, '<mass value="-2.0"/>'))
    assert_names(refused(y, ModelError), u, None, "link 'link'", "'-2.0'", ">= 0")


def test_zero_mass_moving_link(tmp_path: Path) -> None:
    y, u = write(tmp_path, urdf=RIG_URDF.replace(RIG_MASS, '<mass value="0"/>'))
    err = refused(y, ModelError)
    assert_names(err, u, None, "link 'link'", "joint 'joint'", "mass 0.0 kg", "mass > 0")


def test_zero_mass_moving_link_without_inertial(tmp_path: Path) -> None:
    start, end = RIG_URDF.index("<inertial>"), RIG_URDF.index("</inertial>") + len("</inertial>")
    y, u = write(tmp_path, urdf=RIG_URDF[:start] + RIG_URDF[end:])
    assert_names(refused(y, ModelError), u, None, "link 'link'", "mass 0.0 kg")


def test_zero_mass_middle_link_of_a_chain(tmp_path: Path) -> None:
    urdf = ARM_URDF.replace('<mass value="3.0"/>', '<mass value="0.0"/>')
    y, u = write(tmp_path, urdf=urdf, base=ARM_YAML)
    assert_names(refused(y, ModelError), u, None, "link 'link2'", "joint 'shoulder'", "mass > 0")


def test_inertia_not_positive_definite(tmp_path: Path) -> None:
    y, u = write(tmp_path, urdf=RIG_URDF.replace('ixx="0.002"', 'ixx="-0.002"'))
    err = refused(y, ModelError)
    assert_names(err, u, None, "link 'link'", "not positive definite", "-0.002")


@pytest.mark.parametrize(
    ("where", "name"),
    [("accelerometers", "acc,link1"), ("contacts", ' "plate"'), ("robot", "arm,3")],
)
def test_a_name_that_cannot_head_a_log_column_is_refused(
    tmp_path: Path, where: str, name: str
) -> None:
    """A sensor named 'acc,link1' passed `check`, and `simulate` then failed writing the log
    without naming the file or the key: names head log columns, written unquoted."""

    def rename(d: dict[str, Any]) -> None:
        if where == "robot":
            d["name"] = name
        else:
            d[where][0]["name"] = name

    y, _ = write(tmp_path, rename)
    key = "name" if where == "robot" else f"{where}[0].name"
    assert_names(refused(y), y, key, repr(name), "heads log columns")


def test_a_thin_rod_is_a_link_but_not_spun_about_its_own_axis(tmp_path: Path) -> None:
    """A thin rod's inertia has a zero principal moment about its own axis (example-robot-
    data's finger_edu): a physical body, refused as 'not positive definite' before. A joint
    that spins such a rod about the rod's own axis moves no inertia (M_jj = 0): refused."""
    rod = RIG_URDF.replace('ixx="0.002"', 'ixx="0"')  # the rig's link along x, its joint z
    y, _ = write(tmp_path, urdf=rod)
    robot = SeaRobot(load_config(y))
    assert robot.mass_matrix(np.zeros(1))[0, 0] > 0.1  # m d² + I about the joint axis
    spun = RIG_URDF.replace('<origin xyz="0.25 0.000871071238811 0"/>', '<origin xyz="0 0 0"/>')
    spun = spun.replace('ixx="0.002"', 'ixx="0.137288205552575"').replace(
        'izz="0.137288205552575"', 'izz="0"'
    )
    assert spun.count('izz="0"') == 1
    y, u = write(tmp_path, urdf=spun)
    assert_names(refused(y, ModelError), u, None, "joint 'joint'", "moves no inertia", "M_jj")


def test_inertia_with_a_large_product_is_not_positive_definite(tmp_path: Path) -> None:
    # Diagonal entries all positive, but the ixy product makes one principal moment negative.
    urdf = RIG_URDF.replace('ixy="0"', 'ixy="0.05"', 1)
    y, u = write(tmp_path, urdf=urdf)
    assert_names(refused(y, ModelError), u, None, "link 'link'", "not positive definite")


def test_inertia_violating_the_triangle_inequality(tmp_path: Path) -> None:
    # 0.3 > 0.1373 + 0.1373: no rigid body has these principal moments.
    y, u = write(tmp_path, urdf=RIG_URDF.replace('ixx="0.002"', 'ixx="0.3"'))
    err = refused(y, ModelError)
    assert_names(err, u, None, "link 'link'", "triangle inequality", "0.3", "I1 + I2 >= I3")


def test_bad_inertia_on_a_link_of_the_arm_names_that_link(tmp_path: Path) -> None:
    urdf = ARM_URDF.replace('ixx="0.000625"', 'ixx="0.04"')  # link3: 0.04 > 2 * 0.015625
    y, u = write(tmp_path, urdf=urdf, base=ARM_YAML)
    assert_names(refused(y, ModelError), u, None, "link 'link3'", "triangle inequality")


# ------------------------------------------------------------------- estimation and home keys
@pytest.mark.parametrize(
    ("key", "value", "fragments"),
    [
        ("offset", "kalman", ("'kalman'", "'measured' or 'model'")),
        ("jerk_psd", -1.0, ("-1", "greater than 0")),
        ("sweeps", 0, ("0", "greater than or equal to 1")),
        ("jerk_psd_window", -0.01, ("-0.01", "greater than or equal to 0")),
        ("foo", 1, ("unknown key 'foo'", "jerk_psd", "offset")),
    ],
)
def test_bad_estimation_settings(tmp_path: Path, key: str, value: Any, fragments: tuple[str, ...]):
    path, _ = write(tmp_path, at(["estimation"], {key: value}))
    assert_names(refused(path), path, f"estimation.{key}", *fragments)


def test_home_needs_one_angle_per_joint(tmp_path: Path) -> None:
    path, _ = write(tmp_path, at(["home"], [0.1, 0.2]))
    assert_names(refused(path), path, "home", "2 values", "one angle [rad] per joint (1)")


def test_a_sensor_faster_than_the_control_rate_is_named(capsys: pytest.CaptureFixture[str]) -> None:
    """A rate above 1/Ts cannot be logged (one sample per tick at most): `check` names the key,
    the rate and what is logged; the simulator indeed delivers one sample per tick."""
    import dataclasses

    from sea_multilink.cli import main
    from sea_multilink.config import faster_than_the_loop
    from sea_multilink.experiments.scenarios import run_scenario, seven_stage

    assert faster_than_the_loop(load_config("paper_rig")) == []
    assert faster_than_the_loop(load_config("panda")) == [("joints[3].torque_sensor.rate", 1000.0)]
    cfg = load_config("paper_rig")
    fast = cfg.model_copy(
        update={"accelerometers": [cfg.accelerometers[0].model_copy(update={"rate": 1000.0})]}
    )
    assert faster_than_the_loop(fast) == [("accelerometers[0].rate", 1000.0)]
    robot = SeaRobot(fast)
    log = run_scenario(robot, dataclasses.replace(seven_stage(robot), duration=0.2)).log
    assert int(np.isfinite(log.acc[:, 0, 0]).sum()) == log.n_ticks  # 500 samples/s, not 1000
    assert main(["check", "panda"]) == 0
    err = capsys.readouterr().err
    assert (
        "key 'joints[3].torque_sensor.rate': 1000 Hz is above the control rate 1/Ts = 500 Hz" in err
    )
    assert "logged at 500 samples/s" in err


def test_home_in_degrees_is_named_as_such(tmp_path: Path) -> None:
    y, _ = write(tmp_path, at(["home"], [45.0]))
    assert_names(refused(y), y, "home[0]", "45 looks like degrees: 0.7854 rad", "in radians")


def test_check_warns_about_gravity_that_is_not_earths(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """gravity: [0, 0, -1] (written in g) loaded and was used by every model term: `check`
    warns; the bundled rig's does not."""
    from sea_multilink.cli import main

    y, _ = write(tmp_path, at(["gravity"], [0.0, 0.0, -1.0]))
    assert main(["check", str(y)]) == 0
    assert "key 'gravity'" in capsys.readouterr().err
    assert main(["check", "paper_rig"]) == 0
    assert "gravity" not in capsys.readouterr().err
