"""Bad input across the commands: one line on stderr naming the flag, exit code 2, no traceback."""

import pytest

from eadrc.cli import main


@pytest.mark.parametrize(
    "argv, word",
    [
        (["simulate", "--experiment", "exp1", "--wc", "8,9"], "--wc"),
        (["simulate", "--experiment", "exp1", "--seed", "-3"], "--seed"),
        (["simulate", "--experiment", "exp1", "--duration", "1e9"], "--duration"),
        (["simulate", "--experiment", "exp9"], "--experiment"),
        (["margins", "--ts", "1e-3,2e-3"], "--ts"),
        (["margins", "--wo", "-1"], "--wo"),
        (["margins", "--wc", "nan"], "--wc"),
        (["codegen", "--out", "/proc/eadrc-nowhere/x", "--umax", "2"], "/proc/eadrc-nowhere"),
        (["derive", "--harmonics", "x"], "--harmonics"),
    ],
)
def test_one_line_exit_2(capsys, argv, word):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("eadrc: error:") and word in err and "Traceback" not in err
