"""The paper's equation and figure numbers, by the labels of its source.

The documents cite the paper's equations and figures by number, as a reader of the paper finds them; the numbers
were read off the paper's source by counting its numbered displays (``equation``, ``align`` and ``eqnarray`` rows
without ``\\nonumber``, nested environments counted once) and its ``figure`` environments in order.  Its Proposition
reuses the label ``eq:LMI_PI`` of the Theorem's Π for its Ξ (an erratum); Ξ is cited here as ``LMI_XI``.
"""

from __future__ import annotations

import re

#: label (without ``eq:``) -> the paper's equation number
EQUATIONS: dict[str, str] = {
    "master": "1",
    "slave": "2",
    "regeressor": "3",
    "BoundofDelay": "4",
    "BoundofDelaysderivative": "5",
    "dem": "10",
    "des": "11",
    "eta_m": "12",
    "eta_s": "13",
    "linearparametrization": "14",
    "taum": "15",
    "taus": "16",
    "closeddynamics": "17",
    "updatelaw_m": "18",
    "updatelaw_z": "19",
    "update_P": "20",
    "update_lambda": "21",
    "predictionerror_m": "22",
    "predictionerror_s": "23",
    "LMI_PI": "27",
    "V": "29",
    "V1": "30",
    "V2": "31",
    "V3": "32",
    "V4": "33",
    "e": "34",
    "dotV": "35",
    "LMI_XI": "36",
    "barV": "37",
}
#: labels of unnumbered displays: how to find them
UNNUMBERED = {"dbarV": "the unnumbered display after eq. (37)"}
#: figure label (without ``fig:``) -> the paper's figure number (with the panel of a subfigure)
FIGURES: dict[str, str] = {
    "fhy_free": "1",
    "pos_link_free": "2",
    "pos_link1_free": "2(a)",
    "pos_link_contact": "3",
    "pos_xy_contact": "4",
    "noparaconverge_pos_y_free": "5",
    "theta_m_free": "6",
    "theta_m_free_CAC": "6(a)",
    "theta_m_free_17": "6(b)",
    "theta_s_free": "7",
    "theta_s_free_CAC": "7(a)",
    "theta_s_free_17": "7(b)",
    "theta_m_contact": "8",
    "theta_m_contact_CAC": "8(a)",
    "theta_m_contact_17": "8(b)",
    "theta_s_contact": "9",
    "theta_s_contact_CAC": "9(a)",
    "theta_s_contact_17": "9(b)",
}

_EQ = re.compile(r"\b(eqs?|Eqs?)\.\s*\(?([A-Za-z_]\w*)\)?(?:\s*[-–]\s*\(([A-Za-z_]\w*)\))?")
_FIG = re.compile(r"\b(Figs?)\.\s*`?([a-z][A-Za-z0-9_]*)`?")


def _eq_number(label: str) -> str | None:
    return EQUATIONS.get(label)


def cite_numbers(text: str) -> str:
    """``text`` with the paper's equation and figure labels replaced by its numbers.

    Examples
    --------
    >>> cite_numbers("eqs. (taum)-(update_lambda) and eq. (dotV); Fig. fhy_free")
    'eqs. (15)–(21) and eq. (35); Fig. 1'
    """

    def eq(m: re.Match) -> str:
        word, a, b = m.group(1), m.group(2), m.group(3)
        if a in UNNUMBERED and b is None:
            return UNNUMBERED[a]
        na = _eq_number(a)
        if na is None or (b is not None and _eq_number(b) is None):
            return m.group(0)
        return f"{word}. ({na})" + (f"–({_eq_number(b)})" if b else "")

    def fig(m: re.Match) -> str:
        n = FIGURES.get(m.group(2))
        return m.group(0) if n is None else f"{m.group(1)}. {n}"

    return _FIG.sub(fig, _EQ.sub(eq, text))


__all__ = ["EQUATIONS", "FIGURES", "cite_numbers"]
