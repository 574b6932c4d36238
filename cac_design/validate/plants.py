"""Two plants for the same loop: the MuJoCo pair, and the toolkit's own model with its spring wall.

Both advance the master and the slave over one control period in ``substeps`` steps of the same
length, with the control torques held (zero-order hold) and the operator's generalized force
J_m(q)ᵀF_h evaluated at the start of each step and held over it.  MuJoCo integrates with its
``integrator`` (RK4 by default: classical Runge–Kutta on (qpos, qvel), constraint forces at each
stage); :class:`ModelPlant` with classical RK4 on M q̈ + C q̇ + G + D = τ + J_mᵀF_h (master),
M q̈ + C q̇ + G + D = τ + J_sᵀF_e (slave), F_e = −k max(nᵀfk − c, 0) n, the simulator's wall.  In free
motion the two therefore integrate the same equations by the same method: what differs is MuJoCo's
own dynamics (the cross-check of M, C, G) and rounding.
"""

from __future__ import annotations

import numpy as np


class MujocoPlant:
    """The pair in MuJoCo (:func:`~.mjcf.pair_xml`): master joints first, then the slave's."""

    name = "mujoco"
    failed = ""

    def __init__(self, model, n: int, w: int, substeps: int, wall_normal=None, wall_position: float = 0.0):
        import mujoco

        self._mj = mujoco
        self.model, self.data = model, mujoco.MjData(model)
        self.n, self.w, self.substeps = n, w, substeps
        self.h = float(model.opt.timestep)
        self._site_m = model.site("m_tip").id
        self._site_s = model.site("s_tip").id
        self._tipgeom = model.geom("s_tipgeom").id
        self._base_s = np.array(model.body("s_base").pos, float)
        self._jacp = np.zeros((3, model.nv))
        self._normal = None if wall_normal is None else np.asarray(wall_normal, float)
        self._wall_position = float(wall_position)

    def set_state(self, qm, qs) -> None:
        d = self.data
        d.qpos[:] = np.r_[qm, qs]
        d.qvel[:] = 0.0
        d.time = 0.0
        self._mj.mj_forward(self.model, d)

    def state(self):
        d, n = self.data, self.n
        return d.qpos[:n].copy(), d.qvel[:n].copy(), d.qpos[n:].copy(), d.qvel[n:].copy()

    def _jac_tip_master(self, current: bool = False) -> np.ndarray:
        """The master tip's Jacobian (w × n); ``current``: the kinematics are already at the state (mj_forward)."""
        if not current:
            self._mj.mj_kinematics(self.model, self.data)
            self._mj.mj_comPos(self.model, self.data)
        self._mj.mj_jacSite(self.model, self.data, self._jacp, None, self._site_m)
        return self._jacp[: self.w, : self.n]

    def advance(self, t: float, tau_m, tau_s, force) -> None:
        """One control period from t: ``force(t)`` is the operator's Cartesian force (w) at the master's tip."""
        d, n, mj = self.data, self.n, self._mj
        said: list[str] = []
        previous = mj.get_mju_user_warning()
        # MuJoCo's own warnings come here instead of its default handler, which prints them and appends them to
        # MUJOCO_LOG.TXT in the working directory: the run's report says what went wrong, the user's folder stays
        mj.set_mju_user_warning(said.append)
        try:
            for k in range(self.substeps):
                fh = force(t + k * self.h)
                d.qfrc_applied[:n] = tau_m + self._jac_tip_master(current=k == 0).T @ fh
                d.qfrc_applied[n:] = tau_s
                mj.mj_step(self.model, d)
                if d.warning[mj.mjtWarning.mjWARN_BADQACC].number > 0:  # MuJoCo resets such a state: stop
                    detail = f" ({said[-1].strip()})" if said else ""
                    self.failed = f"MuJoCo: unstable (bad qacc) at t = {t + k * self.h:.6g} s{detail}"
                    return
            mj.mj_forward(self.model, d)
        finally:
            mj.set_mju_user_warning(previous)

    def external(self, fh) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """(J_mᵀF_h, J_sᵀF_e, F_e, depth, gap) at the current state, with MuJoCo's own tip Jacobians."""
        fe, depth, gap = self.contact()
        jm = self._jac_tip_master(current=True).copy()
        self._mj.mj_jacSite(self.model, self.data, self._jacp, None, self._site_s)
        js = self._jacp[: self.w, self.n :]
        return jm.T @ fh, js.T @ fe, fe, depth, gap

    def contact(self) -> tuple[np.ndarray, float, float]:
        """(Cartesian force on the slave's tip (w), MuJoCo's penetration depth ≥ 0, the tip's gap nᵀp − c)."""
        mj, m, d = self._mj, self.model, self.data
        f = np.zeros(3)
        depth = 0.0
        buf = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if self._tipgeom not in (c.geom1, c.geom2):
                continue
            mj.mj_contactForce(m, d, i, buf)
            frame = np.asarray(c.frame, float).reshape(3, 3)
            fw = frame.T @ buf[:3]  # force of geom1 on geom2, world frame
            f += fw if c.geom2 == self._tipgeom else -fw
            depth = max(depth, -float(c.dist))
        p = (np.asarray(d.site_xpos[self._site_s], float) - self._base_s)[: self.w]
        gap = float(self._normal @ p - self._wall_position) if self._normal is not None else float("nan")
        return f[: self.w], depth, gap


def _rk4_function(mf, substeps: int):
    """CasADi Function (q, q̇, τ, F (w×substeps), n, c, k, h) → (q, q̇) after ``substeps`` RK4 steps of h.

    Step j holds τ + J(q_j)ᵀF[:, j] (q_j its start) and applies the spring wall (n, c, k) at every stage.
    """
    import casadi as ca

    n = mf.dof
    q, dq, tau = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("tau", n)
    nrm, c, k = ca.SX.sym("n", mf.task_dim), ca.SX.sym("c"), ca.SX.sym("k")
    bias = mf.ID(q, dq, ca.SX.zeros(n)) if mf.ID is not None else ca.mtimes(mf.C(q, dq), dq) + mf.G(q)
    gap = ca.dot(nrm, mf.fk(q)) - c
    fe = -k * ca.fmax(gap, 0) * nrm
    ddq = ca.solve(mf.M(q), tau + ca.mtimes(mf.J(q).T, fe) - bias)
    f = ca.Function("f", [q, dq, tau, nrm, c, k], [dq, ddq])
    h = ca.SX.sym("h")
    F = ca.SX.sym("F", mf.task_dim, substeps)
    x, v = q, dq
    for j in range(substeps):
        tj = tau + ca.mtimes(mf.J(x).T, F[:, j])
        k1 = f(x, v, tj, nrm, c, k)
        k2 = f(x + h / 2 * k1[0], v + h / 2 * k1[1], tj, nrm, c, k)
        k3 = f(x + h / 2 * k2[0], v + h / 2 * k2[1], tj, nrm, c, k)
        k4 = f(x + h * k3[0], v + h * k3[1], tj, nrm, c, k)
        x = x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return ca.Function("rk4", [q, dq, tau, F, nrm, c, k, h], [x, v])


class ModelPlant:
    """The toolkit's model of both arms (``ModelFunctions``) with the simulator's spring wall, integrated by RK4.

    The operator force is applied as MuJoCo's is: J_mᵀF_h at the start of each step, held over it, so
    that one step of either plant is one RK4 step over the same held forces.
    """

    name = "model"
    failed = ""

    def __init__(self, mm, ms, *, h: float, substeps: int, wall_normal, wall_position: float, wall_stiffness: float):
        self.mm, self.ms, self.h, self.substeps = mm, ms, float(h), substeps
        self.n, self.w = mm.dof, mm.task_dim
        self._step_m = _rk4_function(mm, substeps)
        self._step_s = _rk4_function(ms, substeps)
        self._zero = np.zeros((self.w, substeps))
        self._n = np.asarray(wall_normal, float)
        self._c, self._k = float(wall_position), float(wall_stiffness)

    def set_state(self, qm, qs) -> None:
        self._x = [np.array(qm, float), np.zeros(self.n), np.array(qs, float), np.zeros(self.n)]

    def state(self):
        return tuple(v.copy() for v in self._x)

    def advance(self, t: float, tau_m, tau_s, force) -> None:
        qm, dqm, qs, dqs = self._x
        fh = np.column_stack([force(t + j * self.h) for j in range(self.substeps)])
        qm, dqm = (np.asarray(v, float).ravel() for v in self._step_m(qm, dqm, tau_m, fh, self._n, 0.0, 0.0, self.h))
        qs, dqs = (
            np.asarray(v, float).ravel()
            for v in self._step_s(qs, dqs, tau_s, self._zero, self._n, self._c, self._k, self.h)
        )
        self._x = [qm, dqm, qs, dqs]

    def external(self, fh) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """(J_mᵀF_h, J_sᵀF_e, F_e, penetration, gap) at the current state (the model's Jacobians)."""
        fe, pen, gap = self.contact()
        jm = np.asarray(self.mm.J(self._x[0]), float)
        js = np.asarray(self.ms.J(self._x[2]), float)
        return jm.T @ fh, js.T @ fe, fe, pen, gap

    def contact(self) -> tuple[np.ndarray, float, float]:
        qs = self._x[2]
        gap = float(self._n @ np.asarray(self.ms.fk(qs), float).ravel() - self._c)
        pen = max(gap, 0.0)
        return -self._k * pen * self._n, pen, gap
