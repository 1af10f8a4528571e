"""Closed-loop simulation: cross-checks against python-control and a plain Python loop, physics, seeds."""

import math

import casadi as ca
import control
import numpy as np
import pytest
from eadrc.analysis.time.physical import ECP205A_PHYSICAL, energy, rk4_function
from eadrc.analysis.time.references import harmonic, polynomial, samples
from eadrc.analysis.time.simulation import (
    BLOCK,
    MAX_CHUNK_FUNCTIONS,
    MAX_KEYS_PER_DESIGN,
    block_function,
    cached_lengths,
    chunk_calls,
    initial_z,
    loop_function,
    simulate,
    simulate_plain,
    step_function,
    step_load,
)
from eadrc.design import Design, Plant, as_design

from eadrc.cli import main

TS = 1e-3


@pytest.fixture(scope="module")
def nominal():
    return Design().discretize(TS)


@pytest.mark.parametrize("observer", ["reso", "gpio"])
def test_linear_loop_equals_python_control(observer):
    """Linear, noise-free plant: θ1 and τ equal the sampled loop of python-control (ZOH plant, dd.controller_ss).

    RK4 with 4 substeps per 1 ms sample: per-sample relative error ~(55 rad/s · 0.25 ms)^5/120·4 ≈ 2e-11, so
    the 3 s run must agree to far better than the required 1e-6 relative.
    """
    plant = Plant()
    dd = as_design(observer, wc=8, wo=150, plant=plant).discretize(TS)
    ref = harmonic(fade_in=0.5)
    n = 3000
    res = simulate(dd, plant, ref, n * TS)
    Gp = control.c2d(plant.state_space(1), TS, "zoh")
    Gc = dd.controller_ss()
    t = np.arange(n) * TS
    y = control.forced_response(control.feedback(Gp * Gc, 1), T=t, U=res.r).outputs
    u = control.forced_response(control.feedback(Gc, Gp), T=t, U=res.r).outputs
    assert np.max(np.abs(res.theta[:, 0] - y)) <= 1e-6 * np.max(np.abs(y))
    assert np.max(np.abs(res.u - u)) <= 1e-6 * np.max(np.abs(u))
    # and far tighter than the bound: the integrator is accurate to ~1e-9 here
    assert np.max(np.abs(res.theta[:, 0] - y)) <= 1e-8 * np.max(np.abs(y))


def test_energy_conserved_to_integrator_order():
    """τ = 0, no friction: RK4's energy error on an oscillator is O(h^5) per unit time (|R(jωh)| = 1 − (ωh)^6/144
    per step), so halving h divides the drift by ~32 (measured: 1.9e-6 at h = 1 ms, 6.0e-8 at 0.5 ms over 5 s)."""
    plant = Plant(c1=0.0, c2=0.0, c3=0.0)
    x0 = np.array([0.2, -0.1, 0.3, 1.0, -2.0, 0.5])
    n = 5000  # 5 s
    drifts = []
    for sub in (1, 2):
        F = rk4_function(plant, TS, sub).mapaccum("free", n)
        X = np.asarray(F(x0, np.zeros((1, n)), np.zeros((3, n))))
        E = energy(plant, X.T)
        E0 = float(energy(plant, x0))
        drifts.append(np.max(np.abs(E - E0)) / E0)
    assert drifts[1] < 1e-7  # default-like accuracy: energy conserved to 1e-7 relative over 5 s
    assert drifts[0] < 1e-5
    ratio = drifts[0] / drifts[1]
    assert 12 < ratio < 70, ratio  # RK4's dissipation scales as h^5 per unit time (32); h^4 would be 16


def test_seeded_runs_reproducible_bit_for_bit(nominal):
    plant = ECP205A_PHYSICAL
    dd = as_design("reso", plant=plant).discretize(TS)
    a = simulate(dd, plant, harmonic(fade_in=0.5), 1.0, seed=3)
    b = simulate(dd, plant, harmonic(fade_in=0.5), 1.0, seed=3, chunk=137)
    c = simulate(dd, plant, harmonic(fade_in=0.5), 1.0, seed=4)
    for name in ("theta", "u", "e_meas", "F_hat"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.e_meas, c.e_meas)
    assert a.metrics == b.metrics


def test_single_graph_equals_chunked_run():
    plant = ECP205A_PHYSICAL
    dd = as_design("reso", plant=plant).discretize(TS)
    ref = harmonic(fade_in=0.5)
    n = 600
    res = simulate(dd, plant, ref, n * TS, seed=1, chunk=250)
    t = np.arange(n) * TS
    r, rd, rdd = ref.evaluate(t)
    noise = np.random.default_rng(1).normal(0.0, plant.noise_std, n)
    W = np.vstack([r, rd, rdd, noise, np.zeros((3, n))])
    z0 = initial_z(dd, r[0])
    F = loop_function(dd, plant, n)
    _, Y = F(z0, W)
    assert np.array_equal(np.asarray(Y)[7], res.u)
    # the graph is differentiable: the jacobian of the final error w.r.t. the initial state exists and is finite
    z = ca.MX.sym("z", z0.size)
    Zs, _ = F(z, W)
    J = ca.Function("J", [z], [ca.jacobian(Zs[0, -1], z)])(z0)
    assert np.all(np.isfinite(np.asarray(J)))


def test_block_function_is_the_step_repeated_bit_for_bit():
    """The unrolled block the simulator evaluates does exactly the arithmetic of BLOCK successive steps."""
    plant = ECP205A_PHYSICAL
    dd = as_design("reso", plant=plant).discretize(TS)
    f = step_function(dd, plant)
    g = block_function(dd, plant, block=BLOCK)
    rng = np.random.default_rng(7)
    z0 = np.concatenate([rng.normal(0, 0.3, 6), rng.normal(0, 0.1, dd.order), [0.05]])
    W = np.vstack([rng.normal(0, 0.5, (3, BLOCK)), rng.normal(0, 1e-4, (1, BLOCK)), rng.normal(0, 0.1, (3, BLOCK))])
    z, ys = z0, []
    for k in range(BLOCK):
        z, y = f(z, W[:, k])
        ys.append(np.asarray(y).ravel())
    zb, yb = g(z0, W.T.ravel())
    assert np.array_equal(np.asarray(zb).ravel(), np.asarray(z).ravel())
    assert np.array_equal(np.asarray(yb).ravel(), np.concatenate(ys))
    assert not np.array_equal(np.asarray(zb).ravel(), z0)  # the state moved
    with pytest.raises(ValueError, match="block"):
        block_function(dd, plant, block=0)


def test_a_rejected_sample_holds_the_last_command_as_the_c_code_does():
    """One implausible measurement (noise of 1e3 rad, beyond e_max): the loop step holds u_last and leaves the
    observer state as it was, like the Python reference step."""
    from eadrc.design import ControllerState, step

    plant = ECP205A_PHYSICAL
    dd = as_design("reso", plant=plant).discretize(TS)
    f = step_function(dd, plant)
    z0 = initial_z(dd, 0.01)
    z0[6:-1] += np.linspace(-0.1, 0.1, dd.order)
    z0[-1] = 0.7
    z, y = f(z0, [0.0, 0.0, 0.0, 1e3, 0.0, 0.0, 0.0])
    z, y = np.asarray(z).ravel(), np.asarray(y).ravel()
    ref = step(dd, ControllerState(x=tuple(z0[6:-1]), u=0.7), float(y[6]))
    assert y[7] == 0.7 == ref.u and z[-1] == 0.7
    assert np.array_equal(z[6:-1], z0[6:-1]) and ref.x == tuple(z0[6:-1])


@pytest.mark.parametrize("n, chunk", [(604, 2000), (1237, 130), (3, 2000)])
def test_run_length_not_a_multiple_of_the_block(n, chunk):
    """Padded last block and power-of-two remainder calls: the same samples as the one-graph loop."""
    plant = ECP205A_PHYSICAL
    dd = as_design("reso", plant=plant).discretize(TS)
    ref = harmonic(fade_in=0.5)
    res = simulate(dd, plant, ref, n * TS, seed=2, chunk=chunk)
    assert res.u.shape == (n,) and res.theta.shape == (n, 3)
    t = np.arange(n) * TS
    r, rd, rdd = ref.evaluate(t)
    noise = np.random.default_rng(2).normal(0.0, plant.noise_std, n)
    W = np.vstack([r, rd, rdd, noise, np.zeros((3, n))])
    z0 = initial_z(dd, r[0])
    Z, Y = loop_function(dd, plant, n)(z0, W)
    assert np.array_equal(np.asarray(Y)[7], res.u)
    assert np.array_equal(np.asarray(Y)[0:3].T, res.theta)


def test_remainder_calls_and_cache_are_bounded():
    calls = chunk_calls
    for n_blocks in (1, 7, 199, 200, 201, 2000, 2047, 12345):
        sizes = calls(n_blocks, 200)
        assert sum(sizes) == n_blocks
        assert len(set(sizes)) <= 1 + int(math.log2(200))
    plant = Plant()
    dd = Design().discretize(TS)
    for chunk in range(10, 400, 10):  # 39 chunk lengths, several remainders each
        simulate(dd, plant, harmonic(), 0.5, chunk=chunk)
    per_dd = cached_lengths(dd)
    assert len(per_dd) == 1
    assert per_dd[0] == MAX_CHUNK_FUNCTIONS
    # plants of one structure share the parametric functions: other damping values add no entry
    for k in range(3):
        simulate(dd, Plant(c1=0.002 + 1e-4 * k), harmonic(), 0.02)
    assert len(cached_lengths(dd)) == 1
    # a design equal in value (a copy, as a distributed run sends to its workers) finds them too
    import pickle

    assert cached_lengths(pickle.loads(pickle.dumps(dd))) == cached_lengths(dd)
    for k in range(MAX_KEYS_PER_DESIGN + 3):  # another substeps count is another entry
        simulate(dd, plant, harmonic(), 0.02, substeps=5 + k)
    assert len(cached_lengths(dd)) == MAX_KEYS_PER_DESIGN


def test_casadi_loop_matches_plain_python_loop():
    """Nonlinear plant (friction, cogging, ripple, limit), no quantisation: CasADi RK4 graph vs the reference
    ``step`` + ``solve_ivp`` (rtol 1e-11): agreement to 1e-4 relative after 0.4 s."""
    plant = ECP205A_PHYSICAL.replace(encoder_counts=None, noise_std=0.0)
    dd = as_design("reso", plant=plant).discretize(TS)
    ref = harmonic()
    a = simulate(dd, plant, ref, 0.4)
    b = simulate_plain(dd, plant, ref, 0.4, rtol=1e-11, atol=1e-13)
    assert np.max(np.abs(a.theta - b.theta)) <= 1e-4 * np.max(np.abs(b.theta))
    assert np.max(np.abs(a.u - b.u)) <= 1e-4 * np.max(np.abs(b.u))
    assert np.max(np.abs(a.F_true - b.F_true)) <= 1e-4 * np.max(np.abs(b.F_true))


def test_load_step_on_bottom_disc_rejected():
    """0.2 N·m step on the driven disc at t = 5 s: the error peaks above 3e-3 rad, and from 0.5 s after the
    step stays below 1.2e-3 rad (the unloaded steady-state level, ~1.05e-3 rad with quantisation + noise)."""
    plant = ECP205A_PHYSICAL
    dd = as_design("reso", plant=plant).discretize(TS)
    res = simulate(dd, plant, harmonic(fade_in=1.0), 10.0, loads=[step_load(1, 0.2, 5.0)])
    e, t = np.abs(res.e), res.t
    assert np.max(e[(t >= 3) & (t < 5)]) < 1.2e-3
    assert np.max(e[(t >= 5) & (t < 5.2)]) > 3e-3
    assert np.max(e[t >= 5.5]) < 1.2e-3


def test_disturbance_estimate_tracks_true_disturbance():
    plant = ECP205A_PHYSICAL
    dd = as_design("reso", plant=plant).discretize(TS)
    res = simulate(dd, plant, harmonic(fade_in=1.0), 4.0)
    ss = res.t >= 2.0
    rel = np.sqrt(np.mean((res.F_true - res.F_hat)[ss] ** 2)) / np.sqrt(np.mean(res.F_true[ss] ** 2))
    assert rel < 0.05
    assert res.metrics.est_error_rms < 2e-4


def test_b0_mismatch_is_an_input():
    plant = Plant()
    r = harmonic(fade_in=0.5)
    d_ok = as_design("reso", plant=plant)
    d_lo = as_design("reso", plant=plant, b0=0.75 * plant.b)
    a = simulate(d_ok.discretize(TS), plant, r, 2.0)
    b = simulate(d_lo.discretize(TS), plant, r, 2.0)
    assert d_lo.b0 == pytest.approx(0.75 / plant.J1)
    assert not np.allclose(a.u, b.u)
    assert b.metrics.rms_error_ss < 2e-3  # still tracks the 0.5 rad reference (1.2e-3 rad rms in 1..2 s)


def test_references():
    t = np.linspace(0, 2, 2001)
    r, rd, rdd = polynomial([1.0, -0.5], [1.0, 0.5]).evaluate(t)
    assert r[0] == 0.0 and r[1000] == pytest.approx(1.0) and r[-1] == pytest.approx(-0.5)
    assert np.max(np.abs(np.gradient(r, t) - rd)) < 1e-2
    assert np.max(np.abs(np.gradient(rd, t) - rdd)) < 0.2
    h = harmonic(amplitude=0.3, freq_hz=1.5, fade_in=0.4)
    r, rd, rdd = h.evaluate(t)
    assert np.max(np.abs(np.gradient(r, t) - rd)) < 1e-3 * 0.3 * 2 * math.pi * 1.5 * 10
    s = samples(t, np.sin(t)).evaluate(np.array([0.5, 1.0]))
    assert np.allclose(s[0], np.sin([0.5, 1.0]), atol=1e-8)
    with pytest.raises(ValueError, match="durations"):
        polynomial([1.0], [-1.0])


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["simulate", "--experiment", "exp1", "--duration", "-1"], "--duration"),
        (["simulate", "--experiment", "exp1", "--ts", "0"], "--ts"),
        (["simulate", "--experiment", "exp1", "--ts", "0.2"], "wo*ts"),
        (["simulate", "--experiment", "exp1", "--ts", "0.02", "--method", "euler"], "wo*ts"),
        (["simulate", "--experiment", "exp7"], "--experiment"),
    ],
)
def test_cli_bad_input_one_line_exit_2(argv, msg, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1


def test_library_bad_input():
    dd = Design().discretize(TS)
    with pytest.raises(ValueError, match="duration"):
        simulate(dd, Plant(), harmonic(), -1.0)
    with pytest.raises(ValueError, match="wo\\*ts"):
        simulate(Design(wo=150).discretize(0.2), Plant(), harmonic(), 1.0)
    with pytest.raises(ValueError, match="disc"):
        step_load(0, 0.1, 0.0)
    with pytest.raises(ValueError, match=r"load disc must be a disc index in \[1, 3\]"):
        simulate(dd, Plant(), harmonic(), 0.01, loads=[step_load(4, 0.1, 0.0)])
    stiff = Plant(coulomb=(0.0, 0.05, 0.0))  # friction slope 0.05/(0.01·0.0011) ≈ 4545 1/s
    with pytest.raises(ValueError, match="substeps must be >= 2"):
        rk4_function(stiff, TS, 1)
    rk4_function(stiff, TS, 2)


def test_cli_simulate_json(capsys):
    import json

    assert main(["simulate", "--experiment", "exp1", "--duration", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    run = out["runs"][0]
    assert {"label", "observer", "wc", "wo", "wr", "b0", "metrics"} <= set(run)
    assert {"rms_error", "max_error", "rms_error_ss", "iae", "control_rms", "control_noise_rms"} <= set(
        run["metrics"])
    assert run["wo"] == 150.0 and run["observer"] == "reso"


def test_the_simulate_workflow_gives_the_commands_document_and_csv(tmp_path, capsys):
    import csv
    import json

    from eadrc.analysis.time.experiments import plan_experiment

    from eadrc.plants import load_plant
    from eadrc.workflows import SimulateJob

    f = tmp_path / "s.csv"
    assert main(["simulate", "--experiment", "exp1", "--duration", "0.5", "--json", "--csv", str(f)]) == 0
    cli = json.loads(capsys.readouterr().out)
    plant = load_plant("ecp205a")  # the command's default plant
    d = as_design("reso", plant=plant)
    plan = plan_experiment("exp1", wc=d.wc, wo=d.wo, wr=d.wr[0], duration=0.5, plant=plant)
    report = SimulateJob(plan, plant).run()
    assert json.loads(json.dumps(report.to_dict())) == cli
    with open(f, newline="") as fh:
        assert [tuple(r) for r in csv.reader(fh)] == list(report.csv_rows())
    assert capsys.readouterr() == ("", "")  # the workflow prints nothing


def test_progress_is_a_fraction_callback_and_the_library_prints_nothing(capsys):
    dd = Design().discretize(TS)
    seen = []
    a = simulate(dd, Plant(), harmonic(), 0.5, chunk=100, progress=seen.append)
    b = simulate(dd, Plant(), harmonic(), 0.5, chunk=100)
    assert seen == sorted(seen) and len(seen) == 5 and seen[-1] == 1.0
    assert np.array_equal(a.u, b.u)
    assert capsys.readouterr() == ("", "")


# --- any plant ----------------------------------------------------------------------------------------------------
def _chain_ss(J, k, c, d, sensor, load_disc=None):
    """State space of a chain built here from its parameters (M θ'' + D θ' + K θ = e1 τ + e_l l), independent of
    the package: inputs [τ] or [τ, l], output θ_sensor."""
    n = len(J)
    K = np.zeros((n, n))
    D = np.diag(np.asarray(c, float))
    for i in range(n - 1):
        for M, v in ((K, k[i]), (D, d[i])):
            M[i, i] += v
            M[i + 1, i + 1] += v
            M[i, i + 1] -= v
            M[i + 1, i] -= v
    Minv = np.diag(1.0 / np.asarray(J, float))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ D]])
    cols = [0] + ([load_disc - 1] if load_disc else [])
    B = np.zeros((2 * n, len(cols)))
    for j, i in enumerate(cols):
        B[n + i, j] = 1.0 / J[i]
    C = np.zeros((1, 2 * n))
    C[0, sensor - 1] = 1.0
    return A, B, C


def _sampled_loop(A, B, C, dd, r, load=None):
    """y and u of the sampled loop built here: ZOH plant (python-control c2d) with inputs [u, (l)], the design's
    discrete controller (dd.controller_ss) from e = r − y to u, closed by hand; forced_response."""
    Gp = control.c2d(control.ss(A, B, C, np.zeros((1, B.shape[1]))), TS, "zoh")
    Gc = dd.controller_ss()
    Ap, Bp, Cp = Gp.A, Gp.B, Gp.C
    Ac, Bc, Cc, Dc = Gc.A, Gc.B, Gc.C, Gc.D
    nx, nc = Ap.shape[0], Ac.shape[0]
    # u = Cc xc + Dc (r − Cp xp); xp+ = Ap xp + Bp[:, 0] u + Bp[:, 1] l; xc+ = Ac xc + Bc (r − Cp xp)
    Bu = Bp[:, :1]
    Acl = np.block([[Ap - Bu @ Dc @ Cp, Bu @ Cc], [-Bc @ Cp, Ac]])
    Bcl = np.block([[Bu @ Dc], [Bc]])
    inputs = [r]
    if load is not None:
        Bcl = np.hstack([Bcl, np.vstack([Bp[:, 1:], np.zeros((nc, 1))])])
        inputs.append(load)
    Ccl = np.vstack([np.hstack([Cp, np.zeros((1, nc))]), np.hstack([-Dc @ Cp, Cc])])
    Dcl = np.zeros((2, Bcl.shape[1]))
    Dcl[1, 0] = Dc[0, 0]
    t = np.arange(r.size) * TS
    out = control.forced_response(control.ss(Acl, Bcl, Ccl, Dcl, TS), T=t, U=np.vstack(inputs)).outputs
    assert nx + nc == Acl.shape[0]
    return out[0], out[1]


def test_two_mass_linear_loop_equals_python_control():
    """The two-mass drive (N = 2, spring damping): θ1 and τ of the simulator (RK4, 4 substeps) equal the sampled loop
    built here from the parameters, to 1e-8 relative over 3 s."""
    from eadrc.plants import load_plant

    plant = load_plant("two-mass").linear()
    dd = as_design("reso", wc=10.0, wo=400.0, wr=(2 * math.pi,), plant=plant).discretize(TS)
    ref = harmonic(1.0, 1.0, fade_in=0.5)
    res = simulate(dd, plant, ref, 3.0)
    A, B, C = _chain_ss((0.005, 0.005), (700.0,), (0.0, 0.0), (0.01,), 1)
    y, u = _sampled_loop(A, B, C, dd, res.r)
    assert np.max(np.abs(res.theta[:, 0] - y)) <= 1e-8 * np.max(np.abs(y))
    assert np.max(np.abs(res.u - u)) <= 1e-8 * np.max(np.abs(u))
    assert res.theta.shape == (3000, 2) and np.array_equal(res.y, res.theta[:, 0])


def test_load_step_on_disc_2_of_a_3_disc_chain_equals_python_control():
    """A 3-disc chain with spring damping, a 0.3 N·m step on disc 2 at 1 s: the simulator's θ1 and τ equal the
    sampled loop with the load as a second ZOH input, built here."""
    from eadrc.design import Chain

    J, k, c, d = (0.004, 0.002, 0.0015), (1.5, 0.9), (0.002, 0.001, 0.001), (0.003, 0.001)
    plant = Chain(inertias=J, stiffness=k, damping=c, coupling_damping=d)
    dd = as_design("reso", wc=8.0, wo=150.0, wr=(2 * math.pi * 2.0,), plant=plant).discretize(TS)
    ref = harmonic(0.4, 2.0, fade_in=0.5)
    res = simulate(dd, plant, ref, 3.0, loads=[step_load(2, 0.3, 1.0)])
    A, B, C = _chain_ss(J, k, c, d, 1, load_disc=2)
    load = np.where(res.t >= 1.0, 0.3, 0.0)
    y, u = _sampled_loop(A, B, C, dd, res.r, load)
    assert np.max(np.abs(res.theta[:, 0] - y)) <= 1e-8 * np.max(np.abs(y))
    assert np.max(np.abs(res.u - u)) <= 1e-8 * np.max(np.abs(u))
    # the load acts: without it the run differs by far more than the agreement above
    free = simulate(dd, plant, ref, 3.0)
    assert np.max(np.abs(free.u - res.u)) > 0.1


TF3 = dict(num=(2000.0,), den=(1.0, 60.0, 500.0, 0.0))


def test_tf_plant_of_order_3_linear_loop_and_true_disturbance():
    """A TF of relative degree 3 (n = 3): y and u equal the sampled loop of python-control's own realisation of
    num/den, and F_true equals e''' + k3 e'' + k2 e' + b0 u computed here from that realisation."""
    from eadrc.design import TfPlant

    plant = TfPlant(**TF3, input_unit="V")
    dd = as_design("reso", wc=10.0, wo=100.0, wr=(math.pi,), plant=plant).discretize(TS)
    ref = harmonic(1.0, 0.5, fade_in=0.5)
    res = simulate(dd, plant, ref, 3.0)
    G = control.ss(control.tf(*TF3.values()))
    A, B, C = G.A, G.B, G.C
    y, u = _sampled_loop(A, B, C, dd, res.r)
    assert np.max(np.abs(res.y - y)) <= 1e-8 * np.max(np.abs(y))
    assert np.max(np.abs(res.u - u)) <= 1e-8 * np.max(np.abs(u))
    # the realisation differs from the package's: map its state through the output derivatives (observability)
    O = np.vstack([C, C @ A, C @ A @ A])
    Op = np.vstack([plant.matrices()[2] @ np.linalg.matrix_power(plant.matrices()[0], j) for j in range(3)])
    x_here = np.linalg.solve(O, Op @ res.x.T)  # states of G with the same y, y', y''
    ys = [(C @ np.linalg.matrix_power(A, j) @ x_here).ravel() for j in range(3)]
    ys.append((C @ A @ A @ A @ x_here).ravel() + (C @ A @ A @ B).item() * res.u)
    rs = ref.derivatives(res.t, 3)
    k = dd.design.controller_gains
    F = (rs[3] - ys[3]) + k[2] * (rs[2] - ys[2]) + k[1] * (rs[1] - ys[1]) + dd.design.b0 * res.u
    assert np.max(np.abs(res.F_true - F)) <= 1e-7 * np.max(np.abs(F))
    assert res.output_names == ("y", "y_d1") and res.theta.shape == (3000, 1)


def test_two_mass_tracking_error_bounds():
    """Two-mass drive as in its plant file (14 N·m limit), 1 rad at 1 Hz: with ω_r at the reference the steady-state
    RMS error is below 1e-8 rad (measured 3.7e-14); with ω_r 50 % off it is above 1e-5 rad (measured 2.1e-5)."""
    from eadrc.plants import load_plant

    plant = load_plant("two-mass")
    ref = harmonic(1.0, 1.0, fade_in=1.0)
    tuned = as_design("reso", wc=10.0, wo=400.0, wr=(2 * math.pi,), plant=plant).discretize(TS)
    off = as_design("reso", wc=10.0, wo=400.0, wr=(1.5 * 2 * math.pi,), plant=plant).discretize(TS)
    a = simulate(tuned, plant, ref, 6.0).metrics
    b = simulate(off, plant, ref, 6.0).metrics
    assert a.rms_error_ss < 1e-8
    assert b.rms_error_ss > 1e-5
    assert a.saturated_fraction == 0.0 and a.control_rms < 14.0


def test_quantisation_of_a_tf_output():
    """encoder_counts = 4096 on a TF output (q = 2π/4096 = 1.53e-3): the measured error differs from the true one
    by at most q/2 and the steady-state error grows from < 1e-6 (ideal sensor) to between 0.02 q and q."""
    from eadrc.design import TfPlant

    ideal = TfPlant(**TF3, input_limit=24.0)
    coarse = ideal.replace(encoder_counts=4096)
    q = 2 * math.pi / 4096
    dd = as_design("reso", wc=10.0, wo=100.0, wr=(math.pi,), plant=ideal).discretize(TS)
    ref = harmonic(1.0, 0.5, fade_in=1.0)
    a = simulate(dd, ideal, ref, 6.0)
    b = simulate(dd, coarse, ref, 6.0)
    assert a.metrics.rms_error_ss < 1e-6
    assert np.max(np.abs(b.e_meas - b.e)) <= q / 2 * (1 + 1e-9)
    assert np.max(np.abs(b.e_meas - b.e)) > 0.4 * q
    assert 0.02 * q < b.metrics.rms_error_ss < q


def test_frd_plant_is_refused():
    from eadrc.design import FrdPlant

    w = np.geomspace(1.0, 100.0, 16)
    frd = FrdPlant(w=tuple(w), mag=tuple(1.0 / w**2), phase_deg=(-180.0,) * 16, relative_degree=2)
    dd = Design().discretize(TS)
    with pytest.raises(ValueError, match="simulate needs a plant model"):
        simulate(dd, frd, harmonic(), 0.1)
    with pytest.raises(ValueError, match="simulate needs a plant model"):
        step_function(dd, frd)


def test_buck_dc_motor_tracks_a_speed_reference():
    """The buck-converter-fed DC motor (n = 4, 32 V limit) at Ts = 20 µs, ω_c = 50, ω_o = 1e4: 10 rad/s at 2 Hz is
    tracked to a steady-state RMS error below 1e-3 rad/s (measured 6.1e-5) without saturating; F_true is checked by
    the order-3 test above."""
    from eadrc.plants import load_plant

    plant = load_plant("buck-dc-motor")
    dd = as_design("reso", wc=50.0, wo=1e4, wr=(4 * math.pi,), plant=plant).discretize(2e-5)
    res = simulate(dd, plant, harmonic(10.0, 2.0, fade_in=0.5, unit="rad/s"), 1.5)
    assert res.metrics.rms_error_ss < 1e-3
    assert res.metrics.saturated_fraction < 0.01


# -- many plants of one structure: the parametric step function and simulate_batch -----------------------------

SIGNALS = ("theta", "omega", "e", "e_meas", "u", "F_true", "F_hat", "e_hat", "x", "y")


def _spread(plant, keys, n, seed, spread=0.2):
    """``n`` copies of ``plant`` with each key drawn uniformly within ±spread of its nominal value."""
    rng = np.random.default_rng(seed)
    nominal = {k: getattr(plant, k.split("[")[0])[int(k[k.index("[") + 1:-1]) - 1] for k in keys}
    return [plant.with_parameters({k: v * rng.uniform(1 - spread, 1 + spread) for k, v in nominal.items()})
            for _ in range(n)]


def _assert_runs_equal(a, b):
    for name in SIGNALS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.metrics == b.metrics


def _tf_case():
    from eadrc.design import TfPlant

    plant = TfPlant(**TF3, input_limit=24.0, encoder_counts=4096, noise_std=1e-5)
    dd = as_design("reso", wc=10.0, wo=100.0, wr=(math.pi,), plant=plant).discretize(TS)
    return dd, plant, _spread(plant, ["num[1]", "den[2]", "den[3]"], 3, 5), harmonic(1.0, 0.5, fade_in=0.5)


def _two_mass_case():
    from eadrc.plants import load_plant

    plant = load_plant("two-mass")
    dd = as_design("reso", wc=10.0, wo=400.0, wr=(2 * math.pi,), plant=plant).discretize(TS)
    keys = ["inertias[1]", "inertias[2]", "stiffness[1]", "coupling_damping[1]"]
    return dd, plant, _spread(plant, keys, 3, 6), harmonic(1.0, 1.0, fade_in=0.5)


def _ecp_case():
    plant = ECP205A_PHYSICAL
    dd = as_design("reso", plant=plant).discretize(TS)
    keys = ["inertias[1]", "inertias[2]", "inertias[3]", "stiffness[1]", "stiffness[2]", "coulomb[1]"]
    return dd, plant, _spread(plant, keys, 3, 7), harmonic(fade_in=0.5)


@pytest.mark.parametrize("case, exact", [(_ecp_case, True), (_two_mass_case, True), (_tf_case, False)],
                         ids=["ecp205a", "two-mass", "tf3"])
def test_parametric_step_equals_the_constant_one_bit_for_bit(case, exact):
    """The step function with the plant's numbers as an input gives, at those numbers, exactly the outputs of the
    one with the numbers as constants (random states and inputs, each plant of the spread). A TF's RK4 state
    differs in rare steps by one rounding (measured: 3-7 of 600 outputs, at most 5e-16 relative; CasADi treats a
    constant coefficient and a symbolic one differently when it builds the graph): 1e-14 relative there."""
    from eadrc.analysis.time.physical import parameter_values, structure_of
    from eadrc.analysis.time.simulation import parametric_step_function

    dd, _, plants, _ = case()
    g = parametric_step_function(dd, structure_of(plants[0]))
    rng = np.random.default_rng(11)
    for plant in plants:
        f = step_function(dd, plant)
        p = parameter_values(plant)
        for _ in range(200):
            z, w = rng.normal(0, 0.2, f.size1_in(0)), rng.normal(0, 0.2, f.size1_in(1))
            for a, b in zip(f(z, w), g(z, w, p), strict=True):
                a, b = np.asarray(a).ravel(), np.asarray(b).ravel()
                if exact:
                    assert np.array_equal(a, b)
                else:
                    assert np.all(np.abs(a - b) <= 1e-14 * np.abs(a)), np.max(np.abs(a - b) / np.abs(a))


@pytest.mark.parametrize("case", [_ecp_case, _two_mass_case, _tf_case], ids=["ecp205a", "two-mass", "tf3"])
def test_batch_equals_simulate_per_plant_bit_for_bit(case):
    """Each sample of a batch is exactly (np.array_equal, every signal and metric) the run ``simulate`` gives on
    that plant with that seed; the plants differ (the runs are not all the same)."""
    from eadrc.analysis.time.simulation import simulate_batch

    dd, _, plants, ref = case()
    seeds = [(3, i) for i in range(len(plants))]
    batch = simulate_batch(dd, plants, ref, 0.6, seeds=seeds, signals=True)
    assert len(batch) == len(plants) and batch.substeps == (4,) * len(plants)
    for plant, seed, res, m in zip(plants, seeds, batch.results, batch.metrics, strict=True):
        one = simulate(dd, plant, ref, 0.6, seed=seed)
        _assert_runs_equal(res, one)
        assert m == one.metrics
    assert not np.array_equal(batch.results[0].u, batch.results[1].u)
    # a batch of one is simulate too
    _assert_runs_equal(simulate_batch(dd, plants[2:], ref, 0.6, seeds=seeds[2:], signals=True).results[0],
                       simulate(dd, plants[2], ref, 0.6, seed=seeds[2]))


def test_batch_results_do_not_depend_on_the_batch_size_or_the_group():
    """Five plants in one batch, in groups of 2, and split into batches of 2 and 3: the same numbers, bit for bit;
    the default seeds are the sample indices."""
    from eadrc.analysis.time.simulation import simulate_batch

    dd, plant, _, ref = _ecp_case()
    plants = _spread(plant, ["inertias[1]", "stiffness[2]"], 5, 8)
    seeds = [(9, i) for i in range(5)]
    whole = simulate_batch(dd, plants, ref, 0.5, seeds=seeds, signals=True)
    grouped = simulate_batch(dd, plants, ref, 0.5, seeds=seeds, signals=True, group=2, chunk=130)
    split = (simulate_batch(dd, plants[:2], ref, 0.5, seeds=seeds[:2], signals=True).results
             + simulate_batch(dd, plants[2:], ref, 0.5, seeds=seeds[2:], signals=True).results)
    for a, b, c in zip(whole.results, grouped.results, split, strict=True):
        _assert_runs_equal(a, b)
        _assert_runs_equal(a, c)
    default = simulate_batch(dd, plants[:2], ref, 0.5)
    assert default.metrics[1] == simulate(dd, plants[1], ref, 0.5, seed=1).metrics
    assert default.results is None and default.to_dict()["metrics"][0] == default.metrics[0].to_dict()


def test_batch_substeps_follow_each_plant():
    """A plant stiff enough to need more RK4 steps runs with its own count (as simulate would), the others with 4;
    a forced count below a plant's need is refused."""
    from eadrc.analysis.time.physical import min_substeps
    from eadrc.analysis.time.simulation import simulate_batch

    dd, plant, _, ref = _ecp_case()
    stiff = plant.replace(kappa1=3e5)
    need = min_substeps(stiff, TS)
    assert need > 4
    batch = simulate_batch(dd, [plant, stiff], ref, 0.2, seeds=[0, 1], signals=True)
    assert batch.substeps == (4, need)
    _assert_runs_equal(batch.results[1], simulate(dd, stiff, ref, 0.2, seed=1))
    with pytest.raises(ValueError, match=f"substeps must be >= {need} .*plant 2"):
        simulate_batch(dd, [plant, stiff], ref, 0.2, substeps=4)


def test_batch_refuses_plants_of_another_structure():
    from eadrc.analysis.time.simulation import simulate_batch
    from eadrc.design import TfPlant

    dd, plant, _, ref = _ecp_case()
    cases = [
        ([plant, plant.replace(coulomb=None)], "plants must share one structure: plant 1 is a 3-disc chain.*plant 2"),
        ([plant, plant.replace(sensor=3)], "plant 2 a 3-disc chain, sensor 3"),
        ([plant, plant.replace(encoder_counts=None)], "plants must share one structure"),
        ([plant, TfPlant(num=(270.0,), den=(1.0, 0.0, 0.0))], "plant 2 a tf of order 2"),
    ]
    for plants, msg in cases:
        with pytest.raises(ValueError, match=msg) as err:
            simulate_batch(dd, plants, ref, 0.1)
        assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="plants must be a non-empty list"):
        simulate_batch(dd, [], ref, 0.1)
    with pytest.raises(ValueError, match="seeds must be a sequence of 2 seeds"):
        simulate_batch(dd, [plant, plant], ref, 0.1, seeds=[1])
    with pytest.raises(ValueError, match="group must be"):
        simulate_batch(dd, [plant], ref, 0.1, group=0)


def test_batch_progress_is_a_fraction_of_the_batch():
    from eadrc.analysis.time.simulation import simulate_batch

    dd, _, plants, ref = _ecp_case()
    seen = []
    simulate_batch(dd, plants, ref, 0.3, progress=seen.append, group=2, chunk=100)
    assert seen[-1] == 1.0 and all(0 < f <= 1 for f in seen) and seen == sorted(seen)
