"""Code generation: SymPy == CasADi SX == compiled C at random states, and the on-disk cache."""

from __future__ import annotations

import multiprocessing as mp
import os

import numpy as np
import pytest
import sympy as sp

from cac_design.codegen import build_model, cache_key
from cac_design.codegen.generate import compiler
from cac_design.spec import PRESETS, LinkSpec, RobotSpec

ARM3 = RobotSpec(
    name="arm3",
    links=(
        LinkSpec(length=0.4, mass=1.2, com=0.2, inertia=0.01),
        LinkSpec(length=0.3, mass=0.8),
        LinkSpec(length=0.2, mass=0.3, com=0.1, inertia=0.001),
    ),
)


def _sympy_reference(model):
    args = model.q + model.dq + model.ddq + model.a + model.b
    return {
        name: sp.lambdify(args, model.numeric(getattr(model, name)), "numpy")
        for name in ("M", "C", "G", "fk", "J", "Yo", "Y", "Y_Mdq", "Y_CtG")
    }


def _call(mf, name, q, dq, ddq, a, b):
    f = getattr(mf, name)
    pool = {"q": q, "dq": dq, "ddq": ddq, "a": a, "b": b}
    return np.array(f(*[pool[f.name_in(i)] for i in range(f.n_in())]), dtype=float)


def _rel(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


@pytest.mark.parametrize("spec", [PRESETS["paper-master"], ARM3], ids=["paper-master", "arm3"])
@pytest.mark.parametrize("backend", ["sx", pytest.param("compiled", marks=pytest.mark.needs_compiler)])
def test_backends_agree_with_sympy(spec, backend, tmp_path):
    if backend == "compiled" and compiler() is None:
        pytest.skip("no C compiler on PATH")
    from cac_design.symbolic.model import derive

    model = derive(spec)
    ref = _sympy_reference(model)
    mf = build_model(spec, backend=backend, cache_dir=tmp_path)
    assert mf.backend == backend and mf.dof == spec.dof
    np.testing.assert_allclose(mf.theta, model.theta_values, rtol=1e-15)
    rng = np.random.default_rng(11)
    n = spec.dof
    for _ in range(20):
        q, dq, ddq, a, b = (rng.uniform(-np.pi, np.pi, n) for _ in range(5))
        for name, f in ref.items():
            expected = np.array(f(*q, *dq, *ddq, *a, *b), dtype=float).reshape(_call(mf, name, q, dq, ddq, a, b).shape)
            assert _rel(_call(mf, name, q, dq, ddq, a, b), expected) < 1e-12, name


def test_cache_hit_does_not_rebuild(tmp_path):
    mf1 = build_model("paper-slave", cache_dir=tmp_path)
    entry = tmp_path / "models" / mf1.cache_key
    stamp = (entry / "model.json").stat().st_mtime_ns
    mf2 = build_model("paper-slave", cache_dir=tmp_path)
    assert (entry / "model.json").stat().st_mtime_ns == stamp
    assert mf2.cache_key == mf1.cache_key and mf2.rho_max == mf1.rho_max
    assert sorted(p.name for p in (tmp_path / "models").iterdir()) == [mf1.cache_key]  # no temp debris


def test_cache_key_follows_content():
    m = PRESETS["paper-master"]
    assert cache_key(m, "sx") == cache_key(RobotSpec(**{f: getattr(m, f) for f in m.__dataclass_fields__}), "sx")
    assert cache_key(m, "sx") != cache_key(m, "compiled")
    heavier = RobotSpec(
        name=m.name, links=(LinkSpec(length=0.5, mass=1.6), m.links[1]), parameterization=m.parameterization
    )
    assert cache_key(m, "sx") != cache_key(heavier, "sx")


def _build_in_child(path, q):
    mf = build_model("paper-master", cache_dir=path)
    q.put((mf.cache_key, float(np.array(mf.M([0.1, 0.2]))[0, 0])))


def test_concurrent_builds_do_not_corrupt_the_cache(tmp_path):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    procs = [ctx.Process(target=_build_in_child, args=(str(tmp_path), q)) for _ in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    results = [q.get(timeout=5) for _ in procs]
    assert results[0] == results[1]
    entries = list((tmp_path / "models").iterdir())
    assert len(entries) == 1 and not entries[0].name.startswith(".")
    assert build_model("paper-master", cache_dir=tmp_path).cache_key == results[0][0]


def test_cache_location_from_environment(tmp_path, monkeypatch):
    from cac_design.codegen import cache_root

    monkeypatch.setenv("CAC_DESIGN_CACHE", str(tmp_path / "envcache"))
    assert cache_root() == tmp_path / "envcache"
    assert cache_root(tmp_path / "explicit") == tmp_path / "explicit"
    monkeypatch.delenv("CAC_DESIGN_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_root() == tmp_path / "xdg" / "cac-design"
    assert os.getcwd() not in str(cache_root())


def test_corrupt_cache_entry_is_rebuilt(tmp_path):
    mf = build_model("paper-master", cache_dir=tmp_path)
    entry = tmp_path / "models" / mf.cache_key
    (entry / "M.casadi").write_text("not a casadi function")
    again = build_model("paper-master", cache_dir=tmp_path)
    np.testing.assert_allclose(np.array(again.M([0.1, 0.2])), np.array(mf.M([0.1, 0.2])), rtol=1e-15)
    assert sorted(p.name for p in (tmp_path / "models").iterdir()) == [mf.cache_key]


def test_planar_extras_joint_origins_geometric_jacobian_inverse_dynamics(tmp_path):
    mf = build_model("paper-master", cache_dir=tmp_path)
    q, dq, ddq = np.array([0.3, -0.7]), np.array([0.2, 0.5]), np.array([-1.0, 0.4])
    pts = np.array(mf.fk_links(q))
    assert pts.shape == (2, 3)
    np.testing.assert_allclose(pts[:, 0], [0, 0])
    np.testing.assert_allclose(pts[:, 1], 0.5 * np.array([np.cos(0.3), np.sin(0.3)]), atol=1e-15)
    np.testing.assert_allclose(pts[:, 2], np.array(mf.fk(q)).ravel(), atol=1e-15)
    J6 = np.array(mf.J6(q))
    np.testing.assert_allclose(J6[:2], np.array(mf.J(q)))
    np.testing.assert_allclose(J6[2:5], 0) and np.testing.assert_allclose(J6[5], [1, 1])
    tau = np.array(mf.M(q)) @ ddq + np.array(mf.C(q, dq)) @ dq + np.array(mf.G(q)).ravel()
    np.testing.assert_allclose(np.array(mf.ID(q, dq, ddq)).ravel(), tau, rtol=1e-14)
    np.testing.assert_allclose(np.array(mf.Yo(q, dq, ddq)) @ mf.theta, tau, rtol=1e-12)


@pytest.mark.needs_compiler
def test_spatial_compiled_code_equals_the_sx_graphs(tmp_path):
    import casadi as ca

    from cac_design.codegen.generate import casadi_functions, compile_library
    from cac_design.symbolic.model import derive

    if compiler() is None:
        pytest.skip("no C compiler on PATH")
    funcs = casadi_functions(derive("panda"))
    so = compile_library(funcs, tmp_path, "libpanda")
    rng = np.random.default_rng(5)
    for name, f in funcs.items():
        ext = ca.external(name, str(so))
        for _ in range(5):
            args = [rng.uniform(-2, 2, f.size1_in(i)) for i in range(f.n_in())]
            np.testing.assert_allclose(np.array(ext(*args)), np.array(f(*args)), rtol=1e-13, atol=1e-14, err_msg=name)


def test_spatial_cache_entry_round_trip(tmp_path):
    mf = build_model("scara", cache_dir=tmp_path)
    again = build_model("scara", cache_dir=tmp_path)
    assert (
        mf.cache_key == again.cache_key and again.J6 is not None and again.fk_links is not None and again.ID is not None
    )
    assert again.joint_names == ("shoulder", "elbow", "quill", "roll") and again.task_dim == 3
    assert np.isinf(again.joint_limits[3]).all() and again.joint_limits[2].tolist() == [0.0, 0.2]
    assert again.meta["kind"] == "spatial" and again.meta["identities_hold"]
    q, dq, ddq = np.array([0.1, -0.4, 0.05, 2.0]), np.array([0.3, 0.1, -0.2, 1.0]), np.array([1.0, -1.0, 0.5, 0.2])
    np.testing.assert_allclose(
        np.array(again.Yo(q, dq, ddq)) @ again.theta, np.array(again.ID(q, dq, ddq)).ravel(), rtol=1e-12
    )
    assert np.array(again.fk_links(q)).shape == (3, 5) and np.array(again.J6(q)).shape == (6, 4)
