"""Kinematic chains: symbols, link kinematics and the energies they define.

A chain turns a :class:`~cac_design.spec.RobotSpec` into SymPy objects: generalized
coordinates, physical-parameter symbols (in spec order), the kinetic-energy matrix M(q),
the potential energy V(q) and the end-effector position.  The derivation in
:mod:`.dynamics` only uses this protocol, so a spatial (Denavit–Hartenberg / URDF) chain is
a new class here, not a change there.

Planar chain, absolute link angles φ_k = q_1 + … + q_k.  The centre of mass of link k is
p_k = Σ_{j<k} l_j e(φ_j) + c_k e(φ_k) with e(φ) = (cos φ, sin φ), so its speed is
|ṗ_k|² = Σ_{a,b≤k} r_a r_b cos(φ_a − φ_b) φ̇_a φ̇_b (r_j = l_j for j < k, r_k = c_k) and the
kinetic energy T = ½ q̇ᵀ M(q) q̇ with

    M(q) = Σ_k [ m_k Σ_{a,b≤k} r_a r_b cos(φ_a − φ_b) S_aᵀ S_b + I_k S_kᵀ S_k ],

S_a = (1, …, 1, 0, …, 0) (a ones) the row with φ̇_a = S_a q̇.  Writing cos(φ_a − φ_b) as
cos(q_{a+1} + … + q_b) directly keeps M exact without trigonometric simplification.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..spec.robot import RobotSpec


@dataclass(frozen=True)
class ChainSymbols:
    """The symbols of one robot, in spec order."""

    q: tuple[sp.Symbol, ...]
    dq: tuple[sp.Symbol, ...]
    ddq: tuple[sp.Symbol, ...]
    g: sp.Symbol
    params: tuple[sp.Symbol, ...]  # physical parameters, link by link: m, l, [c, I]
    values: dict  # symbol -> numeric value (physical parameters and g)
    meaning: dict  # symbol name -> physical meaning


def chain_symbols(spec: RobotSpec) -> ChainSymbols:
    n = spec.dof
    q = sp.symbols(f"q1:{n + 1}", real=True)
    dq = sp.symbols(f"dq1:{n + 1}", real=True)
    ddq = sp.symbols(f"ddq1:{n + 1}", real=True)
    g = sp.Symbol("g", positive=True)
    params, values, meaning = [], {g: sp.Float(spec.gravity)}, {"g": "gravity magnitude [m/s^2]"}
    for k, link in enumerate(spec.links, start=1):
        m = sp.Symbol(f"m{k}", positive=True)
        l = sp.Symbol(f"l{k}", positive=True)
        params += [m, l]
        values[m], values[l] = link.mass, link.length
        meaning[m.name] = f"mass of link {k} [kg]"
        meaning[l.name] = f"length of link {k} [m]"
        if not link.is_point_mass:
            c = sp.Symbol(f"c{k}", positive=True)
            inertia = sp.Symbol(f"I{k}", nonnegative=True)
            params += [c, inertia]
            values[c] = link.length if link.com is None else link.com
            values[inertia] = link.inertia
            meaning[c.name] = f"distance joint {k} -> centre of mass of link {k} [m]"
            meaning[inertia.name] = f"inertia of link {k} about its centre of mass [kg m^2]"
    values = {s: sp.nsimplify(v, rational=True) if s is not g else sp.Float(v) for s, v in values.items()}
    return ChainSymbols(q=q, dq=dq, ddq=ddq, g=g, params=tuple(params), values=values, meaning=meaning)


class PlanarChain:
    """Planar serial chain of revolute joints (joint axes along the plane normal)."""

    task_dim = 2
    task_labels = ("x", "y")

    def __init__(self, spec: RobotSpec):
        self.spec = spec
        self.sym = chain_symbols(spec)
        s = self.sym
        n = spec.dof
        names = {p.name: p for p in s.params}
        self._l = [names[f"l{k}"] for k in range(1, n + 1)]
        self._m = [names[f"m{k}"] for k in range(1, n + 1)]
        self._c = [names.get(f"c{k}", names[f"l{k}"]) for k in range(1, n + 1)]
        self._I = [names.get(f"I{k}", sp.Integer(0)) for k in range(1, n + 1)]

    # angle between absolute link directions a < b (0-based): q_{a+2} + ... + q_{b+1}
    def _rel(self, a: int, b: int) -> sp.Expr:
        return sp.Add(*self.sym.q[min(a, b) + 1 : max(a, b) + 1])

    def _phi(self, k: int) -> sp.Expr:
        return sp.Add(*self.sym.q[: k + 1])

    def mass_matrix(self) -> sp.Matrix:
        """M(q) from the kinetic energy (module docstring); property P1."""
        n = self.spec.dof
        M = sp.zeros(n, n)
        for k in range(n):
            r = [self._l[j] for j in range(k)] + [self._c[k]]
            for a in range(k + 1):
                for b in range(k + 1):
                    w = self._m[k] * r[a] * r[b] * sp.cos(self._rel(a, b))
                    # S_a^T S_b adds w to every (i, j) with i <= a, j <= b
                    for i in range(a + 1):
                        for j in range(b + 1):
                            M[i, j] += w
            for i in range(k + 1):
                for j in range(k + 1):
                    M[i, j] += self._I[k]
        return M.applyfunc(sp.expand)

    def com_positions(self) -> list[sp.Matrix]:
        out = []
        for k in range(self.spec.dof):
            p = sp.zeros(2, 1)
            for j in range(k):
                p += self._l[j] * sp.Matrix([sp.cos(self._phi(j)), sp.sin(self._phi(j))])
            p += self._c[k] * sp.Matrix([sp.cos(self._phi(k)), sp.sin(self._phi(k))])
            out.append(p)
        return out

    def potential(self) -> sp.Expr:
        """V(q) = Σ m_k g ⟨−ĝ, p_k⟩ with ĝ the unit gravity direction."""
        gd = sp.Matrix([sp.nsimplify(v, rational=True) for v in self.spec.gravity_direction])
        V = sp.Integer(0)
        for m, p in zip(self._m, self.com_positions()):
            V += -m * self.sym.g * (gd.T * p)[0, 0]
        return sp.expand(V)

    def end_effector(self) -> sp.Matrix:
        p = sp.zeros(2, 1)
        for j in range(self.spec.dof):
            p += self._l[j] * sp.Matrix([sp.cos(self._phi(j)), sp.sin(self._phi(j))])
        return p


def make_chain(spec: RobotSpec) -> PlanarChain:
    """The chain class for ``spec.kind`` (only ``"planar"`` today)."""
    if spec.kind == "planar":
        return PlanarChain(spec)
    raise NotImplementedError(spec.kind)  # RobotSpec validation forbids other kinds today
