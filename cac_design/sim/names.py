"""The loop's internal state names (``qm1``, ``Pdm622``) in the paper's symbols, with what to try when one diverges.

A side's state is laid out by :mod:`.controllers` as parts ``q, dq, th, z[, yw, V], Pd, s`` followed by
the side's tag (``m`` master, ``s`` slave) and a 1-based index; P_d is the packed upper triangle
(row-major, i ≤ j) of the data part of P = P_d + s P₀, eq. (update_P).

Examples
--------
>>> print(describe_state("Pdm622", 36))
P_m[28,28] (the master's excitation matrix, eq. (update_P))
>>> print(describe_state("dqs3", 5))
q̇_s^3 (the slave's joint-3 velocity)
"""

from __future__ import annotations

import re

_NAME = re.compile(r"^(dq|th|Pd|yw|q|z|V|s)([ms])(\d+)$")
_SIDE = {"m": "master", "s": "slave"}

#: part -> (symbol template, meaning template, what else to try for this part)
_PARTS = {
    "q": ("q_{t}^{k}", "the {side}'s joint-{k} angle", ""),
    "dq": ("q̇_{t}^{k}", "the {side}'s joint-{k} velocity", ""),
    "th": ("θ̂_{t}[{k}]", "the {side}'s parameter estimate, eq. (updatelaw_m)", "lower Γ, δ or α"),
    "z": ("z_{t}[{k}]", "the {side}'s composite term, eq. (updatelaw_z)", "lower δ or α"),
    "yw": ("W[τ_{t}+F_{t}][{k}]", "the {side}'s filtered torque", "lower the filter pole"),
    "V": ("V_{t}[{k}]", "the {side}'s filtered regressor", "lower the filter pole"),
    "Pd": (
        "P_{t}[{ij}]",
        "the {side}'s excitation matrix, eq. (update_P)",
        "P integrates Y_oᵀY_o, so it is the first to grow when the motion does; raise μ₀",
    ),
    "s": ("s_{t}", "the {side}'s forgetting factor of P₀, eq. (update_P)", "keep λ_min(P₀) ≥ κ₀ so that μ ≥ 0"),
}

#: the first thing to check whatever state diverged
LOOP_HINT = (
    "check the gains and delays with `cac-design lmi --scenario FILE` (lower K or λ, shorter delays), "
    "and that the plant is a physical robot (θ of a batch's --params draw, a hand-set plant.theta)"
)


def _unpack(k: int, p: int) -> tuple[int, int]:
    """1-based (i, j) of the k-th (1-based) entry of a packed upper triangle of a p×p matrix, row-major."""
    idx = k - 1
    for i in range(p):
        row = p - i
        if idx < row:
            return i + 1, i + 1 + idx
        idx -= row
    return 0, 0


def _parse(name: str) -> tuple[str, str, int] | None:
    m = _NAME.match(name)
    return None if m is None else (m.group(1), m.group(2), int(m.group(3)))


def describe_state(name: str, p: int | None = None) -> str:
    """``name`` in the paper's symbols with its meaning (``name`` itself when it is not a loop state).

    Parameters
    ----------
    name
        An internal state name, e.g. ``"qm1"`` or ``"Pdm622"``.
    p
        The side's number of parameters, for the row and column of a P_d entry.
    """
    parsed = _parse(name)
    if parsed is None:
        return name
    part, tag, k = parsed
    sym, meaning, _ = _PARTS[part]
    ij = f"{_unpack(k, p)[0]},{_unpack(k, p)[1]}" if part == "Pd" and p else f"packed {k}"
    return f"{sym.format(t=tag, k=k, ij=ij)} ({meaning.format(side=_SIDE[tag], k=k)})"


def state_hint(name: str) -> str:
    """What to try when state ``name`` diverges (empty when it is not a loop state)."""
    parsed = _parse(name)
    if parsed is None:
        return ""
    extra = _PARTS[parsed[0]][2]
    return f"hint: {LOOP_HINT}" + (f"; {extra}" if extra else "")


__all__ = ["describe_state", "state_hint"]
