"""One rule for output paths (lwa4_posture_control.output_paths) and every command that writes:
a path that is a file, lies under a file, or is not writable gives one line and exit code 2
before any work starts (no traceback, nothing written).

"Not writable" is tested with /proc, a virtual file system where nobody, root included, can
create a directory or file: the tests may run as root, which ignores mode bits, so a chmod'ed
directory would not prove anything there."""

import subprocess
import sys
from pathlib import Path

import pytest

from lwa4_posture_control.app.cli import main
from lwa4_posture_control.errors import Lwa4Error, OutputPathError
from lwa4_posture_control.output_paths import prepare_new_output, prepare_output_dir

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ros_helpers import domain_id, start_node  # noqa: E402

UNWRITABLE = Path("/proc/lwa4-not-writable")


def _bad_paths(tmp_path):
    """(path, words the message must contain) for a file, a path under a file, /proc."""
    a_file = tmp_path / "a_file"
    a_file.write_text("not a directory\n")
    return [(a_file, "is an existing file"),
            (a_file / "below" / "it", f"{a_file} is a file"),
            (UNWRITABLE, "cannot create directory")]


def test_prepare_output_dir_creates_nested_directories_and_leaves_no_probe(tmp_path):
    target = tmp_path / "a" / "b"
    assert prepare_output_dir(target) == target and target.is_dir()
    assert prepare_output_dir(target) == target          # an existing directory is fine
    assert list(target.iterdir()) == []


def test_prepare_output_dir_refuses_each_bad_path_in_one_line(tmp_path):
    assert issubclass(OutputPathError, Lwa4Error)
    for path, words in _bad_paths(tmp_path):
        with pytest.raises(OutputPathError) as info:
            prepare_output_dir(path, "--out")
        message = str(info.value)
        assert message.startswith(f"--out {path}: ") and words in message, message
        assert "\n" not in message
    with pytest.raises(OutputPathError, match="cannot write a file in /proc/self"):
        prepare_output_dir("/proc/self")                 # exists as a directory, not writable


def test_prepare_new_output_refuses_an_existing_path_and_prepares_the_parent(tmp_path):
    existing = tmp_path / "bag"
    existing.mkdir()
    with pytest.raises(OutputPathError, match="exists already"):
        prepare_new_output(existing, "output")
    fresh = tmp_path / "new" / "bag"
    assert prepare_new_output(fresh, "output") == fresh
    assert fresh.parent.is_dir() and not fresh.exists()
    for path, _ in _bad_paths(tmp_path)[1:]:
        with pytest.raises(OutputPathError):
            prepare_new_output(path / "bag", "output")


@pytest.mark.parametrize("command", [
    ["experiment", "--duration", "0.01", "--objective", "none"],
    ["analyze", "{bag}"],
    ["demo", "--duration", "0.1", "--no-analysis"],
])
def test_every_command_gives_one_line_and_exit_2_for_a_bad_out(command, tmp_path, capsys):
    bag = tmp_path / "no_bag_needed"   # the path is checked before any bag is read
    for path, words in _bad_paths(tmp_path):
        argv = [arg.replace("{bag}", str(bag)) for arg in command] + ["--out", str(path)]
        assert main(argv) == 2, argv
        captured = capsys.readouterr()
        err = captured.err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"lwa4 {command[0]}: error: --out {path}: "), \
            captured.err
        assert words in err[0], err[0]
        assert "Traceback" not in captured.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]   # nothing written


def test_cli_process_exit_code_2_without_traceback(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    proc = subprocess.run([sys.executable, "-m", "lwa4_posture_control.app.cli", "experiment",
                           "--out", str(a_file)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"lwa4 experiment: error: --out {a_file}: is an existing file; give a directory"]


def test_recorder_output_under_a_file_is_a_startup_error(tmp_path):
    pytest.importorskip("rclpy")
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    for output, words in ((a_file / "bag", f"{a_file} is a file"),
                          (UNWRITABLE / "bag", "cannot create directory")):
        rec = start_node("recorder", {"output": str(output)}, domain=domain_id(),
                         log_dir=tmp_path / "logs")
        assert rec.wait(60.0) == 2, rec.output()
        lines = rec.stderr.strip().splitlines()
        assert lines and lines[-1].startswith(f"recorder: error: parameter output: {output}: "), \
            rec.output()
        assert words in lines[-1] and "Traceback" not in rec.stderr, rec.output()
