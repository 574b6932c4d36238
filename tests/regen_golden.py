"""Regenerate the symbolic golden files: ``python tests/regen_golden.py``.

Each file stores the derived quantities as ``srepr`` (canonical SymPy trees).  The script
reports, per quantity, whether the new derivation is *symbolically* equal to the stored one,
so a change of printing or term order shows as "same" and a real change as "CHANGED";
``git diff tests/golden`` then shows the text.  The paper robots' files are written only if they agree
with the independent source, the paper's printed model with its errata applied (``golden_paper.py``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))

from golden_robots import QUANTITIES, ROBOTS  # noqa: E402
from test_golden import PAPER_ROBOTS, paper_mismatches  # noqa: E402

from cac_design.symbolic.model import derive  # noqa: E402

HERE = Path(__file__).resolve().parent / "golden"


def snapshot(model) -> dict:
    out = {name: sp.srepr(getattr(model, name)) for name in QUANTITIES}
    out["theta"] = sp.srepr(sp.Matrix(model.theta))
    out["theta_names"] = list(model.theta_names)
    return out


def main() -> int:
    HERE.mkdir(exist_ok=True)
    refused = []
    for name, spec in ROBOTS.items():
        path = HERE / f"{name}.json"
        new = snapshot(derive(spec))
        if name in PAPER_ROBOTS:
            bad = paper_mismatches(new)
            if bad:
                print(f"{name}: NOT written, disagrees with the paper's printed model (errata applied): {bad}")
                refused.append(name)
                continue
        if path.exists():
            old = json.loads(path.read_text())
            for key in new:
                if key == "theta_names":
                    status = "same" if old.get(key) == new[key] else "CHANGED"
                else:
                    if key not in old:
                        status = "NEW"
                    else:
                        a, b = sp.sympify(old[key]), sp.sympify(new[key])
                        same = a.shape == b.shape and (a - b).applyfunc(sp.expand) == sp.zeros(*a.shape)
                        status = "same" if same else "CHANGED"
                print(f"{name}.{key}: {status}")
        path.write_text(json.dumps(new, indent=1, sort_keys=True) + "\n")
    return 1 if refused else 0


if __name__ == "__main__":
    sys.exit(main())
