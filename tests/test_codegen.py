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

ARM3 = RobotSpec(name="arm3", links=(LinkSpec(length=0.4, mass=1.2, com=0.2, inertia=0.01),
                                     LinkSpec(length=0.3, mass=0.8),
                                         LinkSpec(length=0.2, mass=0.3, com=0.1, inertia=0.001)))


def _sympy_reference(model):
    args = model.q + model.dq + model.ddq + model.a + model.b
    return {name: sp.lambdify(args, model.numeric(getattr(model, name)), "numpy")
            for name in ("M", "C", "G", "fk", "J", "Yo", "Y", "Y_Mdq", "Y_CtG")}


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
    heavier = RobotSpec(name=m.name, links=(LinkSpec(length=0.5, mass=1.6), m.links[1]),
                        parameterization=m.parameterization)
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
