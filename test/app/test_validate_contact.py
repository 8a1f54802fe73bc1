"""``lwa4 validate-contact``: bad input is one error line and exit code 2 (the run itself is
tested in test/validation/)."""

from lwa4_posture_control.app.cli import main


def test_bad_sample_count_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["validate-contact", "--out", str(tmp_path), "--samples", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["lwa4 validate-contact: error: --samples must be >= 1, got 0"]


def test_help_names_the_outputs(capsys):
    try:
        main(["validate-contact", "--help"])
    except SystemExit as exc:
        assert exc.code == 0
    assert "--controller" in capsys.readouterr().out
