"""The exported controller: sources (strict C99, no allocator), the binding against independent evaluations of the
law, the packet hold and the guard on a delay trace that leaves the certified box, and the sampled-data loop
against the continuous-time simulation."""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess

import numpy as np
import pytest

import cac_design as cd
from cac_design.codegen import build_model
from cac_design.deploy import export_controller, load, sampled_loop
from cac_design.deploy.emit import STRICT_FLAGS
from cac_design.deploy.sampled import max_deviation
from cac_design.errors import InputError

pytestmark = pytest.mark.needs_compiler

SHORT_A = cd.scenario("A", horizon=1.0)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Scenario A (horizon 1 s, before the operator's force) exported at 2, 4 and 8 kHz."""
    root = tmp_path_factory.mktemp("export")
    return {rate: export_controller(SHORT_A, rate=float(rate), out=root / str(rate)) for rate in (2000, 4000, 8000)}


@pytest.fixture(scope="module")
def sim_a():
    return cd.simulate(SHORT_A)


def _sources(d):
    return sorted(p for p in d.iterdir() if p.suffix in (".c", ".h"))


def test_export_writes_the_contract_files(exported):
    for side, d in exported[2000].items():
        names = {p.name for p in d.iterdir()}
        pre = f"cac_{side}"
        assert {
            f"{pre}.h",
            f"{pre}.c",
            f"{pre}_params.h",
            f"{pre}_kernels.c",
            f"{pre}_kernels.h",
            "CMakeLists.txt",
            "build.sh",
            "example_loop.c",
            f"lib{pre}.so",
            f"{pre}.json",
        } <= names


def test_export_refuses_to_clobber_and_bad_input(tmp_path):
    export_controller(SHORT_A, side="master", out=tmp_path)
    with pytest.raises(InputError, match="out"):
        export_controller(SHORT_A, side="master", out=tmp_path)
    for kw, field in (({"side": "left"}, "side"), ({"rate": 0.0}, "rate"), ({"integrator": "rk4"}, "integrator")):
        with pytest.raises(InputError) as e:
            export_controller(SHORT_A, out=tmp_path / "x", **kw)
        assert e.value.field == field
    with pytest.raises(InputError) as e:
        export_controller(cd.scenario("A", controller="baseline"), out=tmp_path / "y")
    assert e.value.field == "scenario.controller"


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_sources_compile_strictly_and_link_together(exported, tmp_path, cc):
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} not on PATH")
    dm, ds = exported[2000]["master"], exported[2000]["slave"]
    objs = []
    for d in (dm, ds):
        for src in sorted(d.glob("*.c")):
            if src.name == "example_loop.c":
                continue
            obj = tmp_path / f"{d.name}-{src.stem}.o"
            r = subprocess.run(
                [cc, *STRICT_FLAGS, "-O2", "-c", str(src), "-o", str(obj)], capture_output=True, text=True
            )
            assert r.returncode == 0 and r.stderr == "", r.stderr
            objs.append(str(obj))
    # both sides in one program: no symbol clashes
    main = tmp_path / "both.c"
    main.write_text(
        '#include "cac_master.h"\n#include "cac_slave.h"\nint main(void) {\n'
        "    cac_master_params pm; cac_slave_params ps; cac_master_state sm; cac_slave_state ss;\n"
        "    cac_master_default_params(&pm); cac_slave_default_params(&ps);\n"
        "    return cac_master_init(&sm, &pm) | cac_slave_init(&ss, &ps);\n}\n"
    )
    r = subprocess.run(
        [cc, *STRICT_FLAGS, f"-I{dm}", f"-I{ds}", str(main), *objs, "-o", str(tmp_path / "both"), "-lm"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert subprocess.run([str(tmp_path / "both")]).returncode == 0


def test_sources_call_no_allocator_and_hold_no_mutable_globals(exported):
    alloc = re.compile(r"\b(malloc|calloc|realloc|free|alloca|aligned_alloc|posix_memalign|strdup)\s*\(")
    for d in exported[2000].values():
        for src in _sources(d):
            text = re.sub(r"/\*.*?\*/", "", src.read_text(), flags=re.S)
            assert not alloc.search(text), f"{src.name}: {alloc.search(text).group(0)}"
            for line in text.splitlines():  # every static object is const (functions are static too)
                if re.match(r"\s*static\b", line) and "(" not in line:
                    assert re.match(r"\s*static\s+const\b", line), f"{src.name}: {line}"


def test_example_loop_builds_with_its_one_line_command_and_tracks(exported, tmp_path):
    d = tmp_path / "m"
    shutil.copytree(exported[2000]["master"], d)
    r = subprocess.run(["sh", str(d / "build.sh")], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    out = subprocess.run([str(d / "example_loop")], capture_output=True, text=True, check=True).stdout
    errs = [float(m) for m in re.findall(r"max \|q - q_r\| = ([0-9.]+)", out)]
    assert len(errs) == 11 and errs[-1] < 0.2 * errs[0]


def _law_truth(mf, q, dq, qr, dqr, th_is_theta, K, lam):
    """τ = −(M a + C b − G) − K η with a = λ e_v, b = λ e from the robot's M, C, G (θ̂ = θ): independent of Y."""
    assert th_is_theta
    e, ev = q - qr, dq - dqr
    M, Cm, G = (np.asarray(f).astype(float) for f in (mf.M(q), mf.C(q, dq), mf.G(q)))
    return -(M @ (lam * ev) + Cm @ (lam * e) - G.ravel()) - K * (dq + lam * e)


def test_torque_matches_the_robot_model(exported):
    mf = build_model("paper-master")
    ctl = load(exported[2000]["master"])
    ctl.set_params(theta_hat0=mf.theta)
    ctl.reset()
    rng = np.random.default_rng(3)
    q, dq, qr, dqr = (rng.uniform(-1, 1, 2) for _ in range(4))
    tau, st = ctl.step(0.0, q, dq, (-0.2, qr, dqr))
    assert st == 0
    K, lam = ctl.params()["K"], ctl.params()["lambda"]
    np.testing.assert_allclose(tau, _law_truth(mf, q, dq, qr, dqr, True, K, lam), rtol=1e-12, atol=1e-12)


def test_no_packet_fallback_holds_gravity_and_damps(exported):
    mf = build_model("paper-slave")
    ctl = load(exported[2000]["slave"])
    ctl.set_params(theta_hat0=mf.theta)
    ctl.reset()
    q, dq = np.array([0.3, -0.4]), np.array([0.5, 0.1])
    tau, st = ctl.step(0.0, q, dq, None)
    assert st & ctl.NO_PACKET and st & ctl.FALLBACK
    np.testing.assert_allclose(tau, np.asarray(mf.G(q)).ravel() - ctl.params()["K"] * dq, rtol=1e-12)
    assert ctl.diagnostics()["delay"] == -1.0


def test_packet_hold_ignores_older_packets(exported):
    ctl = load(exported[2000]["master"])
    q = np.zeros(2)
    ctl.step(1.0, q, q, (0.7, np.ones(2), q))
    t1, _ = ctl.step(1.001, q, q, (0.5, -np.ones(2), q))  # older: ignored
    t2, _ = ctl.step(1.002, q, q, None)
    assert ctl.diagnostics()["delay"] == pytest.approx(1.002 - 0.7)
    ref = load(exported[2000]["master"])
    ref.step(1.0, q, q, (0.7, np.ones(2), q))
    r1, _ = ref.step(1.001, q, q, None)
    np.testing.assert_array_equal(t1, r1)


def test_step_into_a_given_array_gives_the_same_torque(exported):
    a, b = load(exported[2000]["slave"]), load(exported[2000]["slave"])
    out = np.empty(2)
    for k in range(5):
        t = 1e-3 * k
        q = np.array([0.1 * k, -0.2])
        ta, sa = a.step(t, q, q, (t - 0.1, q + 0.01, q))
        tb, sb = b.step(t, q, q, (t - 0.1, q + 0.01, q), out=out)
        assert tb is out and sa == sb
        np.testing.assert_array_equal(ta, tb)
    assert ta is not a.step(0.01, q, q)[0]  # without out: a new array every call (the caller may keep it)


def test_set_params_validates_and_reset_restores(exported):
    ctl = load(exported[2000]["master"])
    with pytest.raises(InputError):
        ctl.set_params(P0=0.01)  # below kappa0 = 0.1: mu < 0
    with pytest.raises(InputError, match="gain"):
        ctl.set_params(gain=1.0)
    th0 = ctl.estimates()["theta_hat"].copy()
    q = np.array([0.2, 0.1])
    for k in range(50):
        ctl.step(k * 5e-4, q, np.array([0.3, -0.2]), (k * 5e-4 - 0.3, np.zeros(2), np.zeros(2)))
    assert not np.allclose(ctl.estimates()["theta_hat"], th0)
    ctl.reset()
    np.testing.assert_array_equal(ctl.estimates()["theta_hat"], th0)
    np.testing.assert_array_equal(ctl.estimates()["P"], np.diag(ctl.params()["P0"]))


def _trace_run(ctl, T, t_end=6.0, rate=2000.0):
    """Step ``ctl`` at rest with packets delayed by T(t) (the newest sent at or before t − T(t))."""
    dt = 1.0 / rate
    rows = []
    q = np.array([0.1, 0.2])
    for k in range(int(t_end * rate)):
        t = k * dt
        ks = np.floor((t - T(t)) * rate + 1e-9)
        _, st = ctl.step(t, q, np.zeros(2), (ks * dt, q + 0.05, np.zeros(2)))
        rows.append((t, st, ctl.diagnostics()["delay"], ctl.estimates()["theta_hat"].copy()))
    return rows


def test_guard_trips_beyond_the_certified_delay_and_releases_with_hysteresis(exported):
    ctl = load(exported[2000]["master"])
    par = ctl.params()
    h, tol, frac, dwell = par["h"], par["h_tolerance"], par["release_fraction"], par["dwell"]

    def T(t):  # 0.3 s, up at 0.5 s/s to 1.5 s (above h = 1.2), back down to 0.3 s
        return 0.3 + 0.5 * min(max(t - 1.0, 0.0), 2.4) - 0.5 * min(max(t - 3.4, 0.0), 2.4)

    rows = _trace_run(ctl, T)
    trip = next(t for t, st, d, _ in rows if st & ctl.DELAY_HIGH)
    assert trip == pytest.approx(1.0 + (h + tol - 0.3) / 0.5, abs=2e-3)
    for _t, st, d, _ in rows:
        assert bool(st & ctl.DELAY_HIGH) == (d > h + tol)
        assert not st & ctl.RATE_HIGH  # |dT/dt| = 0.5 < d
    back = next(t for t, st, d, _ in rows if t > trip and d <= frac * (h + tol))
    release = next(t for t, st, _, _ in rows if t > trip and not st & ctl.FALLBACK)
    assert release == pytest.approx(back + dwell, abs=2e-3)
    frozen = [th for t, st, _, th in rows if st & ctl.FALLBACK]
    assert len(frozen) > 1000 and all(np.array_equal(frozen[1], f) for f in frozen[1:])
    assert not np.array_equal(rows[-1][3], frozen[-1])  # adaptation resumed


def test_guard_trips_on_the_delay_rate(exported):
    ctl = load(exported[2000]["master"])
    d_max = ctl.params()["d"]

    def T(t):  # the rate 0.98 > d for 0.25 s, the delay staying far below h
        return 0.1 + 0.98 * min(max(t - 1.0, 0.0), 0.25)

    rows = _trace_run(ctl, T, t_end=2.0)
    rate_bits = [t for t, st, _, _ in rows if st & ctl.RATE_HIGH]
    assert rate_bits and 1.0 < rate_bits[0] < 1.1 and rate_bits[-1] < 1.35
    assert not any(st & ctl.DELAY_HIGH for _, st, _, _ in rows)
    assert not rows[-1][1] & ctl.FALLBACK
    assert d_max < 0.98


def test_sampled_loop_converges_to_the_continuous_loop_at_first_order(exported, sim_a):
    dev = {rate: max_deviation(sampled_loop(SHORT_A, exported[rate]), sim_a) for rate in (2000, 4000, 8000)}
    assert dev[4000] < 1e-4
    # the torque's zero-order hold makes the sampled loop a first-order method: the error halves with the period
    for lo, hi in ((2000, 4000), (4000, 8000)):
        assert 1.7 < dev[lo] / dev[hi] < 2.3, dev


def test_plant_substep_is_converged(exported, sim_a):
    a = sampled_loop(SHORT_A, exported[4000], horizon=0.3)
    b = sampled_loop(SHORT_A, exported[4000], horizon=0.3, substep=2.5e-4 / 4)
    assert max(np.max(np.abs(x - y)) for x, y in zip(a.q, b.q)) < 1e-3 * max_deviation(a, sim_a)


def test_cli_export(tmp_path, capsys):
    from cac_design.cli import main

    assert main(["export", "--scenario", "A", "--side", "slave", "--rate", "500", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "slave" / "libcac_slave.so").is_file() and not (tmp_path / "master").exists()
    assert load(tmp_path / "slave").meta["rate"] == 500.0
    assert main(["export", "--scenario", "A", "--side", "slave", "--out", str(tmp_path)]) == 2
    assert "--force" in capsys.readouterr().err


class _Checked:
    """A controller whose every step compares its λ_min(P) with LAPACK's on the P it reports."""

    def __init__(self, ctl):
        self.ctl, self.p, self.meta, self.worst = ctl, ctl.p, ctl.meta, 0.0

    def reset(self):
        self.ctl.reset()

    def estimates(self):
        return self.ctl.estimates()

    def diagnostics(self):
        return self.ctl.diagnostics()

    def step(self, *args):
        out = self.ctl.step(*args)
        exact = np.linalg.eigvalsh(self.ctl.estimates()["P"])[0]
        self.worst = max(self.worst, abs(self.ctl.diagnostics()["lambda_min_P"] - exact) / exact)
        return out


def test_tracked_lambda_min_matches_lapack_along_a_run(exported):
    """The controller certifies λ_min(P) to a relative 1e-6 (a Rayleigh quotient above it, a Cholesky factorisation
    of P − (1 − 1e-6) ρ I below it): LAPACK agrees along a run."""
    ctls = [_Checked(load(exported[4000][s])) for s in ("master", "slave")]
    res = sampled_loop(SHORT_A, ctls)
    assert max(c.worst for c in ctls) < 1e-6
    # the QL method ran on the refreshes (every 1000 steps) and rarely otherwise
    assert all(res.t.size / 1000 <= c.diagnostics()["full_eig_count"] < res.t.size / 20 for c in ctls)


def test_clustered_smallest_eigenvalues_keep_the_fast_path(exported):
    """A trajectory whose excitation leaves the smallest eigenvalues of P clustered (q = dq, the packet the
    same): after the QL method the tracked eigenvector is refined by shifted solves, so the next steps certify
    λ_min(P) by the fast path again (before that refinement, 467 of these 3000 steps took the QL method)."""
    ctl = load(exported[2000]["slave"])
    n, worst = ctl.n, 0.0
    for k in range(3000):
        t = 1e-3 * k
        q = 0.3 * np.sin(t + np.arange(n))
        ctl.step(t, q, q, (t - 0.3, q, q))
        if k % 50 == 0:
            exact = np.linalg.eigvalsh(ctl.estimates()["P"])[0]
            worst = max(worst, abs(ctl.diagnostics()["lambda_min_P"] - exact) / exact)
    assert worst < 1e-6
    assert ctl.diagnostics()["full_eig_count"] <= 3000 / 1000 + 5  # the refreshes and a few more


def test_sampling_rate_floor_separates_stable_from_unstable_rates(tmp_path):
    """The paper's gains (K = 100, λ_min(M) ≈ 0.028) need ≈ 1.77 kHz on the master: the sampled loop diverges at
    1 kHz and follows the simulation at 2 kHz (the floor is a necessary condition, checked here on both sides)."""
    from cac_design.deploy.export import sampling_rate_floor
    from cac_design.sim.resolve import resolve

    r = resolve(SHORT_A)
    floors = [sampling_rate_floor(mf, 100.0, (0.0, 0.0)) for mf in r.models]
    assert 1000 < max(floors) < 2000
    sc = cd.scenario("A", horizon=0.3)
    for rate, stable in ((1000.0, False), (2000.0, True)):
        res = sampled_loop(sc, export_controller(sc, rate=rate, out=tmp_path / str(rate)))
        assert (np.max(np.abs(res.q[0])) < 0.5) == stable


def test_cmake_builds_the_library_and_the_example(exported, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake not on PATH")
    src = tmp_path / "src"
    shutil.copytree(exported[2000]["slave"], src)
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(src), "-B", str(build)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    out = subprocess.run([str(build / "example_loop")], capture_output=True, text=True, check=True).stdout
    assert "max |q - q_r|" in out


@pytest.mark.slow
@pytest.mark.parametrize("variant,prediction", [("exact", "filtered"), ("printed", "filtered"), ("exact", "ideal")])
def test_other_laws_follow_the_simulation_at_first_order(tmp_path, variant, prediction):
    """The exact z variant and the Remark's filtered prediction error (no acceleration) in the sampled loop, through
    the operator's force (Scenario A to 3 s; the largest deviation follows the force's onset, where 2 kHz is not yet
    in the asymptotic range for the exact variant: 2.2e-4, 1.45e-4, 8.4e-5, 4.5e-5 from 2 to 16 kHz)."""
    sc = cd.scenario("A", horizon=3.0, cac=dataclasses.replace(SHORT_A.cac, variant=variant, prediction=prediction))
    sim = cd.simulate(sc)
    dev = {
        rate: max_deviation(sampled_loop(sc, export_controller(sc, rate=rate, out=tmp_path / str(rate))), sim)
        for rate in (4000.0, 8000.0)
    }
    assert dev[4000.0] < 2e-4 and 1.6 < dev[4000.0] / dev[8000.0] < 2.4, dev
