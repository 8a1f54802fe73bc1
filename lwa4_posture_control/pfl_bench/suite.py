"""The suite on Dask (``sweep/engine.py``'s cluster) and its table. Not a certified safety
function: estimates in simulation.

Tasks (pure functions of their arguments, so a task lost with its worker is re-run elsewhere
with the same result): per scenario one ungoverned run of ``none`` (the ISO-binds criterion),
one governed run per objective, and the oracle in chunks of path times. The table, per
scenario: the share of the ungoverned lap where ISO binds (σ* < 1), T_none, T per objective,
T_best (the oracle), each objective's change against none and its captured share of the
oracle's gain (T_none − T_obj)/(T_none − T_best), the largest governed tip error after 2 s and
whether the bound held in every governed run (``run.py``); below it, per scenario, the body
regions whose pairs limit σ* in the ungoverned lap.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
from distributed import as_completed

from .oracle import Oracle, lap_time, path_times
from .run import run_scenario
from .scenario import BenchScenario

OBJECTIVES = ("none", "minimize_force", "minimize_effective_mass", "maximize_pfl_speed")
CRITERION = 0.30       # ISO binds for at least this share of the ungoverned lap (objective none)
ORACLE_CHUNK = 25      # path times per oracle task
RESULTS_JSON, RESULTS_TABLE = "results.json", "results.md"


def bench_task(kind: str, scenario: dict, objective: str = "none", governed: bool = True,
               taus=(), samples: int = 0, seed: int = 0) -> dict:
    """What a worker runs: ``run`` (``run_scenario``) or ``oracle`` (``Oracle.best`` at
    ``taus``); ``scenario`` is ``BenchScenario.as_dict()``."""
    bench = BenchScenario.from_dict(scenario)
    if kind == "run":
        return run_scenario(bench, objective, governed)
    return Oracle(bench).best(np.asarray(taus, dtype=float), samples, seed)


def suite_tasks(scenarios, objectives=OBJECTIVES, path_samples: int = 100, posture_samples: int = 200):
    """(key, kwargs of ``bench_task``) of every task of the suite."""
    tasks = []
    for index, scenario in enumerate(scenarios):
        data = scenario.as_dict()
        tasks.append(((scenario.name, "ungoverned"), dict(kind="run", scenario=data, governed=False)))
        for objective in objectives:
            tasks.append(((scenario.name, objective), dict(kind="run", scenario=data, objective=objective)))
        lap = Oracle(scenario).lap
        taus = path_times(lap, path_samples)
        for start in range(0, taus.size, ORACLE_CHUNK):
            tasks.append(((scenario.name, "oracle", start),
                          dict(kind="oracle", scenario=data, taus=taus[start:start + ORACLE_CHUNK].tolist(),
                               samples=posture_samples, seed=1000 * index + start)))
    return tasks


def execute(tasks, client=None, progress=None) -> dict:
    """{key: result} of ``tasks``, on ``client`` (Dask) or in this process when it is None."""
    results = {}
    if client is None:
        for key, kwargs in tasks:
            results[key] = bench_task(**kwargs)
            if progress:
                progress(len(results), len(tasks))
        return results
    futures = {client.submit(bench_task, **kwargs, pure=False): key for key, kwargs in tasks}
    for future in as_completed(futures):
        results[futures[future]] = future.result()
        future.release()
        if progress:
            progress(len(results), len(tasks))
    return results


def _share(t_none: float, t_obj: float, t_best: float) -> float:
    gain = t_none - t_best
    return (t_none - t_obj) / gain if gain > 1e-9 else math.nan


def summarise(scenarios, results: dict, objectives=OBJECTIVES) -> dict:
    """Per-scenario rows and the suite's medians from the tasks' results."""
    rows = []
    for scenario in scenarios:
        name = scenario.name
        reference = results[(name, "ungoverned")]
        chunks = sorted((key[2], value) for key, value in results.items()
                        if key[0] == name and key[1] == "oracle")
        sigma_best = [s for _, chunk in chunks for s in chunk["sigma_best"]]
        lap = reference["lap_s"]
        runs = {objective: results[(name, objective)] for objective in objectives}
        t_none = runs["none"]["lap_time_s"] if "none" in runs else math.nan
        t_best = lap_time(sigma_best, lap)
        row = {"scenario": name, "lap_s": lap, "duration_s": scenario.duration,
               "binding_share": reference["binding_share"],
               "criterion_met": bool(reference["binding_share"] >= CRITERION
                                     and reference["task_over_speed_limit_samples"] == 0),
               "ungoverned_max_speed_fraction": reference["max_speed_fraction"],
               "binding_share_by_region": reference.get("binding_share_by_region", {}),
               "robot": scenario.robot,
               "static_lap_time_none_s": reference["static_lap_time_s"],
               "T_none_s": t_none, "T_best_s": t_best,
               "oracle_gain_percent": 100.0 * (t_none - t_best) / t_none,
               "oracle_postures_min": int(min(c for _, chunk in chunks for c in chunk["postures"])),
               "objectives": {}}
        for objective, run in runs.items():
            # a lap not completed within the run: T > the run's duration, the gain at most that
            completed = math.isfinite(run["lap_time_s"])
            t = run["lap_time_s"] if completed else scenario.duration
            row["objectives"][objective] = {
                **run, "completed": completed, "T_s": t,
                "percent_shorter": 100.0 * (t_none - t) / t_none,
                "captured_share": _share(t_none, t, t_best)}
        row["max_tip_error_after_2s_m"] = max(r["max_tip_error_after_2s_m"] for r in runs.values())
        row["bound_held"] = all(r["bound_held"] for r in runs.values())
        rows.append(row)
    return {"rows": rows, "summary": suite_summary(rows, objectives)}


def suite_summary(rows, objectives=OBJECTIVES) -> dict:
    """The suite's medians over the scenario ``rows`` of ``summarise``; an objective's figures
    are bounds (``bounded``) when one of its laps was not completed."""
    summary = {"scenarios": len(rows), "criterion_met": sum(r["criterion_met"] for r in rows)}
    for objective in objectives:
        entries = [r["objectives"][objective] for r in rows]
        shorter = [e["percent_shorter"] for e in entries]
        captured = np.array([e["captured_share"] for e in entries], dtype=float)
        summary[objective] = {"median_percent_shorter": float(np.median(shorter)),
                              "worst_percent_shorter": float(np.min(shorter)),
                              "median_captured_share": float(np.nanmedian(captured))
                              if np.isfinite(captured).any() else math.nan,
                              "bounded": not all(e["completed"] for e in entries)}
    summary["median_oracle_gain_percent"] = float(np.median([r["oracle_gain_percent"] for r in rows]))
    return summary


def _label(objective: str) -> str:
    return {"none": "none", "minimize_force": "min F", "minimize_effective_mass": "min m_u",
            "maximize_pfl_speed": "max PFL"}.get(objective, objective)


def table(report: dict, objectives=OBJECTIVES) -> str:
    """The Markdown table of ``summarise``'s report."""
    others = [o for o in objectives if o != "none"]
    head = (["scenario", "ISO binds (none, ungoverned)", "lap [s]", "T_none [s]"]
            + [f"T {_label(o)} [s]" for o in others] + ["T_best [s]", "oracle gain"]
            + [f"{_label(o)} vs none / captured" for o in others]
            + ["tip error [mm]", "bound held"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in report["rows"]:
        cells = [r["scenario"], f"{100 * r['binding_share']:.0f} %" + ("" if r["criterion_met"] else " (below 30 %)"),
                 f"{r['lap_s']:.2f}", f"{r['T_none_s']:.3f}"]
        cells += [f"{r['objectives'][o]['T_s']:.3f}" if r["objectives"][o]["completed"]
                  else f"> {r['objectives'][o]['T_s']:.1f}" for o in others]
        cells += [f"{r['T_best_s']:.3f}", f"{r['oracle_gain_percent']:.1f} %"]
        for o in others:
            entry = r["objectives"][o]
            share = entry["captured_share"]
            bound = "" if entry["completed"] else "≤ "     # T only bounded: the gain at most this
            cells.append(f"{bound}{entry['percent_shorter']:+.1f} % / "
                         + (f"{bound}{100 * share:.0f} %" if math.isfinite(share) else "n/a"))
        cells += [f"{1e3 * r['max_tip_error_after_2s_m']:.4f}", "yes" if r["bound_held"] else "NO"]
        lines.append("| " + " | ".join(cells) + " |")
    s = report["summary"]
    lines.append("")
    lines.append(f"Median over the suite: oracle gain {s['median_oracle_gain_percent']:.1f} % of T_none; "
                 + "; ".join(f"{_label(o)} {'at most ' if s[o]['bounded'] else ''}"
                             f"{s[o]['median_percent_shorter']:+.1f} % shorter "
                             f"(worst {s[o]['worst_percent_shorter']:+.1f} %, median captured "
                             f"{100 * s[o]['median_captured_share']:.0f} %)" for o in others) + ".")
    if any(s[o]["bounded"] for o in others):
        lines.append("> T: the lap was not completed within the run; the figures beside it are bounds.")
    lines.extend(_region_lines(report["rows"]))
    lines.append(f"ISO binds for >= 30 % of the ungoverned lap within the joint speed limits in "
                 f"{s['criterion_met']} of {s['scenarios']} scenarios.")
    lines.append("Estimates in simulation; not a certified safety function.")
    return "\n".join(lines) + "\n"


def _region_lines(rows) -> list[str]:
    """Which body regions make ISO bind (the limiting pair's region, share of the ungoverned
    lap of none), one line per scenario, after the robot the suite ran on."""
    robots = sorted({r.get("robot", "lwa4d") for r in rows})
    lines = [f"Robot: {', '.join(robots)}. ISO binds by region (the limiting pair's, share of the "
             "ungoverned lap of none):"]
    for r in rows:
        shares = r.get("binding_share_by_region") or {}
        text = ", ".join(f"{region} {100 * share:.0f} %" for region, share in
                         sorted(shares.items(), key=lambda item: -item[1])) or "none recorded"
        lines.append(f"- {r['scenario']}: {text}")
    return lines


def provenance(workers: str = "") -> dict:
    """Commit, CPU, cores and the command, for the results files."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).parent, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"commit": commit or "unknown", "cpu": cpu or platform.processor(), "cores": os.cpu_count(),
            "workers": workers, "command": " ".join(["lwa4", *sys.argv[1:]]) if sys.argv else "lwa4 pfl-bench"}


def rerender(out: Path) -> str:
    """Rewrite DIR/results.md from DIR/results.json (its rows, objectives and provenance)."""
    stored = json.loads((out / RESULTS_JSON).read_text())
    rows = stored["rows"]
    objectives = list(rows[0]["objectives"]) if rows else list(OBJECTIVES)
    for row in rows:
        for entry in row["objectives"].values():
            entry["completed"] = math.isfinite(entry["lap_time_s"])
            entry["T_s"] = entry["lap_time_s"] if entry["completed"] else row["duration_s"]
            entry["percent_shorter"] = 100.0 * (row["T_none_s"] - entry["T_s"]) / row["T_none_s"]
            entry["captured_share"] = _share(row["T_none_s"], entry["T_s"], row["T_best_s"])
    report = {"rows": rows, "summary": suite_summary(rows, objectives)}
    text = table(report, objectives)
    (out / RESULTS_TABLE).write_text(_header(stored["meta"]) + text)
    stored["summary"] = report["summary"]
    (out / RESULTS_JSON).write_text(json.dumps(stored, indent=1, default=float) + "\n")
    return text


def _header(meta: dict) -> str:
    return (f"<!-- generated by `{meta['command']}`: commit {meta['commit']}, {meta['cpu']}, "
            f"{meta['cores']} cores, workers {meta['workers']} -->\n")


def write_results(out: Path, report: dict, results: dict, meta: dict, objectives=OBJECTIVES) -> str:
    """DIR/results.json (report, the oracle's σ per path time, provenance) and DIR/results.md."""
    oracle = {}
    for key, value in results.items():
        if key[1] == "oracle":
            entry = oracle.setdefault(key[0], {"tau": [], "sigma_best": [], "sigma_reference": [],
                                               "postures": []})
            for name in entry:
                entry[name].extend(value[name])
    for entry in oracle.values():
        order = np.argsort(entry["tau"])
        for name in entry:
            entry[name] = [entry[name][i] for i in order]
    text = table(report, objectives)
    (out / RESULTS_TABLE).write_text(_header(meta) + text)
    (out / RESULTS_JSON).write_text(json.dumps({"meta": meta, **report, "oracle": oracle}, indent=1,
                                               default=float) + "\n")
    return text
