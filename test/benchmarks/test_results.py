"""benchmarks/results.py: the results files the benchmarks write, and the documentation tables
filled from them (the committed docs must equal a fill from the committed results files)."""

import datetime
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import results  # noqa: E402

DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "benchmarks" / "README.md"]
SCRIPTS = [*sorted((ROOT / "benchmarks").glob("*.py")), ROOT / "benchmarks" / "soak"]


def _git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                          timeout=30, check=True).stdout.strip()


def test_a_results_file_records_the_figures_and_where_they_were_measured(tmp_path):
    run = results.Results("unit_bench", argv=[str(ROOT / "benchmarks" / "unit_bench.py"), "--cycles", "5"])
    run.add("cycle_median_us", 18.64, "µs", label="cycle, median", target="<= 100")
    run.add("ratio", 1.0046, digits=4)
    path = run.write(tmp_path)
    assert path == tmp_path / "unit_bench.json"
    doc = json.loads(path.read_text())
    assert doc["benchmark"] == "unit_bench"
    assert doc["command"] == "python benchmarks/unit_bench.py --cycles 5"
    head = _git("rev-parse", "--short=12", "HEAD")
    assert doc["commit"] in (head, head + "+dirty")
    assert doc["commit"].endswith("+dirty") == bool(_git(*results.DIRTY_CHECK))
    date = datetime.datetime.fromisoformat(doc["date"])
    assert abs((datetime.datetime.now(datetime.timezone.utc) - date).total_seconds()) < 600
    assert doc["machine"]["cores"] == len(os.sched_getaffinity(0))
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file() and "model name" in cpuinfo.read_text():
        assert doc["machine"]["cpu_model"] in cpuinfo.read_text()
    assert len(doc["load_average_start"]) == 3 and len(doc["load_average_end"]) == 3
    assert doc["idle"] == (doc["load_average_start"][0] < results.IDLE_LOAD_PER_CORE * doc["machine"]["cores"])
    assert doc["deterministic"] is False
    assert doc["figures"]["cycle_median_us"] == {"value": 18.64, "unit": "µs", "label": "cycle, median",
                                                 "target": "<= 100", "text": "18.6",
                                                 "deterministic": False}
    assert doc["figures"]["ratio"]["text"] == "1.005"
    assert not list(tmp_path.glob("*.tmp"))


def test_bad_names_and_repeated_figures_are_refused():
    with pytest.raises(ValueError, match="benchmark name"):
        results.Results("../escape")
    run = results.Results("x")
    run.add("a", 1.0)
    with pytest.raises(ValueError, match="added twice"):
        run.add("a", 2.0)
    nan = results.Results("x")
    nan.add("missing", float("nan"))
    assert nan.figures["missing"]["value"] is None and nan.figures["missing"]["text"] == "n/a"
    nan.add("link", "arm_4_link", deterministic=True)
    assert nan.figures["link"]["text"] == "arm_4_link" and nan.figures["link"]["deterministic"]
    assert results.target_met("arm_4_link", "<= 1") is None


@pytest.mark.parametrize("value, target, met", [(99.5, ">= 99", True), (98.9, ">= 99", False),
                                                (100.0, "<= 100", True), (100.1, "≤ 100", False),
                                                (1.0, "> 1", False), (1.0, "< 1.01", True),
                                                (None, ">= 1", None), (3.0, None, None)])
def test_targets(value, target, met):
    assert results.target_met(value, target) is met


def test_a_malformed_target_is_refused():
    with pytest.raises(ValueError, match="target"):
        results.target_met(1.0, "about 3")


@pytest.mark.parametrize("value, digits, text", [(18.64, 3, "18.6"), (0.0015, 3, "0.0015"),
                                                 (6493.2, 3, "6493"), (10.236, 4, "10.24"),
                                                 (float("inf"), 3, "n/a")])
def test_format(value, digits, text):
    assert results.format_value(value, digits) == text


def _document(tmp_path, benchmark="unit_bench", deterministic=False):
    run = results.Results(benchmark, argv=["benchmarks/unit_bench.py"], deterministic=deterministic)
    run.add("default.minimize_force.max_tip_error_mm", 0.0015, "mm", target="<= 0.01")
    run.write(tmp_path)
    return json.loads((tmp_path / f"{benchmark}.json").read_text())


def test_fill_rebuilds_only_the_blocks_and_is_idempotent(tmp_path, monkeypatch):
    _document(tmp_path, "paper_experiment", deterministic=True)
    text = ("# Title\nbefore\n<!-- BEGIN GENERATED: results:headline -->\nstale\n"
            "<!-- END GENERATED: results:headline -->\nafter\n")
    once = results.filled(text, tmp_path)
    assert once.startswith("# Title\nbefore\n<!-- BEGIN GENERATED: results:headline -->\n| figure |")
    assert once.endswith("<!-- END GENERATED: results:headline -->\nafter\n") and "stale" not in once
    row = next(line for line in once.splitlines() if line.startswith("| max tip error, 1 kHz"))
    assert "| 0.0015 | <= 0.01 (met) | deterministic," in row
    assert "](benchmarks/results/paper_experiment.json)" in row
    assert "| not measured yet |" in once          # rows of benchmarks without a file
    assert results.filled(once, tmp_path) == once
    relative = results.filled(text, tmp_path, "../")
    assert "](../benchmarks/results/paper_experiment.json)" in relative


def test_the_command_line_fills_checks_and_refuses_an_unknown_table(tmp_path, capsys):
    _document(tmp_path)
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- BEGIN GENERATED: results:all -->\n<!-- END GENERATED: results:all -->\n")
    assert results.main(["--check", str(doc), "--results", str(tmp_path)]) == 1
    assert "stale results tables in" in capsys.readouterr().err
    assert results.main(["--fill", str(doc), "--results", str(tmp_path)]) == 0
    assert "unit_bench: default.minimize_force.max_tip_error_mm [mm] | 0.0015 |" in doc.read_text()
    assert results.main(["--check", str(doc), "--results", str(tmp_path)]) == 0
    doc.write_text("<!-- BEGIN GENERATED: results:nonsense -->\n<!-- END GENERATED: results:nonsense -->\n")
    assert results.main(["--check", str(doc), "--results", str(tmp_path)]) == 2
    assert "unknown results table 'nonsense'" in capsys.readouterr().err


def test_the_committed_docs_equal_a_fill_from_the_committed_results():
    stale = [str(path.relative_to(ROOT)) for path in DOCUMENTS
             if results.filled(path.read_text(), results.RESULTS_DIR, results._link_prefix(path)) != path.read_text()]
    assert not stale, ("tables not filled from benchmarks/results: run python benchmarks/results.py --fill "
                       + " ".join(stale))


def test_every_table_row_names_a_figure_its_results_file_has():
    for name, rows in results.TABLES.items():
        for label, benchmark, key in rows:
            doc = results.load(benchmark)
            if doc is not None:
                assert key in doc["figures"], f"table {name}: {label}: {benchmark}.json has no {key}"


def test_every_committed_results_file_is_complete():
    for path in sorted(results.RESULTS_DIR.glob("*.json")):
        doc = json.loads(path.read_text())
        assert doc["benchmark"] == path.stem
        for field in ("command", "commit", "date", "machine", "load_average_start", "figures"):
            assert doc[field], f"{path.name}: {field}"
        assert doc["machine"]["cores"] >= 1 and doc["machine"]["cpu_model"]


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_benchmark_script_writes_its_results(script):
    if script.name == "results.py":
        pytest.skip("the writer itself")
    source = script.read_text()
    assert "Results(" in source and ".write(" in source, f"{script.name} does not write a results file"


def test_a_matrix_takes_a_columns_figures_from_each_rows_own_file(tmp_path, monkeypatch):
    monkeypatch.setitem(results.MATRICES, "unit_arms", (
        "unit_arms", [("a", "arm a", {"unit_core": "unit_core"}), ("b", "arm b", {"unit_core": "unit_core_b"})],
        [("lap_s", "lap [s]"), ("cycle_us", "cycle [µs]", "unit_core")]))
    arms = results.Results("unit_arms", argv=["benchmarks/unit_arms.py"], deterministic=True)
    arms.add("a.lap_s", 10.24, "s")
    arms.add("b.lap_s", 10.41, "s")
    arms.write(tmp_path)
    for name, cycle in (("unit_core", 40.0), ("unit_core_b", 36.8)):
        core = results.Results(name, argv=["benchmarks/unit_core.py"])
        core.add("cycle_us", cycle, "µs")
        core.write(tmp_path)
    lines = results.table("unit_arms", tmp_path).splitlines()
    assert lines[2] == "| arm a | 10.2 | 40 |" and lines[3] == "| arm b | 10.4 | 36.8 |"
    sources = [line for line in lines if line.startswith("From [")]
    assert [s.split("]")[0] for s in sources] == ["From [unit_arms.json", "From [unit_core.json",
                                                   "From [unit_core_b.json"]
    assert "(deterministic," in sources[0]
    (tmp_path / "unit_core_b.json").unlink()
    text = results.table("unit_arms", tmp_path)
    assert "| arm b | 10.4 | – |" in text and "Not measured yet: benchmarks/results/unit_core_b.json." in text
