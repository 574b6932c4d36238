"""A small document model: one list of blocks rendered both as LaTeX and as Markdown.

Writers add sections, running text, tables, displays and figures to a :class:`Doc`; the ``.tex``
and ``.md`` files they write are two renderings of the same blocks, so the PDF and its Markdown
twin never say different things.  Running text is typeset by :mod:`.prose` (LaTeX math in the
PDF, Unicode in Markdown); tables use booktabs in LaTeX.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

from . import latex as ltx
from .mathlayout import Display
from .prose import to_latex, to_unicode
from .tables import booktabs_table, markdown_table


def column_kinds(spec: str) -> list[str]:
    """The column letters of a ``tabular`` specification: ``"lL{3cm}r@{}c"`` → ``['l', 'L', 'r', 'c']``."""
    out, i = [], 0
    while i < len(spec):
        ch = spec[i]
        if ch in "@>!<":  # inter-column material and array-package decorations: skip their argument
            i = _skip_group(spec, i + 1)
            continue
        if ch in "lrcpLmb":
            out.append(ch)
            i += 1
            if i < len(spec) and spec[i] == "{":
                i = _skip_group(spec, i)
            continue
        i += 1
    return out


def _skip_group(spec: str, i: int) -> int:
    if i >= len(spec) or spec[i] != "{":
        return i
    depth = 0
    for j in range(i, len(spec)):
        depth += (spec[j] == "{") - (spec[j] == "}")
        if depth == 0:
            return j + 1
    return len(spec)


#: a sentence ends at a full stop followed by a capital (or the end), not after an abbreviation or inside a number
_SENTENCE_END = re.compile(
    r"(?<!\bFig)(?<!\bFigs)(?<!\beq)(?<!\beqs)(?<!\be\.g)(?<!\bi\.e)(?<!\bcf)(?<!\bvs)"
    r"(?<!\bet al)\.(?=\s+[A-Z(]|\s*$)"
)


def alt_text(caption: str) -> str:
    """A figure's alternative text: the caption's first sentence, plain (brackets escaped for Markdown).

    Examples
    --------
    >>> alt_text("Scenario B (slave against a wall at y = 0.6 m): positions. Dotted: the wall.")
    'Scenario B (slave against a wall at y = 0.6 m): positions'
    >>> alt_text("Inputs (the paper's Fig. fhy_free leaves them open). Right: delays")
    "Inputs (the paper's Fig. fhy_free leaves them open)"
    """
    m = _SENTENCE_END.search(caption)
    first = caption[: m.start()] if m else caption.rstrip(".")
    return first.replace("[", "\\[").replace("]", "\\]").strip()


@dataclass
class Doc:
    """Blocks of a document; :meth:`render_latex` and :meth:`render_markdown` write it out."""

    title: str
    blocks: list[tuple[str, str]] = field(default_factory=list)  # (latex, markdown)

    def raw(self, latex: str = "", markdown: str = "") -> Doc:
        """LaTeX and Markdown given as they are."""
        self.blocks.append((latex, markdown))
        return self

    def section(self, title: str, level: int = 1) -> Doc:
        """A numbered section (``level`` 1) or subsection (2); ``title`` is running text."""
        cmd = {1: "section", 2: "subsection", 3: "paragraph"}[level]
        return self.raw(rf"\{cmd}{{{to_latex(title)}}}" + "\n", "#" * (level + 1) + " " + to_unicode(title) + "\n")

    def text(self, prose: str) -> Doc:
        """A paragraph of running text (formulas in ASCII stand-ins or Unicode become mathematics)."""
        return self.raw(to_latex(prose) + "\n", to_unicode(prose, markdown=True) + "\n")

    def both(self, latex: str, markdown: str) -> Doc:
        """A paragraph written twice by hand (when the two forms differ beyond what prose does)."""
        return self.raw(latex + "\n", markdown + "\n")

    def math(self, display: Display) -> Doc:
        return self.raw(display.latex, display.markdown)

    def items(self, entries: Sequence[str], *, numbered: bool = False) -> Doc:
        """A list of running-text items."""
        env = "enumerate" if numbered else "itemize"
        tex = [rf"\begin{{{env}}}"] + [rf"\item {to_latex(e)}" for e in entries] + [rf"\end{{{env}}}"]
        md = [(f"{k}. " if numbered else "- ") + to_unicode(e, markdown=True) for k, e in enumerate(entries, 1)]
        return self.raw("\n".join(tex) + "\n", "\n".join(md) + "\n")

    def table(
        self,
        headers: Sequence[str],
        rows: Sequence[Sequence[object]],
        *,
        caption: str,
        align: str,
        md_align: str | None = None,
        groups: Sequence[tuple[str, int]] | None = None,
        size: str = "small",
        notes: str = "",
        long: bool = False,
        label: str = "",
        md_headers: Sequence[str] | None = None,
        placement: str = "here",
    ) -> Doc:
        """A table: booktabs in LaTeX (caption above, ``notes`` below), GitHub Markdown otherwise.

        ``align`` is the ``tabular`` specification; ``md_align`` (``l``/``r``/``c`` per column)
        defaults to left for text columns and right for ``r`` columns.  Cells may be
        ``(latex, unicode)`` pairs typeset already.  ``placement="here"`` (default) keeps the table
        where it stands; a float placement (``"tbp"``) lets LaTeX move it.
        """
        tex = booktabs_table(
            headers,
            rows,
            caption=caption,
            label=label,
            align=align,
            groups=groups,
            size=size,
            notes=notes,
            long=long,
            placement=placement,
        )
        if md_align is None:
            md_align = "".join("r" if c == "r" else "c" if c == "c" else "l" for c in column_kinds(align))
        heads = list(md_headers or headers)
        if groups and md_headers is None:  # Markdown has no spanning header row: prefix the group titles
            flat = []
            for title, span in groups:
                flat += [title] * span
            heads = [f"{g}: {h}" if g else h for g, h in zip(flat, headers)]
        md = f"**{to_unicode(caption, markdown=True)}**\n\n" + markdown_table(heads, rows, md_align)
        if notes:
            md += "\n" + to_unicode(notes, markdown=True) + "\n"
        return self.raw(tex, md)

    def figure(self, name: str, caption: str, *, width: str = "page", label: str = "") -> Doc:
        """A figure: ``name.pdf`` in LaTeX (vector), ``name.png`` in Markdown; ``caption`` is running text."""
        tex = ltx.figure(f"{name}.pdf", to_latex(caption), label=label, width=width)
        md = f"![{alt_text(to_unicode(caption))}]({name}.png)\n\n*{to_unicode(caption, markdown=True)}*\n"
        return self.raw(tex, md)

    def render_latex(self, *, preamble_title: str | None = None) -> str:
        """The standalone LaTeX document."""
        title = to_latex(self.title) if preamble_title is None else preamble_title
        return ltx.document("\n".join(b[0] for b in self.blocks if b[0]), title=title)

    def render_markdown(self) -> str:
        """The Markdown document."""
        return "\n".join([f"# {to_unicode(self.title, markdown=True)}", ""] + [b[1] for b in self.blocks if b[1]])
