"""What a first hour with eadrc runs into, each kept fixed: the plant file in the regenerate command, the
Exp1 amplitude of ``tune``, Exp3's words on a tf plant, observer labels with their state count, the measured
time jitter of ``identify``, one b0 unit, the delay margin in ms, the set-up (``make deps``, ``make lab`` as
root, the skip line of ``make test``) and a README whose examples write into ``build/``."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
from pathlib import Path

import numpy as np
import pytest

from eadrc.cli import main

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
DEBIAN = ("gcc", "valgrind", "gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm", "cppcheck")
# a two-disc chain that is no built-in plant (so only its file can name it)
PLANT = ('[plant]\nkind = "chain"\ninertias = [0.006, 0.004]\nstiffness = [700.0]\ncoupling_damping = [0.01]\n'
         "input_limit = 14.0\n")


def _files(d: Path) -> dict[str, str]:
    return {p.name: p.read_text() for p in sorted(d.iterdir())}


def _regenerate(header: str) -> str:
    return re.search(r"regenerate:\s+(eadrc codegen .*)", header).group(1)


def test_codegen_regenerate_command_names_the_plant_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("my plant.toml").write_text(PLANT)
    Path("c").mkdir()
    assert main(["codegen", "--plant", "my plant.toml", "--wc", "2", "--wo", "40", "--wr", "15", "--out", "c"]) == 0
    capsys.readouterr()
    first = _files(Path("c"))
    cmd = _regenerate(first["eadrc_ctrl.h"])
    assert "--plant 'my plant.toml' " in cmd  # quoted for the shell
    for p in Path("c").iterdir():
        p.unlink()
    assert main(shlex.split(cmd)[1:]) == 0  # the header's own command writes the same files
    assert _files(Path("c")) == first


def test_codegen_regenerate_command_of_a_config_names_the_plant_file_from_here(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "p.toml").write_text(PLANT)
    (tmp_path / "cfg" / "ctl.toml").write_text('[design]\nplant = "p.toml"\nwc = 2.0\nwo = 40.0\nwr = 15.0\n'
                                               '[codegen]\nout = "."\n')
    assert main(["codegen", "--config", "cfg/ctl.toml"]) == 0
    capsys.readouterr()
    cmd = _regenerate((tmp_path / "eadrc_ctrl.h").read_text())
    assert "--plant cfg/p.toml " in cmd  # relative to the config file, named from the working directory


@pytest.mark.slow
def test_tune_emit_c_names_the_plant_file_and_takes_the_exp1_amplitude(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("p.toml").write_text(PLANT)
    Path("c").mkdir()
    argv = ["tune", "--plant", "p.toml", "--wc", "2", "--wo", "40", "--wr", "15", "--min-disk-margin", "0.35",
            "--starts", "1", "--ts", "0.001", "--amplitude", "0.1", "--emit-c", "c", "--json"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert "Exp1" not in cap.err and "warning" not in cap.err
    cmd = doc["emit_command"]
    assert cmd.startswith("eadrc codegen --plant p.toml ")
    header = (Path("c") / "eadrc_tuned.h").read_text()
    assert f"regenerate:    {cmd}" in header
    # the comparison ran at 0.1 rad: the simulate command on the tuned design at that amplitude agrees
    d = doc["design"]
    hz = doc["exp1"]["reference_hz"] if "reference_hz" in doc["exp1"] else doc["tune_settings"]["w_ref"] / 2 / np.pi
    assert main(["simulate", "--plant", "p.toml", "--experiment", "exp1", "--wc", repr(d["wc"]), "--wo",
                 repr(d["wo"]), "--wr", repr(d["wr"][0]), "--b0", repr(d["b0"]), "--amplitude", "0.1",
                 "--reference-hz", repr(hz), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["runs"][0]["metrics"]
    assert doc["exp1"]["rms_error_ss"] == pytest.approx(run["rms_error_ss"], rel=1e-6)
    assert doc["exp1"]["control_rms"] == pytest.approx(run["control_rms"], rel=1e-6)


def test_exp3_says_input_disturbance_only_on_a_tf_plant():
    from eadrc.analysis.time.experiments import EXP3_TF, run_experiment
    from eadrc.design import TfPlant

    tf = TfPlant(num=(2500.0,), den=(1.0, 50.0, 0.0), input_limit=10.0)
    on_tf = run_experiment("exp3", wc=10, wo=100, wr=5, plant=tf, duration=0.2, amplitude=0.1, load=0.5)
    on_chain = run_experiment("exp3", duration=0.2, load_discs=(1,))
    assert on_tf.description == EXP3_TF and "disturbance" in on_tf.description
    assert on_chain.description == "robustness to a load step on each disc"
    assert "tf" not in on_chain.description


def test_observer_label_counts_the_states(capsys):
    from eadrc.design import ObserverStructure

    assert ObserverStructure(4, 1, 1).label == "n4-m1-r1 (7 states)"
    assert ObserverStructure(3, 4, 3).label == f"n3-m4-r3 ({3 + 4 + 2 * 3} states)"
    assert (ObserverStructure(2, 1, 1).label, ObserverStructure(2, 3, 0).label) == ("reso", "gpio")
    assert main(["margins", "--plant", "buck-dc-motor", "--wc", "50", "--wo", "2000", "--wr", "100"]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert rows[1].startswith("n4-m1-r1 (7 states) ")
    # the columns stay aligned with the wider label
    assert rows[0].index(" wc") + 3 == rows[1].index(" 50") + 3


def test_codegen_header_counts_the_observer_states(tmp_path, capsys):
    assert main(["codegen", "--plant", "buck-dc-motor", "--wc", "50", "--wo", "2000", "--wr", "100",
                 "--allow-unstable", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    header = (tmp_path / "eadrc_ctrl.h").read_text()
    line = next(ln for ln in header.splitlines() if "observer   " in ln)
    states = line.split("states: ")[1].split(", ")
    assert "n4-m1-r1 (7 states)" in line and len(states) == 7
    # --observer reso is this member on a plant of relative degree 4: the header's command says so, and works
    cmd = _regenerate(header)
    assert cmd.startswith("eadrc codegen --plant buck-dc-motor --observer reso ")
    first = _files(tmp_path)
    for p in tmp_path.iterdir():
        p.unlink()
    assert main(shlex.split(cmd)[1:] + ["--allow-unstable"]) == 0
    capsys.readouterr()
    assert _files(tmp_path) == first


def test_settled_at_is_the_last_time_outside_the_band():
    from eadrc.analysis.time.adaptive import settle_time, settled_at

    t = np.arange(0, 10, 0.01)
    target = np.full_like(t, 10.0)
    wr = target.copy()
    wr[50:150] = 11.0        # out at 0.5 ... 1.49 s: the start-up
    assert settled_at(t, wr, target) == pytest.approx(1.5)
    assert settle_time(t, wr, 10.0, t_from=5.0) == 0.0   # the old measure sees nothing after 5 s
    wr[-1] = 11.0
    assert settled_at(t, wr, target) == np.inf
    assert settled_at(t, target, target) == 0.0
    assert settled_at(t, 1.019 * target, target) == 0.0 and settled_at(t, 1.021 * target, target) == np.inf


def test_identify_json_reports_measured_jitter_and_tolerance_apart(tmp_path, capsys):
    t = np.arange(2000) * 1e-3
    t[1000:] += 4e-6                     # one interval 0.4 % long
    f = tmp_path / "s.csv"
    f.write_text("t,y\n" + "".join(f"{a:.17g},{np.sin(2 * np.pi * 20 * a):.17g}\n" for a in t))
    assert main(["identify", str(f), "--column", "y", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["time_jitter"] == pytest.approx(0.004, rel=1e-6)
    assert doc["time_jitter_tolerance"] == 0.01
    assert doc["units"]["time_jitter"].startswith("1 (measured") and "time_jitter_tolerance" in doc["units"]
    assert doc["dominant_hz"] == pytest.approx(20.0, abs=0.05)


def test_b0_has_one_spelling():
    from eadrc.analysis.plots.frequency import design_label
    from eadrc.design import Design
    from eadrc.design.units import PlantUnits

    from eadrc.export import DISCRETE_UNITS, units_for
    from eadrc.widgets import SLIDERS

    d = Design()
    units = PlantUnits.of(d.plant, 2)
    B0_UNIT = units.b0
    assert B0_UNIT == units.b0_inline == units_for(DISCRETE_UNITS, d.plant)["b0"] == "rad/(s^2 N m)"
    assert design_label(d).endswith(f"b0=270.3 {B0_UNIT}, continuous")
    assert B0_UNIT in SLIDERS["b0"][0]
    for src in (ROOT / "analysis").glob("*.py"):
        assert "kg·m²)" not in src.read_text(encoding="utf-8"), src.name


# --- set-up ------------------------------------------------------------------------------------------------------
def _make_n(target: str) -> str:
    # run under `make test` too: a nested make inherits MAKEFLAGS/MAKELEVEL and prints "Entering directory"
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS")}
    return subprocess.run(["make", "--no-print-directory", "-n", target], cwd=ROOT, capture_output=True, text=True,
                          check=True, env=env).stdout


def test_make_lab_passes_allow_root_exactly_when_root():
    import os

    lab = _make_n("lab").strip().splitlines()[-1]
    assert lab.startswith(".venv/bin/jupyter lab notebooks/")
    assert lab.endswith("--allow-root") == (os.getuid() == 0)


def test_make_deps_and_ci_share_one_installer_that_names_the_readme_packages():
    assert _make_n("deps").strip() == ".ci/deps"
    ci = (ROOT / ".ci" / "run").read_text()
    assert ".ci/deps" in ci and "apt-get install" not in ci
    script = (ROOT / ".ci" / "deps").read_text()
    named = set(re.findall(r"need\+=\(([^)]*)\)", script))
    packages = {p for group in named for p in group.split()}
    assert set(DEBIAN) <= packages
    setup = README[README.index("## Set-up"):README.index("## Notebooks")]
    for p in DEBIAN:
        assert f"`{p}`" in setup and p in setup.split("apt-get install")[1].split("\n")[0], p
    assert "make deps" in setup and ".venv/bin/eadrc" in setup and "source .venv/bin/activate" in setup
    assert "skips those tests, and its last line names what it skipped and why" in setup


def test_readme_examples_write_into_build_and_name_codegen_config():
    cli = README[README.index("## Command line"):README.index("### Limits")]
    block = re.search(r"```sh\n(.*?)```", cli, re.S).group(1)
    outputs = re.findall(r"--(?:plot|csv|mat|out) (\S+)", block)
    assert len(outputs) >= 4 and all(o.startswith("build/") for o in outputs), outputs
    assert "mkdir -p build" in block and "eadrc codegen --config " in block
    assert "build/" in (ROOT / ".gitignore").read_text().split()


pytest_plugins = ["pytester"]


def test_the_run_ends_with_one_line_naming_the_skipped_and_why(pytester):
    pytester.makeconftest((ROOT / "tests" / "conftest.py").read_text())
    pytester.makepyfile(test_x="""
        import pytest
        def test_misra(): pytest.skip("MISRA check needs cppcheck: apt-get install cppcheck")
        def test_misra2(): pytest.skip("MISRA check needs cppcheck: apt-get install cppcheck")
        @pytest.mark.skipif(True, reason="PIL needs qemu-system-arm: apt-get install qemu-system-arm")
        def test_pil(): pass
        def test_ok(): pass
    """)
    res = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    res.assert_outcomes(passed=1, skipped=3)
    last = [ln for ln in res.outlines if ln.strip()][-1]
    assert last == ("skipped 3 tests: MISRA check needs cppcheck: apt-get install cppcheck (2); PIL needs "
                    "qemu-system-arm: apt-get install qemu-system-arm (1). `make deps` installs the Debian packages "
                    "the C checks need")
    pytester.makepyfile(test_x="def test_ok(): pass\n")
    res = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    assert "skipped" not in res.outlines[-1] and "passed" in res.outlines[-1]
