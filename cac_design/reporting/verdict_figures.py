"""Figures of the reproduction's judgement: verdict maps of the sensitivity study, the convergence of Δ_J, and
the excitation diagnostics, drawn from the ``results`` dict (and run arrays) in the shared style."""

from __future__ import annotations

import numpy as np

from .style import COLORS, VARIANT_LINESTYLES, axis_label, new_figure

#: colour of each verdict in a map (Okabe–Ito: colour-blind safe)
VERDICT_COLORS = {
    "reproduced": "#009E73",
    "partial": "#E69F00",
    "not reproduced": "#D55E00",
    "not evaluated": "#BBBBBB",
}
#: short panel titles of the claims
SHORT = {
    "sync_10s": "A: sync around 10 s",
    "master_A": "A: master converges after 2 s",
    "slave_A": "A: slave converges",
    "filtered": "A: filtered e_w, master converges",
    "baseline_no_conv": "A: baseline does not converge",
    "slave_better": "slave estimates better than baseline",
    "contact_release": "B: contact while pushing, release",
    "master_B": "B: master converges quickly",
    "baseline_no_wall": "B: baseline (F_h) misses the wall",
    "baseline_10_wall": "B: baseline (10 F_h) reaches the wall",
    "table_A": "Table A: position tracking better",
    "table_B": "Table B: position and force better (R)",
    "theorem": "Theorem 1: both sides converge",
    "table_A_grid": "Table A, 1 ms grid",
    "table_B_grid": "Table B, 1 ms grid",
}
_T = axis_label("$t$", "s")


def _mathtext(text: str) -> str:
    from .prose import to_mathtext

    return to_mathtext(text)


def verdict_map(axis: dict, rows: list[dict], claim_ids: list[str], *, description: str | None = None):
    """One panel per claim: the verdict at every point of a 2-D axis of the study (cells), the nominal point
    outlined; with ``description`` (a claim id), a dot marks the points where that claim holds (the settings
    consistent with the paper's description of its scenario)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch, Rectangle

    p_y, p_x = axis["params"]
    ys = sorted({r["values"][0] for r in rows})
    xs = sorted({r["values"][1] for r in rows})
    order = list(VERDICT_COLORS)
    cmap = ListedColormap([VERDICT_COLORS[k] for k in order])
    ncols = 4
    nrows = (len(claim_ids) + ncols - 1) // ncols
    fig, axes = new_figure("page", nrows=nrows, ncols=ncols, aspect=0.9, sharex=True, sharey=True)
    flat = list(axes.ravel())
    at = {(r["values"][0], r["values"][1]): r for r in rows}
    ny, nx = axis["nominal"]
    for k, (ax, cid) in enumerate(zip(flat, claim_ids)):
        grid = np.array([[order.index(at[(y, x)]["verdicts"][cid]) for x in xs] for y in ys], float)
        ax.imshow(grid, cmap=cmap, vmin=-0.5, vmax=len(order) - 0.5, origin="lower", aspect="auto")
        ax.add_patch(Rectangle((xs.index(nx) - 0.5, ys.index(ny) - 0.5), 1, 1, fill=False, lw=1.2, ec="black"))
        if description is not None:
            pts = [
                (xs.index(x), ys.index(y))
                for (y, x), r in at.items()
                if r["verdicts"].get(description) in ("reproduced", "partial")
            ]
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], ".", color="black", ms=2.0)
        ax.set_title(_mathtext(SHORT.get(cid, cid)), fontsize=6.5)
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs], fontsize=5.5)
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys], fontsize=5.5)
        ax.grid(False)
        if k % ncols == 0:
            ax.set_ylabel(axis_label(_param_label(p_y), axis["units"][0]), fontsize=6.5)
        if k >= len(claim_ids) - ncols:  # nothing below: this panel carries the axis, ticks included
            ax.set_xlabel(axis_label(_param_label(p_x), axis["units"][1]), fontsize=6.5)
            ax.tick_params(labelbottom=True)
    for ax in flat[len(claim_ids) :]:
        ax.set_visible(False)
    handles = [Patch(color=VERDICT_COLORS[k], label=k) for k in order]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=6.5)
    return fig


def _param_label(p: str) -> str:
    return {
        "amplitude": "amplitude of $F_h$",
        "duration": "duration of $F_h$",
        "gamma": r"$\Gamma_i = \gamma I$: $\gamma$",
        "mu0": r"$\mu_{i0}$",
        "filter_pole": "filter pole $a$",
        "gamma_baseline": r"baseline $\gamma$",
    }.get(p, p)


def delta_j_convergence(analyses: dict, cases: list[tuple[str, str, int, str]]):
    """Left: the paper's Δ_J by the trapezoidal rule against the grid step (no convergence); right: Δ_J over
    {|den| ≥ ε} against ε (each converged; growing without bound as ε → 0: not integrable).

    ``cases``: (run id, measure key, joint index, label).
    """
    fig, axes = new_figure("page", ncols=2)
    a, b = axes[0, 0], axes[0, 1]
    # one colour per case (Tol's muted and bright sets), line style by controller, marker by measure
    colors = (
        "#332288",
        "#44AA99",
        "#CC6677",
        "#DDCC77",
        "#88CCEE",
        "#117733",
        "#AA4499",
        "#882255",
        "#999933",
        "#000000",
        "#EE7733",
        "#0077BB",
    )
    for k, (rid, key, j, label) in enumerate(cases):
        c = colors[k % len(colors)]
        ls = "--" if "baseline" in rid else "-"
        mk = "o" if key == "position" else "s"
        m = analyses[rid][key][j]
        h = [x[0] for x in m["trapezoid"]]
        v = [x[1] for x in m["trapezoid"]]
        a.loglog(np.array(h) * 1e3, v, marker=mk, ls=ls, ms=3, color=c, label=_mathtext(label))
        e = [x[0] for x in m["truncated"]]
        w = [x[1] for x in m["truncated"]]
        b.loglog(e, w, marker=mk, ls=ls, ms=3, color=c, label=_mathtext(label))
    a.invert_xaxis()
    a.set_xlabel(axis_label("grid step $h$", "ms"))
    a.set_ylabel(axis_label(r"trapezoid $\Delta_J$", "s"))
    a.set_title("(a) the paper's measure on finer grids", fontsize=7)
    b.invert_xaxis()
    b.set_xlabel(axis_label(r"truncation $\varepsilon$", "unit of the denominator"))
    b.set_ylabel(axis_label(r"$\int_{|den| \geq \varepsilon} \Delta\,dt$", "s"))
    b.set_title(r"(b) converged integrals over $|den| \geq \varepsilon$", fontsize=7)
    fig.legend(*a.get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=5.5)
    return fig


def excitation_diagnostics(printed: dict, exact: dict, kappa0: float):
    """Scenario A: Gram eigenvalues over time per side (a, b); λ_min(P) and λ_min(P_d) (c); the relative errors of
    the law as printed and of the exact variant with the printed law's bias s‖P⁻¹P₀θ̃(0)‖/‖θ‖ (d).

    ``printed``, ``exact``: the runs' ``series`` (:func:`~cac_design.reproduction.evidence.run_evidence`).
    """
    fig, axes = new_figure("page", nrows=2, ncols=2, sharex=True)
    t = printed["t"]
    for ax, tag, who in ((axes[0, 0], "m", "master"), (axes[0, 1], "s", "slave")):
        g = printed[tag]["gram"]
        for k in range(g.shape[1]):
            ax.semilogy(t, np.maximum(g[:, k], 1e-12), color=COLORS[who], lw=0.8, alpha=0.45 + 0.55 * (k == 0))
        ax.set_ylim(1e-4, None)
        ax.set_ylabel(r"eig $\int_0^t Y_o^T Y_o\,d\tau$ (entries in $\mathrm{1/s^3}$ to $\mathrm{m^2/s^3}$)")
        ax.set_title(f"({'a' if tag == 'm' else 'b'}) {who}: Gram eigenvalues (smallest opaque)", fontsize=7)
    ax = axes[1, 0]
    for tag, who in (("m", "master"), ("s", "slave")):
        ax.semilogy(t, printed[tag]["lambda_min_P"], color=COLORS[who], ls="-", label=rf"$\lambda_{{\min}}(P_{tag})$")
        ax.semilogy(
            t,
            np.maximum(printed[tag]["lambda_min_Pd"], 1e-12),
            color=COLORS[who],
            ls="--",
            label=rf"$\lambda_{{\min}}(P_{{d,{tag}}})$",
        )
    ax.axhline(kappa0, color=COLORS["true_value"], ls=":", lw=0.9, label=rf"$\kappa_0 = {kappa0:g}$")
    ax.set_ylim(1e-6, None)
    ax.set_ylabel(r"$\lambda_{\min}$ (entries in $\mathrm{1/s^3}$ to $\mathrm{m^2/s^3}$)")
    ax.set_xlabel(_T)
    ax.set_title("(c) law as printed: P and its data part $P_d$", fontsize=7)
    ax.legend(loc="lower right", fontsize=5.5, ncol=2)
    ax = axes[1, 1]
    for tag, who in (("m", "master"), ("s", "slave")):
        ax.semilogy(
            t,
            printed["theta_err"][tag],
            color=COLORS[who],
            ls=VARIANT_LINESTYLES["printed"],
            label=f"{who}, as printed",
        )
        ax.semilogy(
            t, exact["theta_err"][tag], color=COLORS[who], ls=VARIANT_LINESTYLES["exact"], label=f"{who}, exact"
        )
        ax.semilogy(t, printed[tag]["bias"], color=COLORS[who], ls=":", lw=1.4, label=f"{who}, bias of the printed law")
    ax.set_ylim(1e-6, 10)
    ax.set_ylabel(axis_label(r"$\|\tilde\theta\|/\|\theta\|$", ""))
    ax.set_xlabel(_T)
    ax.set_title("(d) estimation errors and the z(0) = 0 bias", fontsize=7)
    ax.legend(loc="lower left", fontsize=5.5, ncol=2)
    return fig


def gain_sensitivity(rows: list[dict], mu0s=(0.3, 1.0, 3.0)):
    """The slave's (a) and the master's (b) final ‖θ̃‖/‖θ‖ against Γ_i = γ I, law as printed (solid, with its bias
    as markers) and exact variant (dashed), one shade per μ_i0."""
    fig, axes = new_figure("page", ncols=2, sharex=True)
    shades = ("#88CCEE", "#332288", "#117733", "#CC6677", "#999933")
    for ax, tag, who in ((axes[0, 0], "s", "slave"), (axes[0, 1], "m", "master")):
        for mu0, c in zip(mu0s, shades):
            sel = sorted((r for r in rows if r["mu0"] == mu0), key=lambda r: r["gamma"])
            g = [r["gamma"] for r in sel]
            ax.loglog(g, [r["printed"][f"err_{tag}"] for r in sel], "-", color=c, label=rf"printed, $\mu_0 = {mu0:g}$")
            ax.loglog(
                g,
                [max(r["exact"][f"err_{tag}"], 1e-12) for r in sel],
                "--",
                color=c,
                label=rf"exact, $\mu_0 = {mu0:g}$",
            )
            if tag == "s":
                ax.loglog(g, [r["printed"]["bias_s"] for r in sel], "x", color=c, ms=3)
        ax.axhline(0.05, color=COLORS["true_value"], ls=":", lw=0.9)
        ax.set_xlabel(axis_label(r"$\gamma$ ($\Gamma_i = \gamma I$)", ""))
        ax.set_ylabel(axis_label(rf"final $\|\tilde\theta_{tag}\|/\|\theta_{tag}\|$", ""))
        ax.set_title(
            f"({'a' if tag == 's' else 'b'}) {who}, Scenario A" + (" (x: bias)" if tag == "s" else ""), fontsize=7
        )
    axes[0, 0].legend(loc="lower left", fontsize=5.5, ncol=2)
    return fig
