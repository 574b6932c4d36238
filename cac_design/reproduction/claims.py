"""The paper's claims, each with the criterion that judges it and the runs whose evidence it rests on.

A claim's verdict is a pure function of evidence (:mod:`.evidence`, keyed by run id): the same function
judges the reproduction's own runs and every point of the sensitivity study, and a test can feed it
evidence on either side of its criterion.  Every window and threshold is a module constant with the words
of the paper it is read from.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

from .evidence import CONV_TOL, SYNC_TOL


class Verdict(enum.StrEnum):
    """The outcome of judging one claim."""

    REPRODUCED = "reproduced"
    NOT_REPRODUCED = "not reproduced"
    NOT_EVALUATED = "not evaluated"
    PARTIAL = "partial"
    CONTRADICTED = "contradicted by the paper's own numbers"
    CONSISTENT = "consistent"


@dataclass(frozen=True, kw_only=True)
class Window:
    """A closed interval [lo, hi] (either end open when None) read from the paper's text, with the reading."""

    lo: float | None
    hi: float | None
    reading: str

    def contains(self, x: float | None) -> bool:
        if x is None:
            return False
        return (self.lo is None or x >= self.lo) and (self.hi is None or x <= self.hi)

    def text(self, unit: str = "s") -> str:
        lo = 0.0 if self.lo is None else self.lo  # times of a run start at 0
        return f"[{lo:g} {unit}, {self.hi:g} {unit}]" if self.hi is not None else f"from {lo:g} {unit} on"


#: "The master and the slave achieve synchronization around the time t = 10 s" (Section 5.2)
SYNC_WINDOW = Window(
    lo=8.0,
    hi=12.0,
    reading="'around t = 10 s' read as 10 s ± 2 s (±20 %), the precision with which a time is read off a 20 s axis",
)
#: "the estimate θ̂_m converges to its real value θ_m after t = 2 s, when the external human force starts" and
#: "the master's dynamic parameters converge to the true values very quickly" (Sections 5.2, 5.3)
MASTER_WINDOW = Window(
    lo=2.0,
    hi=4.0,
    reading="'after t = 2 s, when the external human force starts' and 'very "
    "quickly': settled no earlier than the force onset at 2 s and within 2 s of it",
)
#: "Figure theta_s_free_CAC reveals the convergence of the slave's dynamic parameters to their true values"
SLAVE_WINDOW = Window(
    lo=None,
    hi=15.0,
    reading="no time given: settled by t = 15 s, i.e. converged over at least the last quarter of the 20 s run",
)
#: the Remark: the law "with filtered torques and filtered regressor could be used" (no time given)
FILTERED_WINDOW = Window(lo=None, hi=15.0, reading="the master's estimates still converge (settled by t = 15 s)")
#: "stop moving when the slave contact the wall" (Section 5.2): between the first contact and the operator's release
#: each tip stays within this distance (m) of where it was at contact - a centimetre, a few line widths on the
#: paper's 0-1 m position axes
STOP_TOL = 0.01


@dataclass(frozen=True, kw_only=True)
class Claim:
    """One claim of the paper.

    Attributes
    ----------
    id, text, quote
        A key, the claim in a sentence, and the paper's words (section).
    runs
        The runs of :data:`~cac_design.reproduction.runs.RUNS` whose evidence the verdict reads.
    criterion
        The criterion in words (windows, thresholds, which measure).
    judge
        ``judge(evidence_by_run) -> (Verdict, evidence text)``.
    settings
        The open settings the evidence can depend on (keys of the sensitivity study's axes); empty when the
        claim does not depend on any setting the paper leaves open.
    kind
        ``"claim"`` (the paper asserts it) or ``"remark"`` (the paper says only that something "could be used":
        judged as an observation, not a claim).
    chosen_from
        The reproduction's settings that were chosen from this very sentence (the verdict is then partly circular,
        and the report says so beside it).
    """

    id: str
    text: str
    quote: str
    runs: tuple[str, ...]
    criterion: str
    judge: Callable[[dict], tuple[Verdict, str]]
    settings: tuple[str, ...]
    kind: str = "claim"
    chosen_from: tuple[str, ...] = ()


def _t(x: float | None) -> str:
    return "never" if x is None else f"t = {x:.3g} s"


def _ok(ev: dict, *rids: str) -> bool:
    return all(rid in ev and ev[rid].get("status") == "ok" for rid in rids)


def _v(ok: bool) -> Verdict:
    return Verdict.REPRODUCED if ok else Verdict.NOT_REPRODUCED


def judge_sync(ev: dict) -> tuple[Verdict, str]:
    """Section 5.2: the sync time of Scenario A (proposed, law as printed) lies in :data:`SYNC_WINDOW`."""
    if not _ok(ev, "A-cac"):
        return Verdict.NOT_EVALUATED, "run A-cac failed or missing"
    ts = ev["A-cac"]["t_sync"]
    return _v(SYNC_WINDOW.contains(ts)), (
        (
            f"max_i |q_m^i - q_s^i| stays below {SYNC_TOL:g} rad from {_t(ts)}"
            if ts is not None
            else f"max_i |q_m^i - q_s^i| never stays below {SYNC_TOL:g} rad"
        )
        + f"; window {SYNC_WINDOW.text()}"
    )


def _conv(ev: dict, rid: str, side: str, window: Window) -> tuple[Verdict, str]:
    """The convergence time of one side of run ``rid`` lies in ``window`` (relative error below CONV_TOL for good)."""
    if not _ok(ev, rid):
        return Verdict.NOT_EVALUATED, f"run {rid} failed or missing"
    e = ev[rid]
    tc = e["t_conv"][side]
    return _v(window.contains(tc)), (
        f"||theta~_{side}||/||theta_{side}|| {_since(tc)} "
        f"(window {window.text()}; {e['theta_err_final'][side]:.3g} at the end)"
    )


def judge_theorem(ev: dict) -> tuple[Verdict, str]:
    """The title claim and the Theorem: theta~_m and theta~_s converge to zero without persistent excitation.

    Scenario A is in free motion after the release (the Theorem's setting); the law as printed is the paper's.
    Both sides converged by the end: reproduced; one side: partial; neither: not reproduced."""
    if not _ok(ev, "A-cac"):
        return Verdict.NOT_EVALUATED, "run A-cac failed or missing"
    e = ev["A-cac"]
    done = {side: e["t_conv"][side] is not None for side in ("m", "s")}
    v = Verdict.REPRODUCED if all(done.values()) else Verdict.PARTIAL if any(done.values()) else Verdict.NOT_REPRODUCED
    parts = [
        f"law as printed: ||theta~||/||theta|| at 20 s {e['theta_err_final']['m']:.3g} (master, "
        f"{_since(e['t_conv']['m'])}), {e['theta_err_final']['s']:.3g} (slave, {_since(e['t_conv']['s'])})"
    ]
    x = ev.get("A-cac-exact")
    if x and x.get("status") == "ok":
        parts.append(
            f"exact variant: {x['theta_err_final']['m']:.3g} (master), {x['theta_err_final']['s']:.3g} (slave)"
        )
    exc = (e.get("excitation") or {}).get("s") or {}
    if "lambda_min_P_final" in exc:
        parts.append(
            f"slave lambda_min(P) = {exc['lambda_min_P_final']:.3g} = kappa_0 and lambda_min(P_d) = "
            f"{exc['lambda_min_Pd_final']:.3g} at 20 s"
        )
    parts.append(
        "the proof's z = P theta~ with P >= kappa_0 I holds for neither law (errata on eq. (updatelaw_z), "
        "the bias and the exact variant)"
    )
    return v, "; ".join(parts)


def judge_master_A(ev):
    """Section 5.2: the master's estimates converge after the force onset (eq. (updatelaw_m)), Scenario A."""
    return _conv(ev, "A-cac", "m", MASTER_WINDOW)


def judge_master_B(ev):
    """Section 5.3: the master's estimates converge very quickly in Scenario B too."""
    return _conv(ev, "B-cac", "m", MASTER_WINDOW)


def judge_slave_A(ev):
    """Section 5.2: the slave's estimates converge (no time given: :data:`SLAVE_WINDOW`)."""
    return _conv(ev, "A-cac", "s", SLAVE_WINDOW)


def judge_filtered(ev):
    """The Remark (an observation, not a claim): with the filtered prediction error e_w the master still converges.

    Judged on the exact variant with the filter (``A-cac-exact-filtered``), which carries no z(0) = 0 bias, so
    that the filter's own effect is seen; the law as printed with the filter is shown beside it."""
    if not _ok(ev, "A-cac-exact-filtered"):
        return Verdict.NOT_EVALUATED, "run A-cac-exact-filtered failed or missing"
    v, txt = _conv(ev, "A-cac-exact-filtered", "m", FILTERED_WINDOW)
    extra = ""
    if _ok(ev, "A-cac-filtered"):
        p = ev["A-cac-filtered"]
        extra = (
            f"; law as printed with the filter: {_since(p['t_conv']['m'])}, {p['theta_err_final']['m']:.3g} at the end"
        )
    return v, "exact variant with the filter: " + txt + extra


def _since(tc: float | None) -> str:
    return "never below 0.05 for good" if tc is None else f"below {CONV_TOL:g} from t = {tc:.3g} s"


def judge_baseline_no_conv(ev: dict) -> tuple[Verdict, str]:
    """Section 5.3: the baseline's estimates do not converge on either side (Scenario A)."""
    if not _ok(ev, "A-baseline"):
        return Verdict.NOT_EVALUATED, "run A-baseline failed or missing"
    e = ev["A-baseline"]
    none = e["t_conv"]["m"] is None and e["t_conv"]["s"] is None
    return _v(none), (
        f"baseline: ||theta~||/||theta|| at the end {e['theta_err_final']['m']:.3g} (master), "
        f"{e['theta_err_final']['s']:.3g} (slave); master {_since(e['t_conv']['m'])}, slave "
        f"{_since(e['t_conv']['s'])}"
    )


def judge_slave_better(ev: dict) -> tuple[Verdict, str]:
    """Section 5.3: the slave's time-averaged relative error is smaller than the baseline's, in A and in B."""
    pairs = (("A-cac", "A-baseline"), ("B-cac", "B-baseline-10Fh"))
    if not _ok(ev, *(r for p in pairs for r in p)):
        return Verdict.NOT_EVALUATED, "a run failed or is missing"
    parts, ok = [], True
    for a, b in pairs:
        x, y = ev[a]["theta_err_mean"]["s"], ev[b]["theta_err_mean"]["s"]
        ok &= x < y
        parts.append(f"{a[0]}: {x:.3g} vs {y:.3g}")
    return _v(ok), "time-averaged ||theta~_s||/||theta_s||, proposed vs baseline: " + "; ".join(parts)


def judge_baseline_no_wall(ev: dict) -> tuple[Verdict, str]:
    """Section 5.3: the baseline driven with F_h never reaches the wall."""
    if not _ok(ev, "B-baseline"):
        return Verdict.NOT_EVALUATED, "run B-baseline failed or missing"
    e = ev["B-baseline"]
    return _v(e["max_y_slave"] < e["wall"]), f"highest slave tip y = {e['max_y_slave']:.4f} m (wall at {e['wall']:g} m)"


def judge_baseline_10_wall(ev: dict) -> tuple[Verdict, str]:
    """Section 5.3: driven with 10 F_h, the baseline touches the wall."""
    if not _ok(ev, "B-baseline-10Fh"):
        return Verdict.NOT_EVALUATED, "run B-baseline-10Fh failed or missing"
    e = ev["B-baseline-10Fh"]
    return _v(e["first_contact"] is not None), (
        f"first contact {_t(e['first_contact'])}; highest slave tip y = {e['max_y_slave']:.4f} m"
    )


def judge_contact_then_release(ev: dict) -> tuple[Verdict, str]:
    """Section 5.2: in Scenario B contact starts while the operator pushes, and after the release the master
    converges to the slave."""
    if not _ok(ev, "B-cac"):
        return Verdict.NOT_EVALUATED, "run B-cac failed or missing"
    e = ev["B-cac"]
    tc, rel = e["first_contact"], e["release"]
    pushing = tc is not None and rel is not None and tc < rel
    settled = e["sync_error_final"] < SYNC_TOL
    travel = e.get("travel_after_contact") or {}
    moved = {k: v for k, v in travel.items() if v is not None}
    stopped = bool(moved) and all(v < STOP_TOL for v in moved.values())
    v = (
        Verdict.REPRODUCED
        if pushing and settled and stopped
        else Verdict.PARTIAL
        if pushing and settled
        else Verdict.NOT_REPRODUCED
    )
    stop_txt = (
        (
            "tip travel between contact and release: "
            + ", ".join(f"{'master' if k == 'm' else 'slave'} {x:.3g} m" for k, x in sorted(moved.items()))
            + f" (stop: below {STOP_TOL:g} m: "
            f"{'yes' if stopped else 'no'})"
        )
        if moved
        else "tip travel after contact not measured (no contact)"
    )
    return v, (
        f"first contact {_t(tc)}, operator lets go at {_t(rel)}; {stop_txt}; at the end "
        f"max_i |q_m^i - q_s^i| = {e['sync_error_final']:.3g} rad (< {SYNC_TOL:g}: {'yes' if settled else 'no'})"
    )


def _robust_cells(ev: dict, a: str, b: str, key: str) -> list[tuple[int, float | None, float | None]]:
    ra, rb = ev[a]["robust"][key], ev[b]["robust"][key]
    if ra is None or rb is None:
        return []
    return [(i, x, y) for i, (x, y) in enumerate(zip(ra["value"], rb["value"]))]


def _table(ev: dict, scen: str, base: str, keys: tuple[str, ...]) -> tuple[Verdict, str]:
    a = f"{scen}-cac"
    if not _ok(ev, a, base):
        return Verdict.NOT_EVALUATED, "a run failed or is missing"
    parts, ok, missing = [], True, False
    for key in keys:
        cells = _robust_cells(ev, a, base, key)
        if not cells:
            missing = True
            parts.append(f"R_{_sym(key)}: not defined (no contact)")
        for i, x, y in cells:
            if x is None or y is None:
                missing = True
                parts.append(f"R_{_sym(key)}^{i + 1}: not defined (no contact)")
                continue
            ok &= x < y
            parts.append(f"R_{_sym(key)}^{i + 1}: {x:.3g} vs {y:.3g}")
    integrable = all(
        all(ev[r]["robust"][k]["integrable"]) for r in (a, base) for k in keys if ev[r]["robust"][k] is not None
    )
    note = (
        "the paper's Delta_J is integrable"
        if integrable
        else "the paper's Delta_J is not integrable here (infinite): its 1 ms grid value is judged in its own row"
    )
    if missing:
        return Verdict.NOT_EVALUATED, "; ".join(parts) + f"; {note}"
    return _v(ok), "proposed vs baseline: " + "; ".join(parts) + f"; {note}"


def _sym(key: str) -> str:
    return {"position": "p", "force": "f", "force_reflection": "f"}[key]


def _grid_table(ev: dict, scen: str, base: str, keys: tuple[str, ...]) -> tuple[Verdict, str]:
    """The paper's Delta_J by the trapezoidal rule on the 1 ms grid (its own measure, a grid-dependent number where
    it is not integrable): proposed smaller than the baseline for every joint and measure in ``keys``."""
    a = f"{scen}-cac"
    if not _ok(ev, a, base):
        return Verdict.NOT_EVALUATED, "a run failed or is missing"
    if any(ev[r].get("grid") is None for r in (a, base)):
        return Verdict.NOT_EVALUATED, "the 1 ms grid values are missing"
    parts, ok = [], True
    for key in keys:
        ga, gb = ev[a]["grid"].get(key), ev[base]["grid"].get(key)
        if ga is None or gb is None:
            return Verdict.NOT_EVALUATED, f"Delta_{_sym(key)}: not defined (no contact)"
        for i, (x, y) in enumerate(zip(ga, gb)):
            ok &= x < y
            parts.append(f"Delta_{_sym(key)}^{i + 1}: {x:.3g} vs {y:.3g}")
    return _v(ok), "proposed vs baseline, 1 ms grid: " + "; ".join(parts)


def judge_table_A_grid(ev):
    """The Table, Scenario A, with the paper's own Delta_p on the 1 ms grid."""
    return _grid_table(ev, "A", "A-baseline", ("position",))


def judge_table_B_grid(ev):
    """The Table, Scenario B, with the paper's own Delta_p and Delta_f (as printed, F_m - F_s) on the 1 ms grid."""
    return _grid_table(ev, "B", "B-baseline-10Fh", ("position", "force"))


def judge_table_A(ev):
    """The Table, Scenario A: the weighted position measure R_p of both joints is smaller than the baseline's."""
    return _table(ev, "A", "A-baseline", ("position",))


def judge_table_B(ev):
    """The Table, Scenario B: R_p and R_f (force reflection) of both joints smaller than the 10 F_h baseline's.

    The evidence text adds R_f with the printed sign (F_m - F_s), which the verdict does not use: the verdict's
    dependence on the sign convention is then visible beside it."""
    v, txt = _table(ev, "B", "B-baseline-10Fh", ("position", "force_reflection"))
    cells = _robust_cells(ev, "B-cac", "B-baseline-10Fh", "force") if _ok(ev, "B-cac", "B-baseline-10Fh") else []
    if cells and all(x is not None and y is not None for _i, x, y in cells):
        txt += "; with the printed sign F_m - F_s: " + "; ".join(
            f"R_f^{i + 1}: {x:.3g} vs {y:.3g}" for i, x, y in cells
        )
    return v, txt


FORCE = ("force",)
GAINS = ("gains",)
BASE = ("baseline_gamma",)
POLE = ("filter_pole",)

#: the paper's claims about its simulations, in the order of its text
CLAIMS: tuple[Claim, ...] = (
    Claim(
        id="theorem",
        text="Title claim and Theorem 1: the estimation errors theta~_m, theta~_s converge to zero "
        "without persistent excitation",
        quote="guarantee parameter convergence without PE condition (abstract); "
        "lim theta~_m = lim theta~_s = 0 (Theorem 1, free motion)",
        runs=("A-cac", "A-cac-exact"),
        criterion=f"both sides' ||theta~||/||theta|| below {CONV_TOL:g} for good by the end of Scenario A (free "
        "motion after the release), law as printed; partial: one side only; the exact variant shown beside",
        judge=judge_theorem,
        settings=FORCE + GAINS,
    ),
    Claim(
        id="sync_10s",
        text="Scenario A: master and slave synchronise around t = 10 s",
        quote="The master and the slave achieve synchronization around the time t = 10 s (5.2)",
        runs=("A-cac",),
        criterion=f"sync time in {SYNC_WINDOW.text()} ({SYNC_WINDOW.reading}); synchronised: "
        f"max_i |q_m^i - q_s^i| < {SYNC_TOL:g} rad for good",
        judge=judge_sync,
        settings=FORCE + GAINS,
    ),
    Claim(
        id="master_A",
        text="Scenario A: the master's estimates converge after t = 2 s, when the force starts",
        quote="the estimate theta_hat_m converges to its real value theta_m after t = 2 s, when the external human "
        "force starts to be exerted (5.2)",
        runs=("A-cac",),
        criterion=f"the master's convergence time in {MASTER_WINDOW.text()} ({MASTER_WINDOW.reading})",
        judge=judge_master_A,
        settings=FORCE + GAINS,
        chosen_from=("the 2 s onset",),
    ),
    Claim(
        id="slave_A",
        text="Scenario A: the slave's estimates converge to the true values",
        quote="Similarly, Figure ... reveals the convergence of the slave's dynamic parameters to their true "
        "values (5.2)",
        runs=("A-cac",),
        criterion=f"the slave's convergence time in {SLAVE_WINDOW.text()} ({SLAVE_WINDOW.reading})",
        judge=judge_slave_A,
        settings=FORCE + GAINS,
    ),
    Claim(
        id="filtered",
        text="Remark: the filtered prediction error can replace e_o (master still converges)",
        quote="the adaptive law ... with filtered torques and filtered regressor Y_iw could be used (the Remark "
        "after eq. update_lambda)",
        runs=("A-cac-filtered", "A-cac-exact-filtered"),
        criterion=f"an observation, not a claim: the master's convergence time in {FILTERED_WINDOW.text()} with "
        "the filtered e_w, exact variant (no z(0) = 0 bias); the law as printed with the filter beside it",
        judge=judge_filtered,
        settings=FORCE + GAINS + POLE,
        kind="remark",
    ),
    Claim(
        id="baseline_no_conv",
        text="Scenario A: the baseline's estimates do not converge",
        quote="the estimates in [Sarras] diverge from the true values almost all the time (5.3)",
        runs=("A-baseline",),
        criterion=f"neither side's ||theta~||/||theta|| stays below {CONV_TOL:g}",
        judge=judge_baseline_no_conv,
        settings=FORCE + BASE,
    ),
    Claim(
        id="slave_better",
        text="The slave's estimates track the true values better than the baseline's (A and B)",
        quote="The slave's dynamic estimates also have a better tracking performance with its true values under "
        "our proposed method (5.3)",
        runs=("A-cac", "A-baseline", "B-cac", "B-baseline-10Fh"),
        criterion="time average of ||theta~_s||/||theta_s|| smaller than the baseline's in A and in B (baseline "
        "with 10 F_h in B, as in the paper's figures)",
        judge=judge_slave_better,
        settings=FORCE + GAINS + BASE,
    ),
    Claim(
        id="contact_release",
        text="Scenario B: contact while the operator pushes; after release the master converges to the slave",
        quote="move forward when the external human force takes action and stop moving "
        "when the slave contact the wall. The master's positions gradually converge to the slave's positions when "
        "the human operator stops exerting forces (5.2)",
        runs=("B-cac",),
        criterion=f"first contact before the operator lets go; 'stop moving': each tip within {STOP_TOL:g} m of "
        f"its contact position until the release; max_i |q_m^i - q_s^i| < {SYNC_TOL:g} rad at the end. Partial: "
        "contact and convergence without the stop",
        judge=judge_contact_then_release,
        settings=FORCE + GAINS,
        chosen_from=("the 6 s duration", "the 100 N amplitude"),
    ),
    Claim(
        id="master_B",
        text="Scenario B: the master's estimates converge very quickly too",
        quote="the master's parameter estimates ... converge to the true values very quickly in both Scenarios (5.3)",
        runs=("B-cac",),
        criterion=f"the master's convergence time in {MASTER_WINDOW.text()}",
        judge=judge_master_B,
        settings=FORCE + GAINS,
        chosen_from=("the 2 s onset",),
    ),
    Claim(
        id="baseline_no_wall",
        text="Scenario B: the baseline driven with F_h does not reach the wall",
        quote="the controller proposed in [Sarras] with the human input ... cannot drive the slave's end effector "
        "moving to the position y = 0.6 m (5.3)",
        runs=("B-baseline",),
        criterion="highest slave tip y below the wall",
        judge=judge_baseline_no_wall,
        settings=FORCE + BASE,
    ),
    Claim(
        id="baseline_10_wall",
        text="Scenario B: with 10 F_h the baseline reaches the wall",
        quote="we have to enlarge the human force ... F_h_bar = 10 F_h (5.3)",
        runs=("B-baseline-10Fh",),
        criterion="the slave touches the wall",
        judge=judge_baseline_10_wall,
        settings=FORCE + BASE,
    ),
    Claim(
        id="table_A",
        text="Table, Scenario A: the proposed method tracks position better than the baseline",
        quote="in Scenario A ... the position tracking performance under our proposed method is better (5.3)",
        runs=("A-cac", "A-baseline"),
        criterion="weighted measure R_p^i = int|q_m^i(t-T_m) - q_s^i| dt / "
        "int|q_m^i(t-T_m)| dt smaller for both joints (the paper's Delta_J is not integrable: see the Delta_J "
        "section)",
        judge=judge_table_A,
        settings=FORCE + GAINS + BASE,
    ),
    Claim(
        id="table_A_grid",
        text="Table, Scenario A, the paper's Delta_p on the 1 ms grid: the proposed method tracks position better",
        quote="in Scenario A ... the position tracking performance under our proposed method is better (5.3)",
        runs=("A-cac", "A-baseline"),
        criterion="the paper's Delta_p^i by the trapezoidal rule on a 1 ms grid smaller for both joints (a "
        "grid-dependent number: Delta_p is not integrable)",
        judge=judge_table_A_grid,
        settings=FORCE + GAINS + BASE,
    ),
    Claim(
        id="table_B",
        text="Table, Scenario B: the proposed method tracks position and force better",
        quote="in Scenario B ... our method still has advantage over [Sarras] (5.3)",
        runs=("B-cac", "B-baseline-10Fh"),
        criterion="weighted measures R_p^i and R_f^i (force reflection, "
        "|F_m + F_s(t-T_s)|) smaller for both joints, baseline with 10 F_h as in the paper",
        judge=judge_table_B,
        settings=FORCE + GAINS + BASE,
    ),
    Claim(
        id="table_B_grid",
        text="Table, Scenario B, the paper's Delta_J on the 1 ms grid: the proposed method "
        "tracks position and force better",
        quote="in Scenario B ... our method still has advantage over [Sarras] (5.3)",
        runs=("B-cac", "B-baseline-10Fh"),
        criterion="the paper's Delta_p^i and Delta_f^i (printed sign, |F_m - F_s(t - T_s)|) by the trapezoidal rule "
        "on a 1 ms grid smaller for both joints, baseline with 10 F_h (grid-dependent numbers: see the grid "
        "convergence table)",
        judge=judge_table_B_grid,
        settings=FORCE + GAINS + BASE,
    ),
)


def judge_all(evidence: dict) -> dict[str, tuple[Verdict, str]]:
    """Every claim of :data:`CLAIMS` judged on ``evidence`` (by run id)."""
    return {c.id: c.judge(evidence) for c in CLAIMS}
