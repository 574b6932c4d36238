"""A control engineer's first session: a custom 3-link teleoperator, its stability certificate, its delay margin,
and a simulation — in about 30 lines of cac-design.

Run:  python examples/three_link_teleoperator.py [OUT_DIR]   (writes OUT_DIR/three_link.png and prints a summary)
"""

import sys
from pathlib import Path

import cac_design as cd


def main(out: Path) -> dict:
    # 1. Two robots described in code: a light master and a 1.5x heavier slave of the same kinematics.
    def arm(name, scale):
        return cd.RobotSpec(
            name=name,
            links=(
                cd.LinkSpec(length=0.40, mass=1.2 * scale, com=0.20, inertia=0.016 * scale),
                cd.LinkSpec(length=0.30, mass=0.8 * scale, com=0.15, inertia=0.006 * scale),
                cd.LinkSpec(length=0.20, mass=0.5 * scale, com=0.10, inertia=0.002 * scale),
            ),
        )

    master, slave = arm("arm3-master", 1.0), arm("arm3-slave", 1.5)
    mm = cd.build_model(master)  # derived once (SymPy), then cached: M, C, G, J, regressors, certified bounds
    print(f"{mm.name}: {mm.dof} joints, {mm.n_params} base parameters, rho^M = {mm.rho_max:.4f}")

    # 2. The paper's Scenario A (delays, operator pulse, gains) with these robots; initial state sized from them.
    sc = cd.scenario("A", master=master, slave=slave, initial=cd.Scenario().initial)

    # 3. Is the design certified for the scenario's delays (Proposition: an operator force acts)?
    x = cd.lmi_inputs(sc)
    lmi = cd.check_lmi(x)
    margin = cd.delay_margin(x, ratio=x.h_s / x.h_m)
    print(
        f"LMI {x.form.matrix} at h = ({x.h_m:.2f}, {x.h_s:.2f}) s: {lmi.status.value}, margin {lmi.margin:.4f}; "
        f"largest h_m at this ratio: {margin.h_max:.3f} s"
    )

    # 4. Simulate the delayed loop and look at it.
    run = cd.simulate(sc)
    s = run.summary
    print(
        f"simulation: {s['status']}, {s['integrator']['steps']} steps in {s['timing']['integration_s']:.2f} s; "
        f"final max |q_m - q_s| = {max(abs(v) for v in s['final']['q_error']):.2e} rad"
    )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.5, 4.5), sharex=True)
    for i in range(1, 4):
        a1.plot(run.t, run.column(f"qm{i}"), label=f"$q_{{m{i}}}$")
        a1.plot(run.t, run.column(f"qs{i}"), "--", label=f"$q_{{s{i}}}$")
    a1.set_ylabel("joint angle (rad)")
    a1.legend(ncol=3, fontsize=7)
    a2.plot(run.t, run.column("lminPm"), label=r"$\lambda_{min}(P_m)$")
    a2.plot(run.t, run.column("lminPs"), label=r"$\lambda_{min}(P_s)$")
    a2.set_yscale("log")
    a2.set_xlabel("time (s)")
    a2.set_ylabel("excitation")
    a2.legend(fontsize=7)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "three_link.png", dpi=110, bbox_inches="tight")
    return {"lmi": lmi, "margin": margin, "run": run}


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "example-out"))
