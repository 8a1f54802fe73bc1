"""``lwa4 analyze BAG [BAG ...] [--out DIR]``: metrics, comparison and figures from bags.

For each bag: the run is rebuilt (``analysis.bag``), its metrics recomputed from the joint
states with the arm model and checked against the diagnostics topics (``analysis.metrics``).
Prints a table, writes ``DIR/metrics.json`` ({run: metrics, "comparison": ...}, NaN as null)
and the figures (``analysis.figures``): ``fig2_trajectory.png``, ``fig3_error_objective.png``,
``joints_<run>.png``, ``fig4_postures_<run>.png``, ``posture_<run>.gif``. Runs with person input
also get the contact safety recomputed from the joint states (``analysis.contact``: under
the run's ``"contact"`` key; with two runs ``"comparison"`` holds ``"permissible_speed"``) and
the figures ``contact_distance_mass.png``, ``contact_speeds.png`` and, with two runs,
``permissible_speed_comparison.png``. Runs whose diagnostics hold ``speed_scaling`` and
``path_time`` (the speed governor) get ``"governor"`` (lap time, min σ, the bound
v_c ≤ safety_factor·v_max checked on the recomputed contact, its worst margin;
``analysis.governor``), the figure ``speed_scaling.png`` and, with a run of objective ``none``
among several, ``"lap_comparison"`` and ``lap_times.png``. With a ``minimize_force`` run and a
``none`` or ``maximize_force`` run, ``"clamping_comparison"`` says how often and by how much its
clamping force F_clamp is lower at the same path time (``core.offline.metrics``).

Runs are named after their bag directory, or its parent when that is ambiguous (``lwa4 demo``
writes ``<out>/<objective>/bag``). A bag that cannot be read is reported in one line and
skipped (exit 1; exit 2 if no bag can be read); missing topics give a partial analysis with
warnings.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
import warnings as warnings_module
from pathlib import Path

from ..core.robot.description import DEFAULT_ROBOT, add_robot_argument, from_urdf, load_robot
from ..errors import BagError, ModelError
from ..core.offline.metrics import clamping_comparison
from ..metrics_table import describe_clamping_comparison, format_table
from ..core.offline.warmup import warm_up_if_needed
from ..output_paths import prepare_output_dir



def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bags", nargs="+", type=Path, metavar="BAG",
                        help="rosbag2 bag directories (or .mcap files) written by the recorder")
    parser.add_argument("--out", type=Path, default=Path("out/analysis"),
                        help="directory for metrics.json and the figures (default: %(default)s)")
    parser.add_argument("--no-figures", action="store_true", help="metrics only")
    parser.add_argument("--no-gif", action="store_true", help="skip the posture animations")
    parser.add_argument("--params", type=Path, metavar="FILE",
                        help="the posture_controller ros__parameters YAML the runs used, on top of "
                             "the packaged defaults (they are not in the bag): the person's region "
                             "and radius for the contact recomputation, the lap "
                             "(trajectory.duration), safety_factor and pfl_distance for the speed "
                             "governor's check, e.g. config/pfl_scenario.yaml")
    add_robot_argument(parser, default=None,
                       help_tail="; default: the one the bag's /robot_description names, else lwa4d")


def run_labels(paths) -> list[str]:
    """Unique short names: the bag's directory name, else its parent's, else numbered."""
    names = [p.stem if p.is_file() else p.name for p in paths]
    if len(set(names)) == len(names):
        return names
    parents = [p.parent.name or p.name for p in paths]
    if len(set(parents)) == len(parents):
        return parents
    return [f"{n}_{k + 1}" for k, n in enumerate(names)]


def _clean(value):
    """NaN/inf -> None (strict JSON), recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def _model_for(run, default_model, warnings):
    """The model of the recorded /robot_description if it differs from the packaged URDF."""
    from ..core.robot.model import ArmModel
    if not run.robot_description:
        return default_model
    try:
        packaged = Path(default_model.urdf_path).read_text()
    except OSError:
        packaged = None
    if run.robot_description.strip() == (packaged or "").strip():
        return default_model
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as fh:
        fh.write(run.robot_description)
    try:
        model = ArmModel(fh.name)
        warnings.append("recorded /robot_description differs from the packaged URDF: metrics use "
                        "the recorded one")
        return model
    except ModelError as exc:
        warnings.append(f"recorded /robot_description unusable ({' '.join(str(exc).split())}); "
                        "metrics use the packaged URDF")
        return default_model
    finally:
        Path(fh.name).unlink(missing_ok=True)


def describe_run(name: str, m: dict) -> list[str]:
    """Lines beyond the table: sources, configuration changes, disagreements, topics."""
    lines = [f"{name}: desired from {m.get('desired_source', '-')}; u from {m.get('u_source', '-')}"
             + (f"; human matched by {m['human_matched_by']}" if m.get("human_matched_by") else "")]
    changes = m.get("configuration_changes") or []
    if changes:
        lines.append("  configuration changes (joint-speed peaks): " + "; ".join(
            f"t={c['t_s']:.2f} s, {c['speed_fraction']:.2f}× limit, joints "
            f"{','.join(map(str, c['fastest_joints']))}" for c in changes))
    else:
        lines.append("  configuration changes: none detected after 2 s")
    agreement = m.get("agreement_with_diagnostics") or {}
    if agreement:
        lines.append("  recomputed vs diagnostics: " + ", ".join(
            f"{k} {'agree' if v['agree'] else 'DIFFER'} (max |Δ| {v['max_abs_diff']:.2g})"
            for k, v in agreement.items()))
    cmd = m.get("commands")
    if cmd:
        lines.append(f"  commands: {cmd['count']} ({cmd['invalid']} invalid, {cmd['labelled']} "
                     f"labelled, {cmd['answering_recorded_state']} answer a recorded state); "
                     f"sim_arm warnings on /rosout: {cmd['sim_arm_warnings_on_rosout']} "
                     f"({cmd['sim_arm_rejections_on_rosout']} about rejections)")
    for topic, s in (m.get("topics") or {}).items():
        rate = f"{s['rate_hz']:.1f} Hz" if "rate_hz" in s else "-"
        gap = f", max gap {s['max_gap_s'] * 1e3:.1f} ms" if "max_gap_s" in s else ""
        stamp = (f", stamps {s['stamp_rate_hz']:.1f} Hz, max stamp gap "
                 f"{s['max_stamp_gap_s'] * 1e3:.1f} ms, {s['duplicate_stamps']} duplicate, "
                 f"{s['backward_stamps']} backward") if "stamp_rate_hz" in s else ""
        lines.append(f"  {topic}: {s['count']} msgs, {rate}{gap}{stamp}")
    return lines


def describe_comparison(c: dict) -> str:
    if "error" in c:
        return f"comparison {c['runs'][0]} vs {c['runs'][1]}: {c['error']}"
    a, b = c["runs"]
    intervals = ", ".join(f"{s:.1f}–{e:.1f} s" for s, e in c["a_higher_intervals_s"][:6]) or "none"
    return (f"uᵀJJᵀu {a} vs {b} over {c['common_span_s'][0]:.1f}–{c['common_span_s'][1]:.1f} s: "
            f"{a} higher {100 * c['fraction_of_time_a_higher']:.0f}% of the time (intervals: "
            f"{intervals}); mean ratio {a}/{b} {c['mean_ratio_a_over_b']:.3f}, after "
            f"{c['mean_ratio_after_s']:g} s {c['mean_ratio_a_over_b_after']:.3f}; end ratio "
            f"{c['end_ratio_a_over_b']:.3f}; higher at the end: {c['higher_at_end']}")


class _Arms:
    """The model of each bag's robot: ``robot`` if given (``--robot``), else the description
    the bag's /robot_description carries (sim_arm records it), else the LWA4D; one model per
    robot file."""

    def __init__(self, robot=None):
        self.robot, self._models = robot, {}

    def model_of(self, contents):
        from .bag import ROBOT_DESCRIPTION_TOPIC
        robot, recorded = self.robot, None
        if robot is None:
            descriptions = contents.messages(ROBOT_DESCRIPTION_TOPIC)
            recorded = from_urdf(descriptions[-1].data) if descriptions else None
            robot = recorded
        if robot is None:
            robot = load_robot(DEFAULT_ROBOT)
        key = str(robot.source), str(robot.model_file)
        if key not in self._models:
            self._models[key] = robot.build_model()
        return self._models[key], (self.robot or recorded) is not None


def analyze(bags, out: Path, figures: bool = True, gif: bool = True, stream=None,
            controller_config=None, robot=None) -> dict:
    """Analyse ``bags`` into ``out``; returns {"metrics", "skipped", "figures", "warnings"}.
    Prints to ``stream`` (default: sys.stdout at call time). ``controller_config``: the
    ``ControllerConfig`` the runs used (default: the packaged one), for the contact
    recomputation and the speed governor's check (``analysis.governor``). ``robot``: the
    ``RobotDescription`` of every bag (default: the one each bag records, else the LWA4D)."""
    stream = stream or sys.stdout
    from ..core.control.config import ControllerConfig
    from . import governor as speed_governor
    if controller_config is None:
        from ..core.offline.experiment import controller_defaults
        controller_config = controller_defaults(robot) if robot is not None else \
            ControllerConfig.from_parameters({})
    config = controller_config
    lap_duration = float(config.trajectory.get("duration", 20.0))
    safety_factor, pfl_distance = config.safety_factor, config.pfl_distance
    grecs = {}   # run -> speed_governor.GovernorRecord
    from ..core.robot.model import ArmModel
    from . import figures as fig
    from .bag import build_run, read_bag
    from .metrics import compare_runs, run_metrics
    from . import contact as contact_safety
    default_model = ArmModel()
    arms = _Arms(robot)
    labels = run_labels([Path(b) for b in bags])
    results, recs, skipped, written, general = {}, {}, [], [], []
    crecs = {}   # run -> contact_safety.ContactRecomputed
    for bag, label in zip(bags, labels):
        try:
            with warnings_module.catch_warnings():
                warnings_module.simplefilter("ignore")
                contents = read_bag(bag)
            model, named = arms.model_of(contents)
            run = build_run(contents, model.joint_names, label)
        except BagError as exc:
            skipped.append(f"{label}: {exc}")
            print(f"lwa4 analyze: error: {exc}", file=sys.stderr)
            continue
        if not named:   # a bag recorded before robots were named: its URDF, if it differs
            model = _model_for(run, default_model, run.warnings)
        metrics, rec = run_metrics(run, model)
        results[label] = metrics
        if rec is not None:
            recs[label] = (rec, model)
        contact, crec = contact_safety.analyse_contact(run, rec, model, config)
        if contact is not None:
            metrics["contact"] = contact
            metrics["warnings"] += contact_safety.contact_warnings(contact)
        if crec is not None:
            crecs[label] = crec
        if rec is not None:
            grec = speed_governor.GovernorRecord(run, rec, crec)
            governed = speed_governor.governor_metrics(grec, lap_duration, safety_factor, pfl_distance)
            if governed is not None:
                metrics["governor"], grecs[label] = governed, grec
    if not results:
        raise BagError("no bag could be read: " + "; ".join(skipped))
    names = list(results)
    analysed = [n for n in names if n in recs]
    print(format_table(results, analysed) if analysed else "no run with joint states", file=stream)
    for name in names:
        for line in (describe_run(name, results[name]) if name in recs else []):
            print(line, file=stream)
        if "contact" in results[name]:
            for line in contact_safety.describe_contact(results[name]["contact"]):
                print(line, file=stream)
        if "governor" in results[name]:
            for line in speed_governor.describe_governor(results[name]["governor"]):
                print(line, file=stream)
        for warning in results[name].get("warnings", []):
            print(f"warning: {name}: {warning}", file=stream)
    if len(analysed) >= 2:
        a, b = analysed[0], analysed[1]
        if "maximize_force" in a and "minimize_force" in b:   # minimisation run first
            a, b = b, a
        comparison = compare_runs(a, recs[a][0], b, recs[b][0])
        results["comparison"] = comparison
        print(describe_comparison(comparison), file=stream)
        if a in crecs and b in crecs:
            speeds = contact_safety.compare_permissible_speed(a, crecs[a], b, crecs[b])
            comparison["permissible_speed"] = speeds
            print(contact_safety.describe_speed_comparison(speeds), file=stream)
    laps = speed_governor.lap_comparison(results)
    if laps is not None:
        results["lap_comparison"] = laps
        for line in speed_governor.describe_lap_comparison(laps):
            print(line, file=stream)
    clamping = clamping_comparison({   # at equal path time τ (t where τ was not recorded)
        name: (grecs[name].path_time if name in grecs else crec.t, crec.column("clamping_force"))
        for name, crec in crecs.items()})
    if clamping is not None:
        results["clamping_comparison"] = clamping
        for line in describe_clamping_comparison(clamping):
            print(line, file=stream)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(json.dumps(_clean(results), indent=2) + "\n")
    except OSError as exc:
        raise BagError(f"cannot write to {out}: {exc.strerror or exc}") from None
    written.append(out / "metrics.json")
    if figures and analysed:
        jobs = [("fig2_trajectory.png",
                 lambda p: fig.trajectory_figure(recs[analysed[0]][0], p, analysed[0])),
                ("fig3_error_objective.png",
                 lambda p: fig.error_objective_figure([(n, recs[n][0]) for n in analysed], p))]
        for name in analysed:
            rec, model = recs[name]
            jobs.append((f"joints_{name}.png",
                         lambda p, rec=rec, model=model, name=name:
                         fig.joints_figure(rec, model.limits, p, name)))
            jobs.append((f"fig4_postures_{name}.png",
                         lambda p, rec=rec, model=model, name=name:
                         fig.postures_figure(rec, model, p, name)))
            if gif:
                jobs.append((f"posture_{name}.gif",
                             lambda p, rec=rec, model=model, name=name:
                             fig.posture_animation(rec, model, p, name)))
        contact_runs = [(n, crecs[n]) for n in analysed if n in crecs]
        if contact_runs:
            jobs.append(("contact_distance_mass.png", lambda p: fig.contact_figure(contact_runs, p)))
            jobs.append(("contact_speeds.png", lambda p: fig.approach_speed_figure(contact_runs, p)))
        if grecs:
            jobs.append(("speed_scaling.png", lambda p: speed_governor.speed_scaling_figure(
                [(n, grecs[n]) for n in analysed if n in grecs], p, safety_factor)))
        if laps is not None:
            jobs.append(("lap_times.png", lambda p: speed_governor.lap_time_figure(results, laps, p)))
        speeds = results.get("comparison", {}).get("permissible_speed")
        if speeds and "error" not in speeds:
            a, b = speeds["runs"]
            jobs.append(("permissible_speed_comparison.png",
                         lambda p: fig.permissible_speed_comparison_figure(a, crecs[a], b, crecs[b], p)))
        for filename, job in jobs:
            try:
                written.append(job(out / filename))
            except Exception as exc:  # a figure must not hide the metrics already written
                general.append(f"figure {filename} not written: {type(exc).__name__}: "
                               f"{' '.join(str(exc).split())}")
    for warning in general:
        print(f"warning: {warning}", file=stream)
    print("wrote " + ", ".join(str(p) for p in written), file=stream)
    return {"metrics": results, "skipped": skipped, "figures": written, "warnings": general}


def run(args) -> int:
    start = time.perf_counter()
    prepare_output_dir(args.out, "--out")   # before reading any bag
    warm_up_if_needed(print)                 # a first compile is announced, not silent
    from ..core.offline.experiment import controller_defaults
    robot = None if getattr(args, "robot", None) is None else load_robot(args.robot)
    config = None if robot is None else controller_defaults(robot)
    if getattr(args, "params", None) is not None:
        from ..core.control.config import CONTROLLER_NODE, load_ros_parameters
        from ..errors import InvalidInput
        try:
            config = controller_defaults(robot, load_ros_parameters(args.params, CONTROLLER_NODE))
        except (InvalidInput, OSError) as exc:
            raise BagError(f"--params {args.params}: {' '.join(str(exc).split())}") from None
    result = analyze(args.bags, args.out, figures=not args.no_figures, gif=not args.no_gif,
                     controller_config=config, robot=robot)
    runs = [k for k in result["metrics"] if k not in ("comparison", "lap_comparison",
                                                      "clamping_comparison")]
    print(f"lwa4 analyze: {len(runs)} run(s) "
          f"in {time.perf_counter() - start:.1f} s")
    return 1 if result["skipped"] else 0
