"""Where the links are: joint positions of a robot for drawing (planar chains from the spec's link lengths).

The drawing code (figures, :mod:`.animation`) needs, per frame, the positions of the base, every
joint and the tip: an array ``(w, n + 1)`` (w = 2 planar, 3 spatial).  :func:`link_positions_function`
gives a function ``q (F, n) → (F, w, n + 1)`` for a robot; planar chains are computed from the
link lengths of the robot spec (joint angles from the x axis, each relative to the previous link,
as in :mod:`cac_design.symbolic.chain`).  A spatial arm plugs in its own function with the same
signature (e.g. from its forward kinematics per joint).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..errors import InputError

LinkPositions = Callable[[np.ndarray], np.ndarray]


def planar_link_positions(lengths: Sequence[float], q: np.ndarray) -> np.ndarray:
    """Base, joints and tip of a planar chain: ``q`` (F, n) → (F, 2, n + 1), base at the origin."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    lens = np.asarray(lengths, dtype=float)
    if q.shape[1] != lens.size:
        raise InputError("q", q.shape, f"needs {lens.size} joint angles per row")
    phi = np.cumsum(q, axis=1)  # absolute link angles
    seg = np.stack([lens * np.cos(phi), lens * np.sin(phi)], axis=1)  # (F, 2, n)
    out = np.zeros((q.shape[0], 2, lens.size + 1))
    out[:, :, 1:] = np.cumsum(seg, axis=2)
    return out


def planar_jacobian(lengths: Sequence[float], q: np.ndarray) -> np.ndarray:
    """Tip position Jacobian of a planar chain: ``q`` (F, n) → (F, 2, n)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    lens = np.asarray(lengths, dtype=float)
    phi = np.cumsum(q, axis=1)
    dx = -lens * np.sin(phi)
    dy = lens * np.cos(phi)
    # column j: sum over links k >= j
    jx = np.cumsum(dx[:, ::-1], axis=1)[:, ::-1]
    jy = np.cumsum(dy[:, ::-1], axis=1)[:, ::-1]
    return np.stack([jx, jy], axis=1)


def robot_lengths(robot) -> tuple[float, ...]:
    """Link lengths of a planar robot (a preset name, spec file or :class:`~cac_design.spec.RobotSpec`)."""
    from ..spec.robot import RobotSpec, load_robot

    spec = load_robot(robot)
    if not isinstance(spec, RobotSpec):  # a spatial arm (URDF, DH): RobotSpec is the planar chain
        raise InputError("robot", spec.name, "is not a planar chain: pass link_positions= (a function q -> positions)")
    return tuple(float(link.length) for link in spec.links)


def link_positions_function(robot) -> LinkPositions:
    """``q (F, n) → (F, w, n + 1)`` for ``robot`` (planar chains from their link lengths, others from their model)."""
    try:
        lengths = robot_lengths(robot)
    except InputError:
        return model_kinematics(robot)[0]
    return lambda q: planar_link_positions(lengths, q)


def model_kinematics(robot) -> tuple[LinkPositions, Callable[[np.ndarray], np.ndarray]]:
    """Joint positions ``q (F, n) → (F, w, n + 1)`` and the tip Jacobian ``q → (F, w, n)`` of any robot, from its
    model's ``fk_links`` and ``J`` (evaluated for all frames at once with CasADi's ``map``).

    ``robot``: a built-in name, a spec or URDF file, a :class:`~cac_design.spec.robot.RobotSpec`, or a robot
    table as a scenario's summary holds it.
    """
    from ..codegen import build_model

    if isinstance(robot, dict):
        from ..spec.robot import spec_from_dict

        robot = spec_from_dict(robot, source="robot")
    mf = build_model(robot)
    n, w = mf.dof, mf.task_dim

    def batch(fun, q, cols):
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.asarray(fun.map(q.shape[0])(q.T))  # (w, cols * F)
        return out.reshape(w, q.shape[0], cols).transpose(1, 0, 2) if out.ndim == 2 else out

    return (lambda q: batch(mf.fk_links, q, n + 1)), (lambda q: batch(mf.J, q, n))


def tip_force_scalar(jac: np.ndarray, direction: np.ndarray, joint_torque: np.ndarray) -> np.ndarray:
    """Magnitude f of a tip force F = f·d from the joint torques τ = Jᵀ F it produces (least squares).

    ``jac`` (F, w, n), ``direction`` (w,), ``joint_torque`` (F, n) → f (F,); 0 where Jᵀd vanishes.
    """
    g = np.einsum("fwn,w->fn", jac, np.asarray(direction, dtype=float))  # Jᵀ d, (F, n)
    nn = np.einsum("fn,fn->f", g, g)
    num = np.einsum("fn,fn->f", g, joint_torque)
    return np.where(nn > 1e-12, num / np.where(nn > 1e-12, nn, 1.0), 0.0)
