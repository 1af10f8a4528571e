"""Bad input across the commands: one line on stderr naming the flag, exit code 2, no traceback."""

import warnings

import pytest

import eadrc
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


def test_codegen_config_accepts_design_and_codegen_tables(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[design]\nobserver = "gpio"\nwc = 10.0\nwo = 80.0\n[codegen]\numax = 2.0\nname = "g"\n')
    assert main(["codegen", "--config", str(cfg), "--out", str(tmp_path)]) == 0
    header = (tmp_path / "g.h").read_text()
    assert "#define G_WO 80.0" in header and "#define G_U_MAX ((g_real)2.0)" in header
    cfg.write_text('[design]\nts = 1e-3\n')  # ts is not a design key
    assert main(["codegen", "--config", str(cfg)]) == 2
    assert "design.'ts'" in capsys.readouterr().err


def test_codegen_negative_umax_alone_is_named():
    from eadrc.design import Design

    with pytest.raises(ValueError, match="u_max must be > 0 when u_min is not given"):
        Design().discretize(1e-3, u_max=-1.0)


def test_simulate_slow_sampling_reports_undefined_noise_metric(capsys):
    # Ts = 10 ms: the 50 Hz noise corner is the Nyquist frequency, so control noise is undefined (null, "-")
    import json

    assert main(["simulate", "--experiment", "exp1", "--ts", "0.01", "--duration", "1", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["runs"][0]
    assert row["metrics"]["control_noise_rms"] is None and row["metrics"]["rms_error"] > 0
    assert main(["simulate", "--experiment", "exp1", "--ts", "0.01", "--duration", "1"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("-")


def test_an_output_directory_is_created_but_not_its_missing_parents(tmp_path, monkeypatch):
    from eadrc.cli import CliError, Outputs

    assert Outputs.directory("--out", str(tmp_path / "new")) == tmp_path / "new"  # created when written
    with pytest.raises(CliError, match="--out: cannot create .*: its parent directory .* does not exist"):
        Outputs.directory("--out", str(tmp_path / "a" / "b"))
    assert Outputs.directory("--out", str(tmp_path / "a" / "b"), parents=True) == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()  # checked only: nothing is created before the command writes
    # the demo's own default (build/demo) may create build/; a directory the user names may not
    import eadrc.commands.demo as demo

    seen = []

    def directory(flag, path, names=(), *, parents=False):
        seen.append((path, parents))
        raise CliError("stop")

    monkeypatch.setattr(demo.Outputs, "directory", staticmethod(directory))
    assert main(["demo"]) == 2 and main(["demo", "--out", str(tmp_path / "d")]) == 2
    assert seen == [("build/demo", True), (str(tmp_path / "d"), False)]


def test_a_nan_in_another_run_of_the_csv_does_not_stop_the_run_chosen(tmp_path, capsys):
    import numpy as np

    f = tmp_path / "m.csv"
    f.write_text("run,t,a\n" + "".join(f"{r},{k / 1000},{'nan' if (r, k) == ('B', 5) else np.sin(0.3 * k)}\n"
                                       for r in "AB" for k in range(64)))
    assert main(["identify", str(f), "--column", "a", "--run", "A"]) == 0
    capsys.readouterr()
    assert main(["identify", str(f), "--column", "a", "--run", "B"]) == 2
    assert capsys.readouterr().err == f"eadrc: error: {f} line 71: column 'a' holds 'nan', not a finite number\n"


def _command_raising(monkeypatch, exc):
    import eadrc.commands.margins as margins_cmd

    def broken(args):
        raise exc

    monkeypatch.setattr(margins_cmd, "run", broken)


@pytest.mark.parametrize("exc, rc, start", [
    (eadrc.InfeasibleSpec("min_pm_deg", 60.0, 41.0, "min_pm_deg = 60 is not reachable (best 41)"), 2,
     "eadrc: error: min_pm_deg = 60"),
    (eadrc.CliError("--wo must be > 0"), 2, "eadrc: error: --wo"),
    (eadrc.VerificationError("constraint pm fails verification"), 1, "eadrc: internal error: VerificationError"),
    (eadrc.ToolUnavailable("PIL needs qemu-system-arm"), 1, "eadrc: internal error: ToolUnavailable"),
])
def test_the_exit_code_follows_the_class(monkeypatch, capsys, exc, rc, start):
    """An infeasible spec exits like bad input (it is no InputError); the other errors of the toolkit exit 1."""
    _command_raising(monkeypatch, exc)
    assert main(["margins"]) == rc
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(start), err


def test_a_warning_of_the_toolkit_is_one_line_and_third_party_warnings_are_hidden(monkeypatch, capsys):
    import eadrc.commands.margins as margins_cmd

    def warns(args):
        for _ in range(3):  # one line for the same warning from the same place
            warnings.warn("the fallback path was taken\nsecond line", eadrc.EadrcWarning, stacklevel=1)
        warnings.warn("overflow in exp", RuntimeWarning, stacklevel=1)
        return 0

    monkeypatch.setattr(margins_cmd, "run", warns)
    assert main(["margins"]) == 0
    assert capsys.readouterr().err == "eadrc: warning: the fallback path was taken\n"
    with pytest.warns(RuntimeWarning, match="overflow"):  # --debug: shown the usual way (here: to pytest)
        assert main(["--debug", "margins"]) == 0
    assert capsys.readouterr().err == "eadrc: warning: the fallback path was taken\n"
