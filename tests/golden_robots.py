"""The robots whose derivations are stored as golden files (tests/golden/<name>.json)."""

from __future__ import annotations

from cac_design.spec import PRESETS, LinkSpec, RobotSpec

QUANTITIES = ("M", "C", "G", "fk", "J", "Yo", "Y", "Y_Mdq", "Y_CtG")

ROBOTS = {
    "paper-master": PRESETS["paper-master"],
    "paper-slave": PRESETS["paper-slave"],
    "arm3-distributed": RobotSpec(
        name="arm3-distributed",
        links=(
            LinkSpec(length=0.4, mass=1.2, com=0.2, inertia=0.01),
            LinkSpec(length=0.3, mass=0.8),
            LinkSpec(length=0.2, mass=0.3, com=0.1, inertia=0.001),
        ),
    ),
}
