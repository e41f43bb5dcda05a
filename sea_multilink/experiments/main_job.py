"""The main job: the paper's whole pipeline on one robot, into one run directory.

``sea-multilink run [CONFIG]`` calls :func:`run_main_job`:

1. estimation (section 6.2): the seven-stage experiment simulated with the configured sensors,
   the estimators run over it (EKF + DE, and MOB / RTOB at the gains that match DE's noise),
   the metric table; ``log.csv``, ``estimates.csv``, ``metrics.txt``;
2. identification (sections 2, 3.3, 6.1): an optimised excitation, a static stiffness run and
   a validation run simulated and identified, and each accelerometer calibrated from a
   one-joint-at-a-time run; ``calibration/`` (result files and Figure 14, residual figures)
   and ``identification.txt``;
3. control (section 6.3): the poles designed on the linearised sampled loop (as ``control``
   does; the paper's ω_link where it is stable), then the same force step under PD,
   resonance ratio and resonance ratio with compensation; ``figures/force_steps.*``
   (Figure 18) and ``control.txt``.

A part that cannot be done for a robot (e.g. too little excitation, no contact for a force
step) is reported in its text file with the reason, and the others go on. Everything is
saved before anything is printed.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sea_multilink.control.force import ForceControlSettings
from sea_multilink.errors import InputError, OutputError, SeaError
from sea_multilink.estimation.estimates_file import write_estimates
from sea_multilink.estimation.estimator import (
    EstimateSeries,
    EstimatorSettings,
    estimate_log,
    warm_up,
)
from sea_multilink.estimation.metrics import evaluate, false_torque_warnings, format_table
from sea_multilink.estimation.tuning import with_matched_observers
from sea_multilink.experiments.force_step import (
    RR_COMP_MAX_OVERSHOOT,
    RR_COMP_MAX_STEADY_STATE_ERROR,
    compare_controllers,
    force_step_series,
)
from sea_multilink.experiments.identification_runs import (
    run_excitation,
    stiffness_steps,
)
from sea_multilink.experiments.loop_analysis import design_poles
from sea_multilink.experiments.scenarios import (
    calibration,
    run_scenario,
    seven_stage,
    seven_stage_failure,
)
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.identification.pipeline import (
    calibrate_sensor,
    identify_dynamics,
    validation_failures,
)
from sea_multilink.io_utils import atomic_write_text
from sea_multilink.log import write_log
from sea_multilink.motion.collisions import check_plan
from sea_multilink.motion.scenario import Scenario, home_pose
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import SimulationResult
from sea_multilink.viz.plots import (
    plot_calibration_residuals,
    plot_force_steps,
    plot_torque_validation,
    save_figure,
)

Progress = Callable[[int, int], None] | None


@dataclass
class EstimationStudy:
    """Part 1 of the main job."""

    result: SimulationResult
    estimates: EstimateSeries
    table: str
    header: str
    sim_wall: float = 0.0
    est_wall: float = 0.0


@dataclass
class MainJobResult:
    """What the main job wrote; the texts are those of the run directory's files."""

    run_dir: Path
    estimation: EstimationStudy
    identification: str = ""
    control: str = ""
    files: list[Path] = field(default_factory=list)
    #: Results that missed their bounds or were left out, each with what to do about it.
    failures: list[str] = field(default_factory=list)


#: Footnotes of the control table: what the figures that look like failures mean.
CONTROL_NOTES = (
    "settling inf: the response never stays within 2 % of the target before the step ends. "
    "rr without compensation is expected to miss the target (the paper's Figure 18: its "
    "steady-state error can exceed 100 %, the torque settling on the wrong side); pd overshoots."
)


def run_estimation(
    robot: SeaRobot,
    run_dir: Path,
    *,
    config: str,
    seed: int | None = None,
    overrides: dict[str, Any] | None = None,
    joint: str | None = None,
    progress_sim: Progress = None,
    progress_est: Progress = None,
) -> EstimationStudy:
    """Seven stages simulated, estimated and evaluated; files in ``run_dir``."""
    import time

    start = time.perf_counter()
    result = run_scenario(robot, seven_stage(robot, joint=joint), seed=seed, progress=progress_sim)
    sim_wall = time.perf_counter() - start
    write_log(run_dir / "log.csv", result.log, meta={**result.meta, "config": config})
    # The simulator is the truth; the estimators use what the robot is believed to be: the
    # identified values where the config points to a calibration (else the same robot).
    nominal = SeaRobot.calibrated(robot.config)
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    match = "mob_gain" not in overrides and "rtob_cutoff" not in overrides
    settings = EstimatorSettings.from_config(nominal, **overrides)
    warm_up(nominal, result.log, settings, signals=match)  # compiling is not the pass's time
    start = time.perf_counter()
    est = estimate_log(nominal, result.log, settings, progress=progress_est, signals=match)
    est_wall = time.perf_counter() - start
    offset = overrides.get("offset", robot.config.estimation.offset)
    header = f"offset mode {offset}"
    if match:
        # MOB and RTOB at the gains that give DE's noise level (estimation/tuning.py)
        est, matched = with_matched_observers(nominal, result.log, est)
        header += "; " + matched
    write_estimates(run_dir / "estimates.csv", est)
    stages = result.meta.get("stages")
    rows = evaluate(est, result.log, stages if isinstance(stages, list) else None)
    table = "\n".join([format_table(rows), *false_torque_warnings(rows)])
    atomic_write_text(run_dir / "metrics.txt", header + "\n" + table + "\n")
    return EstimationStudy(result, est, table, header, sim_wall, est_wall)


def collision_lines(robot: SeaRobot, planned: dict[str, Scenario]) -> list[str]:
    """A WARNING line per planned run that collides (``motion.collisions.check_plan``): the
    main job simulates it as planned (the simulator has no self-collision), a rig refuses it."""
    home = home_pose(robot)
    out = []
    for name, sc in planned.items():
        hit, line = check_plan(robot, sc.reference, sc.duration, home, f"the {name} run")
        if hit is not None:
            out.append(f"WARNING: {line}; simulated as planned, a rig refuses it")
    return out


def run_identification(
    robot: SeaRobot, run_dir: Path, *, seed: int = 0, failures: list[str] | None = None
) -> str:
    """Identify the dynamics and calibrate every accelerometer from simulated runs; result
    files and figures in ``run_dir/calibration``; returns the summary (also written to
    ``run_dir/identification.txt``). What was not identified is appended to ``failures``."""
    failures = [] if failures is None else failures
    out = run_dir / "calibration"
    out.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []
    planned: dict[str, Scenario] = {}  # the runs a rig would follow, checked for collisions
    try:
        excitation = optimize_excitation(robot, maxiter=10, seed=seed)
        validation = optimize_excitation(robot, maxiter=3, seed=seed + 1)
        planned["excitation"] = excitation.scenario()
        planned["validation"] = validation.scenario()
        exc = run_excitation(robot, planned["excitation"], seed=seed).log
        val = run_excitation(robot, planned["validation"], seed=seed + 1).log
        planned["stiffness"] = stiffness_steps(robot)[0]
        stiff = run_scenario(robot, planned["stiffness"], seed=seed).log
        res = identify_dynamics(
            robot, exc, validate=val, stiffness_log=stiff,
            sources={"log": "simulated excitation", "validate": "simulated validation run",
                     "stiffness": "simulated static run"},
        )  # fmt: skip
        res.write(out / "dynamics.yaml")
        series = res.validation_series
        for side in ("link", "motor"):
            fig = plot_torque_validation(
                series["t"], series[side]["measured"], series[side]["predicted"],
                robot.joint_names, side=side,
            )  # fmt: skip
            save_figure(fig, out / f"dynamics_validation_{side}")
        lines.append(f"excitation: condition number {excitation.cond:.3g}")
        for j in res.joints:
            vals = ", ".join(f"{k} = {p.text()}" for k, p in j.params.items())
            lines.append(f"{j.name}: {vals}")
            for key, diag in j.diagnostics.items():
                if isinstance(diag, str) and diag.startswith("not identified"):
                    lines.append(f"{j.name}: {key} {diag}")
                    failures.append(f"identification: joint '{j.name}': {key} {diag}")
        for name, v in res.validation.items():
            lines.append(
                f"validation {name}: link RMS {v['link']['rms_error']:.4g} N·m "
                f"({100 * v['link']['relative_rms']:.2f} %); motor RMS "
                f"{v['motor']['rms_error']:.4g} N·m ({100 * v['motor']['relative_rms']:.2f} %)"
            )
        unfit = validation_failures(res.training_fit, run="training fit")
        for line in [*unfit, *validation_failures(res.validation)]:  # as identify's exit 1
            lines.append(line)
            failures.append(f"identification: {line}")
    except SeaError as e:
        lines.append(f"dynamics: not identified: {e}")
        failures.append(f"identification: dynamics not identified: {e}")
    if robot.sensor_names:
        planned["calibration"] = calibration(robot)
    lines += collision_lines(robot, planned)
    if robot.sensor_names:
        cal = run_scenario(robot, planned["calibration"], seed=seed).log
        for sensor in robot.sensor_names:
            try:
                est, result, _ = calibrate_sensor(
                    robot, cal, sensor, source="simulated calibration run"
                )
            except SeaError as e:
                lines.append(f"accelerometer {sensor}: not calibrated: {e}")
                failures.append(f"calibration: accelerometer '{sensor}' not calibrated: {e}")
                continue
            result.write(out / f"{sensor}.yaml")
            if est.residuals is not None and est.residual_t is not None:
                fig = plot_calibration_residuals(est.residual_t, est.residuals, sensor)
                save_figure(fig, out / f"{sensor}_residuals")
            values = ", ".join(
                f"{n} = {v:.5g}" if ok else f"{n} unobservable"
                for n, v, ok in zip(est.names, est.value, est.observable, strict=True)
            )
            lines.append(
                f"accelerometer {sensor}: {values}; RMS residual "
                f"{np.round(est.rms_residual, 4).tolist()} m/s²; {est.n_used} samples used"
            )
    text = "\n".join(lines)
    atomic_write_text(run_dir / "identification.txt", text + "\n")
    return text


def run_control(
    robot: SeaRobot,
    run_dir: Path,
    *,
    seed: int | None = None,
    failures: list[str] | None = None,
    plant: SeaRobot | None = None,
    settings: dict[str, Any] | None = None,
) -> str:
    """Figure 18 (the same force step under pd, rr, rr+comp) and its metrics; returns the
    table (also written to ``run_dir/control.txt``). An rr+comp step beyond the bounds
    (RR_COMP_MAX_*) is appended to ``failures``."""
    failures = [] if failures is None else failures
    settings = dict(settings or {})
    design_line = (
        f"poles {list(settings['poles'])} × ω_link (as given)" if "poles" in settings else ""
    )
    limit = None  # the design's SensorLimit: a residual no pole location fixes
    designed = "poles" not in settings
    try:
        if designed:  # designed on the linearised sampled loop, as `control`
            fields = {f.name for f in dataclasses.fields(ForceControlSettings)}
            base = ForceControlSettings(**{k: v for k, v in settings.items() if k in fields})
            design = design_poles(robot, settings=base, plant=plant)
            design_line = "pole design: " + design.describe(robot.joint_names)
            if design.poles is None:
                raise InputError(f"{design_line}; give --poles to force one")
            settings["poles"] = design.poles
            limit = design.limit
        runs = compare_controllers(robot, seed=seed, plant=plant, **settings)
    except SeaError as e:
        text = f"force control: not run: {e}"
        failures.append(text)
    else:
        (run_dir / "figures").mkdir(exist_ok=True)
        save_figure(plot_force_steps(*force_step_series(runs)), run_dir / "figures" / "force_steps")
        head = (
            "controller  overshoot [%]  settling 2% [s]  steady-state err [%]  residual osc. [N·m]"
        )
        rows = [head]
        for kind, run in runs.items():
            m = run.metrics
            rows.append(
                f"{kind:<10}  {m.overshoot:13.2f}  {m.settling_time:15.3f}  "
                f"{m.steady_state_error:20.2f}  {m.oscillation:19.4f}"
            )
        text = "\n".join([design_line, *rows, CONTROL_NOTES])
        m = runs["rr+comp"].metrics
        if not (
            m.overshoot <= RR_COMP_MAX_OVERSHOOT
            and m.steady_state_error <= RR_COMP_MAX_STEADY_STATE_ERROR
            and np.isfinite(m.settling_time)
        ):
            if limit is not None:
                why = (
                    f"The sensors limit it, not the poles: {limit.describe()} (docs/control.md, "
                    "'The Talos left arm')"
                )
            elif designed:  # the linearised loop at these poles decays and meets the bars
                why = (
                    f"The linearised loop at the designed poles {list(settings['poles'])} is "
                    "stable and meets the bars, so what it leaves out makes the miss: the "
                    "position-held joints' motor Coulomb friction (init's Z1 and iiwa14), the "
                    "encoders' quantisation, contact loss (docs/control.md, 'Soft "
                    "environments'); `sea-multilink control ROBOT` compares the prediction "
                    "with the simulation"
                )
            else:
                why = (
                    f"The loop is unstable or poorly damped at poles {list(settings['poles'])} "
                    "on this robot: `sea-multilink control ROBOT` prints the pole design; try "
                    "slower poles with `sea-multilink run ROBOT --poles P P P P` (docs/control.md)"
                )
            failures.append(
                f"force control: rr+comp missed its bounds: overshoot {m.overshoot:.1f} % (max "
                f"{RR_COMP_MAX_OVERSHOOT:g}), steady-state error {m.steady_state_error:.1f} % "
                f"(max {RR_COMP_MAX_STEADY_STATE_ERROR:g}), settling {m.settling_time:.3g} s. "
                + why
            )
    atomic_write_text(run_dir / "control.txt", text + "\n")
    return text


#: The files the main job and its report write at the top of a run directory.
RUN_FILES = frozenset(
    {
        "log.csv",
        "log.meta.json",
        "estimates.csv",
        "estimates.meta.json",
        "metrics.txt",
        "identification.txt",
        "control.txt",
        "failures.txt",
        "report.html",
    }
)
#: Its subdirectories and the suffixes of the files it writes in them (figures as PNG + PDF).
RUN_DIRS = {"figures": (".png", ".pdf"), "calibration": (".yaml", ".png", ".pdf")}
#: A temporary file io_utils leaves only when the process is killed mid-write.
_TEMP = re.compile(r"^\..+\.[0-9a-f]{8}\.tmp(\.[^.]+)?$")


def _written_by_run(run_dir: Path) -> tuple[list[Path], list[Path]]:
    """(the files of ``run_dir`` the main job writes, everything else in it)."""
    ours: list[Path] = []
    other: list[Path] = []
    for p in sorted(run_dir.iterdir()):
        if p.name in RUN_DIRS and p.is_dir() and not p.is_symlink():
            for f in sorted(p.iterdir()):
                mine = f.is_file() and (f.suffix in RUN_DIRS[p.name] or _TEMP.match(f.name))
                (ours if mine else other).append(f)
        elif (p.name in RUN_FILES or _TEMP.match(p.name)) and (p.is_file() or p.is_symlink()):
            ours.append(p)
        else:
            other.append(p)
    return ours, other


def prepare_run_dir(run_dir: Path, *, force: bool, inputs: tuple[Path, ...] = ()) -> None:
    """Make ``run_dir`` ready for a run, before any computation: created when missing; an
    earlier run in it is refused (two runs' files would mix) unless ``force``, which deletes
    that run's files (only names the main job writes, :data:`RUN_FILES` and :data:`RUN_DIRS`)
    and refuses when the directory holds anything else or one of the run's ``inputs``.

    Raises:
        OutputError: ``run_dir`` is not a directory; holds an earlier run (without
            ``force``); holds files the main job does not write, or an input (with ``force``).
    """
    if run_dir.exists() and not run_dir.is_dir():
        raise OutputError(f"--out: {run_dir} exists and is not a directory")
    if not run_dir.exists() or not any(run_dir.iterdir()):
        run_dir.mkdir(parents=True, exist_ok=True)
        return
    if not force:
        raise OutputError(
            f"--out: {run_dir} holds an earlier run; a second run into it would mix the two "
            "runs' files: give another --out, move it away, or --force to replace that run"
        )
    ours, other = _written_by_run(run_dir)
    if other:
        shown = ", ".join(str(p) for p in other[:5]) + (" ..." if len(other) > 5 else "")
        raise OutputError(
            f"--force: {run_dir} holds {len(other)} file(s) the main job does not write "
            f"({shown}); --force replaces only a run's own files: move those away first"
        )
    mine = {p.resolve() for p in ours}
    for i in inputs:
        if i.resolve() in mine:
            raise OutputError(
                f"--force: {i}, an input of this run, is in {run_dir}; replacing that run "
                "would delete it: give another --out"
            )
    for p in ours:
        p.unlink()
    for name in RUN_DIRS:
        if (run_dir / name).is_dir():
            (run_dir / name).rmdir()


def run_main_job(
    config: str,
    out: Path,
    *,
    seed: int | None = None,
    overrides: dict[str, Any] | None = None,
    joint: str | None = None,
    control_settings: dict[str, Any] | None = None,
    identification: bool = True,
    control: bool = True,
    progress_sim: Progress = None,
    progress_est: Progress = None,
    force: bool = False,
) -> MainJobResult:
    """All three parts for the robot of ``config`` (path or bundled name), into
    ``out/<robot>-seven-stage``; the report is written by the caller (viz.report). An
    earlier run there is refused before any computation, or with ``force`` replaced
    (:func:`prepare_run_dir`)."""
    robot = SeaRobot.from_yaml(config, calibrated=False)  # the plant; estimation and control
    # use the robot as believed (SeaRobot.calibrated)
    run_dir = Path(out) / f"{robot.config.name}-seven-stage"
    believed = SeaRobot.calibrated(robot.config)
    files = believed.calibration.files if believed.calibration is not None else ()
    config_files = (robot.config.path,) if robot.config.path is not None else ()
    inputs = (*config_files, robot.urdf_path, *files)
    prepare_run_dir(run_dir, force=force, inputs=tuple(Path(p) for p in inputs))
    study = run_estimation(
        robot, run_dir, config=config, seed=seed, overrides=overrides, joint=joint,
        progress_sim=progress_sim, progress_est=progress_est,
    )  # fmt: skip
    job = MainJobResult(run_dir, study)
    failure = seven_stage_failure(study.result, study.result.meta)
    if failure is not None:
        job.failures.append(f"estimation: {failure}")
    if identification:
        job.identification = run_identification(
            robot, run_dir, seed=seed or 0, failures=job.failures
        )
    if control:
        job.control = run_control(
            SeaRobot.calibrated(robot.config),
            run_dir,
            seed=seed,
            failures=job.failures,
            plant=robot,
            settings=control_settings,
        )
    atomic_write_text(run_dir / "failures.txt", "".join(f"{f}\n" for f in job.failures) or "none\n")
    return job
