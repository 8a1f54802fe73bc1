#!/usr/bin/env python3
"""The benchmarks' results files and the documentation tables filled from them.

Every benchmark script makes a ``Results`` when it starts (the load average is read then)
and writes it when it ends, to ``benchmarks/results/<benchmark>.json``:

    results = Results("bench_core")
    results.add("cycle_median_us", 18.6, "µs", label="PostureController.compute, median",
                target="<= 100")
    results.write()

A file holds the figures, the command that produced them, the commit (``+dirty`` when the
tree had uncommitted changes), the date (UTC), the machine (usable cores, CPU model) and the
load average at start and end, so a figure measured on a busy machine says so. Figures of a
deterministic run (the offline experiments) are marked ``deterministic``: any machine gives
the same numbers.

    python benchmarks/results.py --fill README.md docs/*.md benchmarks/README.md
    python benchmarks/results.py --check README.md docs/*.md benchmarks/README.md

``--fill`` replaces each block between ``<!-- BEGIN GENERATED: results:<table> -->`` and
``<!-- END GENERATED: results:<table> -->`` with ``<table>`` built from the files (``TABLES``
below, or ``all``: every figure of every file); ``--check`` exits 1 naming the stale blocks.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS_DIR = ROOT / "benchmarks" / "results"
#: a machine counts as idle while the 1-min load average stays below this share of its cores
IDLE_LOAD_PER_CORE = 0.25


#: ``git status`` arguments that count as a change of the measured code: tracked files, but
#: not the results files themselves (a run of several benchmarks rewrites them one by one)
DIRTY_CHECK = ("status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)benchmarks/results")


def commit(root: Path = ROOT) -> str:
    """The checkout's commit (``+dirty`` with uncommitted changes of the code), or ``unknown``."""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
                              capture_output=True, text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), *DIRTY_CHECK],
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def cpu_model() -> str:
    """The CPU model name of /proc/cpuinfo (``platform.processor()`` elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def machine() -> dict:
    return {"cores": usable_cores(), "cpu_count": os.cpu_count(), "cpu_model": cpu_model(),
            "python": platform.python_version(), "system": platform.platform()}


def _finite_or_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class Results:
    """The figures of one benchmark run (module doc).

    Args:
        benchmark: the file stem, e.g. ``bench_core``; the file is ``<benchmark>.json``.
        argv: the command line (default ``sys.argv``), recorded as the command.
        deterministic: the figures do not depend on the machine (simulated time only).
    """

    def __init__(self, benchmark: str, argv=None, deterministic: bool = False):
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", benchmark):
            raise ValueError(f"benchmark name {benchmark!r}: use letters, digits, '_', '-', '.'")
        self.benchmark = benchmark
        argv = list(sys.argv if argv is None else argv)
        if argv and Path(argv[0]).suffix == ".py":
            argv[0] = os.path.relpath(Path(argv[0]).resolve(), ROOT)
            argv.insert(0, "python")
        self.command = shlex.join(argv)
        self.deterministic = bool(deterministic)
        self.started = datetime.datetime.now(datetime.timezone.utc)
        self.load_start = list(os.getloadavg())
        self.figures: dict[str, dict] = {}

    def add(self, key: str, value, unit: str = "", *, label: str | None = None,
            target: str | None = None, digits: int = 3, deterministic: bool | None = None) -> None:
        """One figure: ``value`` (a number, or a name such as a link) in ``unit``; ``target``
        like ``"<= 100"`` or ``">= 0.99"`` (same unit); shown with ``digits`` significant
        digits; ``deterministic`` (default: the run's) when it does not depend on the machine."""
        if key in self.figures:
            raise ValueError(f"figure {key!r} added twice")
        if isinstance(value, str):
            stored, text = value, value
        else:
            number = float(value)
            stored, text = _finite_or_none(number), format_value(number, digits)
        self.figures[key] = {"value": stored, "unit": unit, "label": label or key, "target": target,
                             "text": text,
                             "deterministic": self.deterministic if deterministic is None else bool(deterministic)}

    def document(self) -> dict:
        load_end = list(os.getloadavg())
        cores = usable_cores()
        return {"benchmark": self.benchmark, "command": self.command, "commit": commit(),
                "date": self.started.isoformat(timespec="seconds"),
                "machine": machine(), "load_average_start": self.load_start,
                "load_average_end": load_end, "deterministic": self.deterministic,
                "idle": self.load_start[0] < IDLE_LOAD_PER_CORE * cores,
                "figures": self.figures}

    def write(self, directory: Path | None = None) -> Path:
        """Write ``<directory>/<benchmark>.json`` (default ``benchmarks/results``) and say so."""
        directory = Path(directory) if directory is not None else RESULTS_DIR
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / f"{self.benchmark}.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.document(), indent=2, ensure_ascii=False) + "\n")
        os.replace(tmp, path)
        print(f"results: {os.path.relpath(path, Path.cwd())}")
        return path


def format_value(value: float, digits: int = 3) -> str:
    """``digits`` significant digits; whole numbers from 10**digits on; ``n/a`` if not finite."""
    if not math.isfinite(value):
        return "n/a"
    return f"{value:.0f}" if abs(value) >= 10 ** digits else f"{value:.{digits}g}"


def target_met(value, target: str | None):
    """True/False for ``value`` against ``"<= x"``, ``">= x"``, ``"< x"``, ``"> x"``; None
    when there is no target or no value."""
    if target is None or value is None or isinstance(value, str):
        return None
    match = re.fullmatch(r"\s*(<=|>=|<|>|≤|≥)\s*([-+0-9.eE]+)\s*", target)
    if not match:
        raise ValueError(f"target {target!r}: expected '<= x', '>= x', '< x' or '> x'")
    op, bound = match.group(1), float(match.group(2))
    return {"<=": value <= bound, "≤": value <= bound, ">=": value >= bound,
            "≥": value >= bound, "<": value < bound, ">": value > bound}[op]


# --- tables ----------------------------------------------------------------------------

#: table name -> rows (label, benchmark, figure key); the command comes from the file
TABLES = {
    "headline": [
        ("max tip error, 1 kHz, minimize_force [mm]", "paper_experiment", "default.minimize_force.max_tip_error_mm"),
        ("max tip error, paper preset (100 Hz, N_c = g), maximize_force [mm]", "paper_experiment", "paper.maximize_force.max_tip_error_mm"),
        ("max ‖ė_N‖ after 2 s, paper preset, maximize_force [rad/s]", "paper_experiment", "paper.maximize_force.max_subtask_error_after_2s"),
        ("uᵀJJᵀu minimise / maximise run at the end", "paper_experiment", "default.end_ratio"),
        ("governed lap past a face, minimize_force vs none [% sooner; < 0: later]", "governor_scenario", "minimize_force.percent_sooner"),
        ("max v_c/v_max past the face, governor off (none)", "governor_scenario", "off_none.max_speed_ratio"),
        ("max v_c/(0.8·v_max) in settled samples, governed (none)", "governor_scenario", "none.bound_max_ratio_settled"),
        ("F_clamp of minimize_force lower than none's, governed, share of the path [%]", "governor_scenario", "clamping.minimize_force_vs_none.fraction_of_time_lower"),
        ("F_clamp of minimize_force against maximize_force, median change [%]", "governor_scenario", "clamping.minimize_force_vs_maximize_force.median_change_percent"),
        ("PostureController.compute per cycle, median [µs]", "bench_core", "cycle_median_us"),
        ("ControlSession.step, 15 body points, median [µs]", "bench_core", "step_15_body_points_median_us"),
        ("ControlSession.step, governor acting, median [µs]", "bench_core", "step_governed_median_us"),
        ("offline experiment speed [× real time]", "bench_core", "offline_real_time_factor"),
        ("ControlSession.step, governor, 15 body points, maximize_pfl_speed, median [µs]", "bench_core", "step_governed_15_points_max_pfl_median_us"),
        ("realtime 1 kHz, whole system: steps answering the state [%]", "bench_system", "on_time_percent"),
        ("the same, nodes as users start them, live view subscribed to every channel [%]", "bench_system_defaults_live_view_subscribe_all", "on_time_percent"),
        ("overruns, the same [%]", "bench_system_defaults_live_view_subscribe_all", "overruns_percent"),
        ("foxglove_server CPU per control cycle, the same [µs]", "bench_system_defaults_live_view_subscribe_all", "run1.cpu_us.foxglove_server"),
        ("the same with the layout's channels [%]", "bench_system_defaults_live_view", "on_time_percent"),
    ],
}

#: table name -> (benchmark, rows (key prefix, label), columns (key suffix, header)): one
#: figure per cell, ``<prefix>.<suffix>``. A column (suffix, header, other) takes the figure
#: ``<suffix>`` of the benchmark ``other`` instead, and a row (prefix, label, {other: file})
#: names the file that row reads for ``other`` (e.g. each arm's bench_core file).
MATRICES = {
    "paper": ("paper_experiment",
              [(f"{preset}.{objective}", f"{objective}, {name}")
               for preset, name in (("default", "1 kHz, N_c = Cq̇ + g"), ("paper", "paper preset: 100 Hz, N_c = g"))
               for objective in ("minimize_force", "maximize_force")],
              [("max_tip_error_mm", "max tip error [mm]"), ("rms_tip_error_mm", "RMS tip error [mm]"),
               ("max_subtask_error_after_2s", "max ‖ė_N‖ after 2 s [rad/s]"),
               ("force_measure_end", "uᵀJJᵀu at the end [m²]"), ("phi_end", "φ at the end [1/m]"),
               ("max_speed_fraction", "max joint speed / limit")]),
    "paper_comparison": ("paper_experiment",
                         [("default", "1 kHz, N_c = Cq̇ + g"), ("paper", "paper preset: 100 Hz, N_c = g")],
                         [("min_ratio_after_5s", "uᵀJJᵀu min/max run, smallest ratio after 5 s"),
                          ("end_ratio", "ratio at the end")]),
    "governor": ("governor_scenario",
                 [("off_none", "none, governor off"), ("none", "none"), ("minimize_force", "minimize_force"),
                  ("minimize_effective_mass", "minimize_effective_mass")],
                 [("lap_time_s", "lap time [s]"), ("percent_sooner", "lap sooner than none [%]"),
                  ("min_speed_scaling", "min σ"), ("max_speed_ratio", "max v_c/v_max"),
                  ("max_predicted_force_N", "max F [N] (F_T 65)"),
                  ("bound_max_ratio_settled", "max v_c/(0.8·v_max), settled")]),
    # what a continuous self-motion can reach of the oracle's gain (benchmarks/posture_reach.py)
    "posture_reach": ("posture_reach",
                      [(name, name) for name in ("face_beside_wide_swing", "handover_head_nearby",
                                                 "heads_over_workbench", "person_walking_through")],
                      [("T_none_s", "Σ(T/K)/σ* on none's postures [s]"),
                       *((f"within_{r}_rad.percent_shorter", f"best within {r} rad [% shorter]")
                         for r in ("0.1", "0.25", "0.5", "1.0")),
                       ("maximize_pfl_speed.percent_shorter", "maximize_pfl_speed's postures [% shorter]")]),
    # one row per arm; the cycle-time columns come from each arm's bench_core file (the row's
    # third element names it in place of the column's benchmark)
    "robots": ("robots",
               [("lwa4d", "lwa4d", {"bench_core": "bench_core"}),
                ("panda", "panda", {"bench_core": "bench_core_panda"}),
                ("ur5", "ur5", {"bench_core": "bench_core_ur5"})],
               [("minimize_force.max_tip_error_after_2s_mm", "max tip error after 2 s, min F [mm]"),
                ("maximize_force.max_tip_error_after_2s_mm", "max F [mm]"),
                ("min_ratio_after_5s", "uᵀJJᵀu min/max after 5 s, smallest"), ("end_ratio", "at the end"),
                ("face", "face at [m]"),
                ("none.lap_time_s", "governed lap, none [s]"), ("minimize_force.lap_time_s", "min F [s]"),
                ("none.max_speed_ratio_near", "max v_c/v_max near, none"),
                ("minimize_force.max_speed_ratio_near", "min F"),
                ("cycle_median_us", "cycle, median [µs]", "bench_core"),
                ("cycle_floor_ratio", "cycle / Pinocchio floor", "bench_core")]),
    "contact_q0": ("contact_q0",
                   [("beyond_tip", "0.3 m beyond the tip along +x"), ("above_tip", "0.3 m above the tip"),
                    ("beside_elbow", "0.3 m beside the elbow (+y)"), ("beside_wrist", "0.3 m beside the wrist (+y)"),
                    ("demo_near_point", "at (0, −0.5, 0.6) m"),
                    ("iso", "ISO simplification (any point)")],
                   [("link", "closest link"), ("distance_m", "d [m]"), ("reflected_mass_kg", "m_R [kg]"), ("v_max_face", "v_max face [m/s]"),
                    ("v_max_chest", "v_max chest [m/s]"), ("v_max_hands_fingers", "v_max hands [m/s]")]),
}


def load(benchmark: str, directory: Path = RESULTS_DIR) -> dict | None:
    path = Path(directory) / f"{benchmark}.json"
    return json.loads(path.read_text()) if path.is_file() else None


def conditions(doc: dict, figures=()) -> str:
    """``deterministic`` (the run, or every one of ``figures``), or the machine's state at the
    start: ``idle`` / ``under load (3.1 on 2 cores)``."""
    if doc.get("deterministic") or (figures and all(f.get("deterministic") for f in figures)):
        return "deterministic"
    cores = doc["machine"]["cores"]
    load = doc["load_average_start"][0]
    return "idle" if doc.get("idle") else f"under load ({load:.1f} on {cores} cores)"


def _row(label: str, doc: dict | None, key: str, benchmark: str) -> str:
    link = f"[{benchmark}](benchmarks/results/{benchmark}.json)"
    if doc is None or key not in doc["figures"]:
        return f"| {label} | not measured yet | | | `python benchmarks/{benchmark}.py` |"
    fig = doc["figures"][key]
    met = target_met(fig["value"], fig["target"])
    target = "" if fig["target"] is None else f"{fig['target']} ({'met' if met else 'not met'})"
    return (f"| {label} | {fig['text']} | {target} | {conditions(doc, [fig])}, {doc['commit']}, {link} "
            f"| `{doc['command']}` |")


def matrix(name: str, directory: Path = RESULTS_DIR) -> str:
    """The matrix table ``name`` of ``MATRICES`` and a line per results file saying where it
    comes from."""
    benchmark, rows, columns = MATRICES[name]
    docs = {benchmark: load(benchmark, directory)}
    lines = ["| | " + " | ".join(column[1] for column in columns) + " |",
             "|---|" + "---|" * len(columns)]
    shown = {benchmark: []}
    for prefix, label, *files in rows:
        cells = []
        for suffix, _, *other in columns:
            source = (files[0] if files else {}).get(other[0], other[0]) if other else benchmark
            if source not in docs:
                docs[source], shown[source] = load(source, directory), []
            doc = docs[source]
            key = suffix if other else f"{prefix}.{suffix}"
            fig = None if doc is None else doc["figures"].get(key)
            cells.append("–" if fig is None else fig["text"])
            shown[source] += [] if fig is None else [fig]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append("")
    for source, doc in docs.items():
        if doc is None:
            lines.append(f"Not measured yet: `python benchmarks/{source}.py`." if source == benchmark
                         else f"Not measured yet: benchmarks/results/{source}.json.")
        else:
            lines.append(f"From [{source}.json](benchmarks/results/{source}.json) "
                         f"({conditions(doc, shown[source])}, commit {doc['commit']}): `{doc['command']}`.")
    return "\n".join(lines)


def table(name: str, directory: Path = RESULTS_DIR) -> str:
    """The markdown table ``name`` (a key of ``TABLES`` or ``MATRICES``, or ``all``) from the
    results files."""
    if name in MATRICES:
        return matrix(name, directory)
    lines = ["| figure | value | target | measured | command |", "|---|---|---|---|---|"]
    if name == "all":
        for path in sorted(Path(directory).glob("*.json")):
            doc = json.loads(path.read_text())
            for key, fig in doc["figures"].items():
                unit = f" [{fig['unit']}]" if fig["unit"] else ""
                lines.append(_row(f"{doc['benchmark']}: {fig['label']}{unit}", doc, key, doc["benchmark"]))
        return "\n".join(lines)
    if name not in TABLES:
        raise KeyError(f"unknown results table {name!r}; known: all, {', '.join([*TABLES, *MATRICES])}")
    cache = {}
    for label, benchmark, key in TABLES[name]:
        if benchmark not in cache:
            cache[benchmark] = load(benchmark, directory)
        lines.append(_row(label, cache[benchmark], key, benchmark))
    return "\n".join(lines)


BLOCK = re.compile(r"(<!-- BEGIN GENERATED: results:(?P<name>[\w-]+) -->\n)(?P<body>.*?)"
                   r"(<!-- END GENERATED: results:(?P=name) -->)", re.S)


def filled(text: str, directory: Path = RESULTS_DIR, link_prefix: str = "") -> str:
    """``text`` with every results block rebuilt; ``link_prefix`` makes the results links
    relative to the document (``../`` for docs/)."""
    def rebuild(match):
        body = table(match.group("name"), directory)
        if link_prefix:
            body = body.replace("](benchmarks/results/", f"]({link_prefix}benchmarks/results/")
        return match.group(1) + body + "\n" + match.group(4)
    return BLOCK.sub(rebuild, text)


def _link_prefix(path: Path) -> str:
    relative = os.path.relpath(ROOT, Path(path).resolve().parent)
    return "" if relative == "." else relative + "/"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="fill or check the results tables of documents")
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--fill", nargs="+", type=Path, metavar="FILE")
    mode.add_argument("--check", nargs="+", type=Path, metavar="FILE")
    parser.add_argument("--results", type=Path, default=RESULTS_DIR, help="results directory")
    args = parser.parse_args(argv)
    stale = []
    for path in args.fill or args.check:
        if not path.is_file():
            print(f"results.py: error: {path}: no such file", file=sys.stderr)
            return 2
        text = path.read_text()
        try:
            new = filled(text, args.results, _link_prefix(path))
        except KeyError as exc:
            print(f"results.py: error: {path}: {exc.args[0]}", file=sys.stderr)
            return 2
        if new != text:
            if args.fill:
                path.write_text(new)
                print(f"filled {path}")
            else:
                stale.append(str(path))
    if stale:
        print("stale results tables in " + ", ".join(stale) + "; run: python benchmarks/results.py "
              "--fill " + " ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
