"""The reproduction report's judgement: the claims with their criteria and sensitivity, the settings read from
the paper's text, the sensitivity study, the integrability and convergence of Δ_J, and the excitation
diagnostics.  Every number is read from the ``results`` dict of :func:`cac_design.reproduce.reproduce`.
"""

from __future__ import annotations

from .doc import Doc
from .prose import code_latex

# ----------------------------------------------------------------------------- numbers


def _f(x, digits: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    x = float(x)
    return f"{x:.{digits}g}"


def _t(x) -> str:
    return "never" if x is None else f"{x:.3g} s"


def _code(name: str):
    return (code_latex(name), f"`{name}`")


def _digits(results: dict) -> int:
    return int((results.get("tolerance") or {}).get("digits_robust", 3))


# ----------------------------------------------------------------------------- captions and figures


def _cases(results: dict) -> list[tuple[str, str, int, str]]:
    """The Δ_J cases analysed in full (results' ``delta_j_cases``: run, measure, joint, label)."""
    return [tuple(c) for c in results.get("delta_j_cases", [])]


def judgement_captions(results: dict) -> dict[str, str]:
    sens = results.get("sensitivity") or {}
    c = {}
    axes = {a["key"]: a for a in sens.get("axes", [])}
    if "force" in axes:
        a = axes["force"]
        amps = sorted({v[0] for v in a["grid"]})
        durs = sorted({v[1] for v in a["grid"]})
        c["verdicts_force"] = (
            f"Scenarios A and B: the verdict of every claim over the operator force: amplitude "
            f"{amps[0]:g}-{amps[-1]:g} N (rows) and duration {durs[0]:g}-{durs[-1]:g} s of the rectangle from t = 2 s "
            "(columns); all other settings nominal. Outlined: the reproduction's setting (100 N, 6 s). Dots: the "
            "settings at which Scenario B shows contact while the operator pushes, then release and the master "
            "converging to the slave. Grey: not evaluated (e.g. no contact, so no force measure). Only the claims "
            "whose verdict changes over the map are drawn; the others have one verdict at every point"
            + (_constant_claims(results, "force") or "")
            + "."
        )
    if "gains" in axes:
        c["verdicts_gains"] = (
            "Scenarios A and B: the verdict of the claims that the proposed controller's gains "
            "change, over "
            "Gamma_i = gamma I (rows) and mu_i0 (columns), both sides alike, at the nominal force; "
            "outlined: the reproduction's setting (gamma = 1, mu_i0 = 1 1/s). Only the claims whose "
            "verdict changes are drawn; one verdict at every point"
            + (_constant_claims(results, "gains") or ": none")
            + "."
        )
    if results.get("delta_j"):
        c["delta_j_convergence"] = (
            "Scenarios A and B, nominal settings: the paper's Delta_J is not integrable. "
            "(a) The composite trapezoidal rule on "
            "uniform grids of 1 ms to 0.0625 ms: no convergence. (b) The integral of Delta "
            "where |den| >= eps (event-located, converged for each eps: errors below 1e-6 "
            "relative) grows without bound as eps -> 0 - logarithmically at a simple zero of "
            "the denominator (Delta_f at the delayed contact onset), like eps^{-1/2} where "
            "q_m(t - T_m) leaves 0 from rest (Delta_p, where t - T_m(t) = 0)."
        )
    if "A-cac" in results.get("runs", {}):
        k0 = (results.get("settings", {}).get("cac.master.kappa0") or {}).get("value", 0.1)
        c["A_diagnostics"] = (
            "Scenario A, proposed controller: why each side converges or not. (a, b) Eigenvalues of "
            "the Gram matrix, the integral of Y_o^T Y_o over [0, t] (no forgetting), of master and "
            "slave: the slave's "
            "smallest grows far less (weak excitation, not none). (c) lambda_min(P) (solid) settles "
            f"at kappa_0 = {k0:g} on both sides; lambda_min(P_d) (dashed), the exact variant's "
            "matrix, "
            "is not bounded below by kappa_0. (d) ||theta~||/||theta|| of the law as printed (solid) "
            "and of the exact variant (dashed), with the printed law's bias "
            "s ||P^-1 P0 theta~(0)|| / ||theta|| (dotted) on which its error settles."
        )
    if (results.get("diagnostics") or {}).get("gains"):
        c["gain_sensitivity"] = (
            "Final ||theta~||/||theta|| in Scenario A against Gamma_i = gamma I, for mu_i0 = "
            "0.3, 1, 3 1/s: law as printed (solid; crosses: its bias s ||P^-1 P0 theta~(0)||/"
            "||theta||) and exact variant (dashed); dotted: the 5 % convergence threshold. The "
            "printed law's slave error is its bias whatever gamma; the exact variant converges "
            "once gamma is large enough."
        )
    return c


def _claim_order(results: dict, rows: list[dict]) -> list[str]:
    """The claims an axis' points judge, in the order of the report's claims (not of a dict, whose order
    results.json does not keep)."""
    return [c["id"] for c in results.get("claims", []) if c["id"] in rows[0]["verdicts"]]


def varying_claims(rows: list[dict], order: list[str]) -> list[str]:
    """The claims of ``order`` whose verdict changes over an axis' points (a constant map shows nothing)."""
    return [i for i in order if len({r["verdicts"][i] for r in rows}) > 1]


def _constant_claims(results: dict, key: str) -> str:
    rows = ((results.get("sensitivity") or {}).get("points") or {}).get(key) or []
    if not rows:
        return ""
    order = _claim_order(results, rows)
    const = [i for i in order if i not in varying_claims(rows, order)]
    names = {c["id"]: c["claim"] for c in results.get("claims", [])}
    return ("; " + "; ".join(f"{names.get(i, i)}: {rows[0]['verdicts'][i]}" for i in const)) if const else ""


def judgement_figures(results: dict, traj: dict):
    """(name, figure) of the judgement figures whose data the results hold (call inside ``figure_style``)."""
    from . import verdict_figures as vf

    out = []
    sens = results.get("sensitivity") or {}
    axes = {a["key"]: a for a in sens.get("axes", [])}
    for key, desc in (("force", "contact_release"), ("gains", None)):
        if key in axes:
            rows = sens["points"][key]
            ids = varying_claims(rows, _claim_order(results, rows))
            if ids:
                out.append((f"verdicts_{key}", vf.verdict_map(axes[key], rows, ids, description=desc)))
    an = results.get("delta_j") or {}
    cases = [c for c in _cases(results) if c[0] in an and an[c[0]].get(c[1])]
    if cases:
        out.append(("delta_j_convergence", vf.delta_j_convergence(an, cases)))
    a, e = traj.get("A-cac", {}), traj.get("A-cac-exact", {})
    if "series" in a and "series" in e:
        k0 = (results.get("settings", {}).get("cac.master.kappa0") or {}).get("value", 0.1)
        out.append(("A_diagnostics", vf.excitation_diagnostics(a["series"], e["series"], k0)))
    rows = (results.get("diagnostics") or {}).get("gains")
    if rows:
        out.append(("gain_sensitivity", vf.gain_sensitivity(rows)))
    return out


# ----------------------------------------------------------------------------- sections


def lacks(doc: Doc, results: dict) -> None:
    items = (results.get("report") or {}).get("lacks") or []
    if items:
        doc.text("What this report does not have:")
        doc.items(items)


def verdict_cell(c: dict) -> str:
    """The verdict as the report shows it: a remark is 'not a claim' (with what was observed), and a verdict whose
    setting was chosen from the very sentence it judges says so."""
    v = c["verdict"]
    if c.get("kind") == "remark":
        v = f"not a claim (observed: {v})"
    if c.get("chosen_from"):
        v += " [circular: " + " and ".join(c["chosen_from"]) + " chosen from this sentence]"
    return v


def _claim(results: dict, cid: str) -> dict:
    return next((c for c in results.get("claims", []) if c["id"] == cid), {})


def summary(doc: Doc, results: dict) -> None:
    """The verdicts in ten lines, before any detail."""
    cl = [c for c in results.get("claims", []) if c.get("kind", "claim") == "claim" and c["id"] != "table_self"]
    counts = {v: sum(c["verdict"] == v for c in cl) for v in ("reproduced", "partial", "not reproduced")}
    runs, d = results.get("runs", {}), results.get("diagnostics") or {}
    ctx = {
        "a": runs.get("A-cac", {}),
        "b": runs.get("B-cac", {}),
        "ax": runs.get("A-cac-exact", {}),
        "af": runs.get("A-cac-filtered", {}),
        "axf": runs.get("A-cac-exact-filtered", {}),
        "dg": d.get("A-cac") or {},
    }
    lines = [
        f"Of {len(cl)} claims judged (the Table's two under two measures each), {counts['reproduced']} are "
        f"reproduced, {counts['partial']} partly and {counts['not reproduced']} not, at the settings below; the "
        "sensitivity study gives each over the settings the paper leaves open."
    ]
    for part in (_summary_estimates, _summary_behaviour, _summary_table, _summary_remark):
        lines += part(results, ctx)
    er = results.get("errata", [])
    if er:
        ne = sum(e.get("class") == "error" for e in er)
        lines.append(f"Errata: {ne} errors of the paper (section Errata) and {len(er) - ne} notes (appendix).")
    doc.section("Summary")
    doc.items(lines)


def _summary_estimates(results: dict, ctx: dict) -> list[str]:
    """The title claim (Theorem 1) and the slave's cause, as measured."""
    a, ax, dg = ctx["a"], ctx["ax"], ctx["dg"]
    lines = []
    th = _claim(results, "theorem")
    if th and a:
        lines.append(
            f"Title claim and Theorem 1 (theta~ -> 0 without PE): {th['verdict']}. The master's estimates "
            f"converge ({a['theta_err_final']['m']:.2g} at 20 s), the slave's do not "
            f"({a['theta_err_final']['s']:.3g} with the law as printed, "
            f"{ax.get('theta_err_final', {}).get('s', float('nan')):.3g} with the exact variant)."
        )
    if dg:
        lines.append(
            f"Both causes act on the slave: the z(0) = 0 bias of the printed law (its error "
            f"{dg['theta_err_final']['s']:.3g} equals the bias {dg['bias_final_s']:.3g}) and weak "
            f"excitation (the exact variant, without bias, ends at "
            f"{ax.get('theta_err_final', {}).get('s', float('nan')):.3g}; smallest Gram eigenvalue "
            f"{dg['gram_eigenvalues_final_s'][0]:.3g} against {dg['gram_eigenvalues_final_m'][0]:.3g} on the "
            "master); the proof's z = P theta~ with P >= kappa_0 I holds for neither law."
        )
    return lines


def _summary_behaviour(results: dict, ctx: dict) -> list[str]:
    """The LMIs, synchronisation and the master's convergence, Scenario B's contact."""
    a, b = ctx["a"], ctx["b"]
    lines = []
    lmi = _claim(results, "lmi")
    if lmi:
        lines.append(f"The LMIs of the Theorem and the Proposition at K = 100 I, lambda = 0.5: {lmi['verdict']}.")
    sy = _claim(results, "sync_10s")
    if sy and a.get("t_sync") is not None:
        lines.append(
            f"Synchronisation around t = 10 s (Scenario A): {sy['verdict']} ({a['t_sync']:.3g} s); the "
            "master's estimates converge after the force onset in A and B: "
            f"{_claim(results, 'master_A').get('verdict', '-')} (the 2 s onset was read from that sentence)."
        )
    cr = _claim(results, "contact_release")
    tr = b.get("travel_after_contact") or {}
    if cr:
        lines.append(
            f"Scenario B, 'stop moving when the slave contacts the wall ... gradually converge': "
            f"{cr['verdict']} - contact while pushing and convergence hold, but the master's tip moves "
            f"{tr.get('m', float('nan')):.2g} m between contact and release."
        )
    return lines


def _summary_table(results: dict, ctx: dict) -> list[str]:
    """The Table's verdicts under both measures, and the paper's own Δ_p² in B."""
    b = ctx["b"]
    lines = []
    ta, tag = _claim(results, "table_A"), _claim(results, "table_A_grid")
    tb, tbg = _claim(results, "table_B"), _claim(results, "table_B_grid")
    if tb and tbg:
        lines.append(
            f"The Table: Scenario A {tag.get('verdict')} under the paper's Delta_J on the 1 ms grid and "
            f"{ta.get('verdict')} under the weighted measure R; Scenario B {tbg['verdict']} under the paper's Delta_J on the grid, "
            f"{tb['verdict']} under R (force reflection, F_m + F_s): the B verdict depends on the measure."
        )
    pt = results.get("paper_table", {})
    if pt and b.get("delta_J", {}).get("dp"):
        lines.append(
            f"The paper's Delta_p^2 = {pt['cac']['B']['dp2']:.2f} (Scenario B, proposed) is not reproduced "
            f"(1 ms grid: {b['delta_J']['dp'][1]:.3g}); it contradicts the paper's own claim of better "
            "tracking."
        )
    return lines


def _summary_remark(results: dict, ctx: dict) -> list[str]:
    """The Remark's filtered law: not a claim; where its exact variant converges."""
    af, axf = ctx["af"], ctx["axf"]
    if not (af and axf):
        return []
    fc = ((results.get("sensitivity") or {}).get("claims") or {}).get("filtered", {}).get("axes", {})
    where = "; ".join(
        f"{x['counts'].get('reproduced', 0)} of {sum(x['counts'].values())} points of {_AXIS_SHORT.get(k, k)}"
        for k, x in fc.items()
        if x["counts"].get("reproduced")
    )
    return [
        f"The Remark's filtered law is not a claim ('could be used'): with it the master does not "
        f"converge in 20 s at the nominal settings, law as printed ({af['theta_err_final']['m']:.3g}) or "
        f"exact ({axf['theta_err_final']['m']:.3g})"
        + (f"; the exact variant with the filter converges at {where}." if where else ".")
    ]


def claims(doc: Doc, results: dict) -> None:
    rows = [[c["claim"], verdict_cell(c), c.get("sensitivity", ""), c["evidence"]] for c in results["claims"]]

    doc.table(
        ["claim", "verdict", "over the open settings", "evidence"],
        rows,
        caption="Each claim of the paper with this reproduction's verdict at its settings, how the verdict "
        "behaves over the settings the paper leaves open (the sensitivity study), and the numbers it rests on. "
        "'Circular': a setting of the run was chosen from the sentence the verdict judges.",
        align="L{3.1cm}L{1.8cm}L{2.8cm}L{6.8cm}",
        long=True,
        size="footnotesize",
    )
    doc.text("The paper's words and the criterion of every verdict are in the appendix (The criteria).")
    tb, tbg = _claim(results, "table_B"), _claim(results, "table_B_grid")
    if tb and tbg:
        doc.text(
            "The Table's Scenario B verdict depends on the measure and on the sign convention. With the paper's "
            f"own Delta_J on the 1 ms grid (its sign, |F_m - F_s|) it is {tbg['verdict']}; with the weighted "
            f"measure R and force reflection (|F_m + F_s|) it is {tb['verdict']}: "
            f"{tb['evidence']}. With F_m - F_s the weighted R_f favours the baseline on both joints, on the "
            "grid the proposed controller. Delta_J is not integrable in these runs (see the Delta_J section), so "
            "no measure is the paper's number; the grid values move with the grid (the appendix's "
            "grid-convergence table gives both controllers)."
        )


def criteria(doc: Doc, results: dict) -> None:
    rows = [[c["claim"], c.get("quote", ""), c.get("criterion", "")] for c in results["claims"]]
    doc.table(
        ["claim", "the paper's words (section)", "criterion"],
        rows,
        caption="The criteria: each window or threshold is read from the paper's text (its figures are not "
        "available), and a test shows each verdict flip when its evidence crosses the criterion "
        "(tests/test_reproduce.py).",
        align="L{3.2cm}L{5.5cm}L{6.0cm}",
        long=True,
        size="footnotesize",
    )


def settings_text(doc: Doc, results: dict) -> None:
    s = results["settings"]
    doc.text(
        "The paper gives no amplitude, onset or duration for the operator force, and no Gamma_i, mu_i0 or filter "
        "pole. Where its text says something, the settings follow it; where it says nothing, the sensitivity "
        "study below reports every verdict over a range."
    )
    b = results.get("runs", {}).get("B-cac", {})
    measured = (
        f" Measured (Scenario B, proposed controller): first contact at {b['first_contact']:.3g} s, release at "
        f"{b['release']:.3g} s."
        if b.get("first_contact") is not None and b.get("release") is not None
        else ""
    )
    doc.items(
        [
            f"Force profile: a rectangle in y from {s['operator.onset']['value']:g} s to "
            f"{s['operator.onset']['value'] + s['operator.duration']['value']:g} s. Onset: "
            f"{s['operator.onset']['reason']}. Duration: {s['operator.duration']['reason']}.{measured}",
            f"Amplitude {s['operator.amplitude']['value']:g} N: {s['operator.amplitude']['reason']}.",
            f"Gamma_i = {s['cac.master.Gamma']['value']:g} I, mu_i0 = {s['cac.master.mu0']['value']:g} 1/s, filter "
            f"pole {s['cac.filter_pole']['value']:g} 1/s, baseline Gamma_i = "
            f"{s['baseline.master.Gamma']['value']:g} "
            "I: not given by the paper (the settings table gives each reason and the range studied).",
        ]
    )


def _axis_summary(ax: dict) -> str:
    def rng(i):
        vals = sorted({v[i] for v in ax["grid"]})
        u = ax["units"][i]
        return f"{ax['params'][i].replace('_', ' ')} {', '.join(f'{v:g}' for v in vals)}{(' ' + u) if u else ''}"

    return "; ".join(rng(i) for i in range(len(ax["params"])))


#: verdicts in a few letters, for the cells of the robustness table
_SHORT_V = {"reproduced": "yes", "not reproduced": "no", "partial": "partial", "not evaluated": "n/e"}


#: the axes' names in a table header
_AXIS_SHORT = {
    "force": "force",
    "gains": "Gamma_i, mu_i0",
    "filter_pole": "filter pole",
    "baseline_gamma": "baseline Gamma_i",
    "kappa0_p0": "kappa_i0, P_i0",
    "delta": "delta_i",
    "horizon": "horizon",
}


def _counts(counts: dict[str, int]) -> str:
    """'22 yes, 26 no' (the verdicts of an axis' points, most frequent first)."""
    order = ("reproduced", "partial", "not reproduced", "not evaluated")
    return ", ".join(f"{counts[v]} {_SHORT_V[v]}" for v in order if counts.get(v))


def sensitivity(doc: Doc, results: dict) -> None:
    sens = results.get("sensitivity")
    if not sens:
        doc.text("The sensitivity study was not run.")
        return
    axes = sens["axes"]
    n_sim = sum(len(a["grid"]) - 1 for a in axes for _ in a["runs"])
    doc.text(
        f"Each axis varies the settings it names around the reproduction's own and simulates again the runs "
        f"they enter ({n_sim} simulations; the nominal point of each axis is the reproduction's own runs); every "
        "claim is judged at every point by the same criterion. A claim is robust on an axis when its verdict is "
        "the same at every point."
    )
    doc.items([f"{a['label']}: {_axis_summary(a)} (runs {', '.join(a['runs'])})" for a in axes])
    keys = [a["key"] for a in axes]
    force = sens["points"].get("force") or []
    ok = [p for p in force if p["verdicts"].get("contact_release") in ("reproduced", "partial")]
    variant = sens.get("variant") or {}
    heads = (
        ["claim"]
        + [_AXIS_SHORT.get(a["key"], a["label"]) for a in axes]
        + ([f"{len(ok)} forces consistent with B"] if ok else [])
        + (["exact variant"] if variant else [])
    )
    rows = []
    for c in results["claims"]:
        cl = sens["claims"].get(c["id"])
        if cl is None:
            continue
        cells = []
        for k in keys:
            x = cl["axes"].get(k)
            cells.append(
                "–"
                if x is None
                else (f"all {_SHORT_V.get(x['verdict'], x['verdict'])}" if x["robust"] else _counts(x["counts"]))
            )
        if ok:
            vs = [p["verdicts"].get(c["id"]) for p in ok]
            cells.append(
                "–"
                if c["id"] == "contact_release" or None in vs
                else f"{vs.count('reproduced')} yes"
                + (f", {vs.count('partial')} partial" if vs.count("partial") else "")
            )
        if variant:
            cells.append(_SHORT_V.get(variant.get(c["id"], "–"), variant.get(c["id"], "–")))
        rows.append([c["claim"]] + cells)
    doc.table(
        heads,
        rows,
        caption="Robustness of each verdict over each axis of the study: 'all yes' (reproduced at "
        "every point), 'all no', 'all partial', or how many points give each verdict (yes: reproduced, no: not "
        "reproduced, n/e: not evaluated); '–': the claim's runs do not depend on that setting. B-consistent: the force settings at which Scenario B shows contact while "
        "the operator pushes and the master converging to the slave after the release (the dots of the force "
        "map; the 'stop moving' of the same sentence aside). Exact variant: each claim judged with the exact "
        "variant's runs in place of the law as printed, nominal settings.",
        align="L{2.4cm}" + "L{1.05cm}" * (len(heads) - 1),
        long=True,
        size="scriptsize",
    )


def delta_j(doc: Doc, results: dict) -> None:
    t = results["table"]
    an = results.get("delta_j") or {}
    nd = _digits(results)
    doc.text(
        "The paper's Delta_J, the integral of |Delta(t)| over the run (Section 4), is an integral of a ratio "
        "whose denominator, q_m^i(t - T_m) or F_s^i(t - T_s), has zeros at which the numerator does not vanish: "
        "there Delta grows like an inverse power p >= 1 of |t - t0|, and the integral is infinite. This happens in every "
        "run: q_m(t - T_m) "
        "leaves 0 from rest where t - T_m(t) = 0 (p = 2, while the slave has already moved), it changes sign "
        "(p = 1), and the contact force F_s(t - T_s) leaves 0 while the operator still pushes (p = 1). A grid "
        "gives a finite number that depends on the grid; the event-located quadrature instead shows the "
        "divergence (below), so no ratio to the paper's Table is quoted. The Table's claims are judged twice: "
        "with the paper's own Delta_J on the 1 ms grid (the number a grid gives, as the paper's Table must "
        "have been computed) and with the weighted measures R = int |num| dt / int |den| dt (the first "
        "integral where den is not 0), the |den|-weighted time averages of Delta, which are finite."
    )
    labels = (
        ("dp1", "Delta_p^1"),
        ("dp2", "Delta_p^2"),
        ("df1", "Delta_f^1"),
        ("df2", "Delta_f^2"),
        ("dfr1", "Delta_f^1, reflection"),
        ("dfr2", "Delta_f^2, reflection"),
    )

    def cells(ctrl, scen, key):
        cell = t.get(ctrl, {}).get(scen, {}).get(key)
        if cell is None:
            return ["–", "–", "–", "–"]
        integ = cell["integrable"]
        word = "yes" if integ else ("no (infinite)" if integ is False else "–")
        return [_f(cell["paper"], 6), _f(cell["ours"], 4), word, _f(cell["weighted"], nd)]

    for ctrl, title, cols in (
        ("cac", "proposed controller (law as printed)", (("A", "Scenario A"), ("B", "Scenario B"))),
        (
            "baseline",
            "baseline (reconstruction; Scenario B driven with 10 F_h as in the paper)",
            (("A", "Scenario A"), ("B", "Scenario B, 10 F_h")),
        ),
    ):
        rows = [
            [lab] + cells(ctrl, cols[0][0], k) + cells(ctrl, cols[1][0], k)
            for k, lab in labels
            if any(k in t.get(ctrl, {}).get(sc, {}) for sc, _ in cols)
        ]
        doc.table(
            ["measure"] + ["paper", "1 ms grid", "integrable", "R"] * 2,
            rows,
            caption=f"Delta_J of the {title}: the paper's Table, the same measure on a 1 ms grid (a grid-"
            "dependent number where it is not integrable), whether it is integrable, and the weighted measure R "
            f"(dimensionless; {nd} significant digits, from the tolerance check). 'Reflection': Delta_f with "
            "|F_m + F_s(t - T_s)|, which vanishes under ideal force reflection (the printed |F_m - F_s| equals 2 "
            "there); the verdicts use it.",
            align="lrrlrrrlr",
            groups=[("", 1), (cols[0][1], 4), (cols[1][1], 4)],
            size="footnotesize",
        )
    doc.text(t["method"])
    pt, b = results.get("paper_table", {}), results.get("runs", {}).get("B-cac", {})
    an_b = ((an.get("B-cac") or {}).get("position") or [None, None])[1]
    if pt and b.get("delta_J", {}).get("dp"):
        grid = ", ".join(_f(v, 3) for _, v in an_b["trapezoid"]) if an_b else "-"
        doc.text(
            f"The paper's Delta_p^2 = {pt['cac']['B']['dp2']:g} for the proposed controller in Scenario B is "
            f"{pt['cac']['B']['dp2'] / b['delta_J']['dp'][1]:.0f} times our 1 ms grid value "
            f"({b['delta_J']['dp'][1]:.4g}; on grids of 1 ms to 0.0625 ms: {grid}) and 2.5 times the paper's own "
            f"baseline ({pt['baseline']['B']['dp2']:g}), against the text's claim. Delta_p^2 is not integrable, "
            "so a grid node close to a zero of q_m^2(t - T_m) can give a large number; whether 80.34 is such a "
            "number, another horizon or a misprint cannot be told from the paper. It is not reproduced."
        )


def delta_j_convergence(doc: Doc, results: dict) -> None:
    """The grid and truncation convergence of Δ_J for both controllers, and where the denominators vanish."""
    an = results.get("delta_j") or {}
    nd = _digits(results)
    rows = []
    cases = _cases(results)
    for rid, key, j, lab in cases:
        m = ((an.get(rid) or {}).get(key) or [None, None])[j]
        if m is None:
            continue
        trap = ", ".join(_f(v, 4) for _, v in m["trapezoid"])
        trunc = ", ".join(_f(v, 4) for _, v, _e in m["truncated"])
        err = max(e for _, _, e in m["truncated"]) if m["truncated"] else None
        rows.append(
            [
                lab,
                trap,
                trunc,
                f"{err:.0e}" if err is not None else "–",
                f"{_f(m['weighted'], nd)} ± {m['weighted_error']:.0e}",
            ]
        )
    if rows:
        first = an[cases[0][0]][cases[0][1]][cases[0][2]]
        steps, epss = first["trapezoid"], first["truncated"]
        doc.table(
            [
                "measure",
                "trapezoid at h = " + ", ".join(f"{h * 1e3:g}" for h, _ in steps) + " ms",
                "int over |den| >= eps, eps = " + ", ".join(f"{e:g}" for e, _, _ in epss),
                "its error",
                "R",
            ],
            rows,
            caption="Convergence of the paper's Delta_J: on uniform grids (no convergence), and truncated to "
            "|den| >= eps by event location (each value converged, error from halving every panel; the values "
            "grow without bound as eps -> 0: not integrable); R with its quadrature error.",
            align="L{2.3cm}L{3.6cm}L{4.4cm}rL{2.2cm}",
            size="footnotesize",
        )
    sing = []
    for rid in ("A-cac", "B-cac"):
        for key in ("position", "force"):
            for j, m in enumerate((an.get(rid) or {}).get(key) or []):
                for sg in m["singularities"]:
                    if sg["divergent"]:
                        sing.append(
                            f"{rid} {'Delta_p' if key == 'position' else 'Delta_f'}^{j + 1}: {sg['kind']} at "
                            f"t = {sg['t']:.4g} s, numerator {sg['numerator']:.3g}, order {sg['order']:.2g}"
                        )
    if sing:
        doc.text(
            "Where the denominators vanish with a non-zero numerator (kind, time, numerator there, order p of "
            "the zero of the denominator):"
        )
        doc.items(sing)


def diagnostics(doc: Doc, results: dict) -> None:
    d = results.get("diagnostics") or {}
    a, e = d.get("A-cac"), d.get("A-cac-exact")
    if not a:
        return
    gm, gs = a["gram_eigenvalues_final_m"], a["gram_eigenvalues_final_s"]
    doc.text(
        "The convergence of the estimates needs excitation, and the composite law's own lambda_min(P) does not "
        "measure it: mu = mu_0 (1 - kappa_0 / lambda_min(P)) vanishes when lambda_min(P) reaches kappa_0, so P "
        f"settles at the kappa_0 floor on both sides (at the end: master {a['lambda_min_P_final_m']:.4g}, slave "
        f"{a['lambda_min_P_final_s']:.4g}) although the master converges. The excitation is the Gram matrix, the "
        "integral of Y_o^T Y_o over [0, t] without forgetting, obtained from the simulation's own data part P_d "
        "of P: P_d(0) = 0 and P_d changes at the rate -mu P_d + Y_o^T Y_o, hence the Gram matrix is P_d(t) plus "
        "the integral of mu P_d over [0, t], taken by the trapezoidal rule on the 1 ms grid (halving the grid "
        "changes the final eigenvalues by "
        f"{max(a['gram_rel_error_m'] or 0, a['gram_rel_error_s'] or 0):.1e} relative; tests/test_metrics.py "
        "checks the identity against a direct quadrature of Y_o^T Y_o), and lambda_min(P_d), the matrix of the "
        "exact variant's z = P_d theta~."
    )
    rows = [
        [
            "master",
            ", ".join(f"{x:.3g}" for x in gm),
            _f(a["lambda_min_Pd_final_m"], 3),
            _f(a["decay_final_m"], 3),
            _f(a["bias_final_m"], 3),
            _f(a["theta_err_final"]["m"], 3),
            _f(e["theta_err_final"]["m"], 3) if e else "–",
        ],
        [
            "slave",
            ", ".join(f"{x:.3g}" for x in gs),
            _f(a["lambda_min_Pd_final_s"], 3),
            _f(a["decay_final_s"], 3),
            _f(a["bias_final_s"], 3),
            _f(a["theta_err_final"]["s"], 3),
            _f(e["theta_err_final"]["s"], 3) if e else "–",
        ],
    ]
    doc.table(
        [
            "side",
            "Gram eigenvalues at 20 s",
            "lambda_min(P_d)",
            "s = exp(-int mu)",
            "bias (printed)",
            "||theta~||/||theta|| printed",
            "exact",
        ],
        rows,
        caption="Scenario A, nominal settings, at the end of the run: excitation and the two laws' errors.",
        align="lL{4.2cm}rrrrr",
        size="footnotesize",
    )
    lo, hi = d.get("printed_slave_error_range", [None, None])
    conv = d.get("exact_slave_converges_at") or []
    conv_txt = "; ".join(f"gamma {g:g}, mu_0 {m:g}: from {t:.3g} s ({err:.2g})" for g, m, t, err in conv[:6])
    doc.text(
        f"The slave's excitation is weak, not missing: its Gram matrix's smallest eigenvalue is {gs[0]:.3g} "
        f"against {gm[0]:.3g} for the master. The law as printed stops at the bias of erratum eq. (updatelaw_z): "
        "z - P theta~ = -s P0 theta~(0) with s = exp(-int mu), so its composite term vanishes at "
        "theta~ = s P^-1 P0 theta~(0); s freezes where mu = 0. The slave's s stays at "
        f"{a['decay_final_s']:.3g} and its error equals the bias ({a['theta_err_final']['s']:.3g} against "
        f"{a['bias_final_s']:.3g}); the master's s decays to {a['decay_final_m']:.3g} before its mu vanishes, so "
        "its bias is small and it converges. Over the gain study (Gamma_i from 0.1 I to 100 I, mu_i0 from 0.1 to "
        f"10 1/s) the printed law's final slave error stays between {lo:.3g} and {hi:.3g}; wherever the "
        "adaptation is fast enough to settle within the run (Gamma_i >= I) it matches the bias to "
        f"{d.get('printed_bias_mismatch', 0):.1e} relative (at Gamma_i < I it is still approaching it: "
        f"{d.get('printed_bias_mismatch_all', 0):.1e}). No gain removes it. Both causes act: the z(0) = 0 bias, "
        "and weak excitation - the exact variant, which has no bias, also fails at the nominal settings ("
        + (f"{e['theta_err_final']['s']:.3g}" if e else "-")
        + " at 20 s). The exact variant (z = P_d theta~) has no bias; it converges at a rate set by "
        "Gamma delta lambda_min(P_d), small on the slave, and its slave converges where Gamma is large enough"
        + (f" ({conv_txt})." if conv_txt else " (not within the studied gains).")
    )
    doc.text(
        "The exact variant lies outside the Theorem's hypotheses: the proof bounds V_dot by -delta kappa_0 "
        "|theta~|^2 using z = P theta~ with P >= kappa_0 I, whereas the exact variant has z = P_d theta~ and "
        "P_d = P - s P0 is not bounded below by kappa_0 I (P_d(0) = 0; at the end lambda_min(P_d) is "
        f"{a['lambda_min_Pd_final_s']:.3g} on the slave). It is composite learning, which converges under "
        "interval excitation (lambda_min of int Y_o^T Y_o > 0 over an interval), not without excitation. No "
        "implementable law satisfies both z = P theta~ and P >= kappa_0 I, since z(0) = P0 theta~(0) needs the "
        "unknown theta."
    )


def tolerance(doc: Doc, results: dict) -> None:
    tol = results.get("tolerance")
    if not tol:
        return
    w = tol["worst"]
    doc.text(
        f"Tolerance check: every run was integrated again at rtol {tol['rtol_check']:g}. The largest changes: "
        f"weighted measures {w['robust']:.1e} relative (so {tol['digits_robust']} significant digits are "
        f"quoted), final parameter errors {w['theta_err_final']:.1e} relative, highest slave tip "
        f"{w['max_y_slave']:.1e} relative, synchronisation times {w['t_sync_s']:.3g} s and convergence times "
        f"{w['t_conv_s']:.3g} s (on the 1 ms evidence grid)."
    )
