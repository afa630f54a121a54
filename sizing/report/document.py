"""A small document model shared by the HTML and Markdown renderers.

A :class:`Document` is a list of blocks (headings, paragraphs, tables,
figures, key-value sheets). The report builders (:mod:`sizing.report.study`,
:mod:`sizing.report.reproduce`) fill one; :func:`sizing.report.html.render_html`
and :func:`sizing.report.markdown.render_markdown` turn it into text. Figures are
rendered to PNG bytes when they are added, so a document holds no live
matplotlib objects and renders the same way every time.

Values are formatted by the builders (they know the unit and the precision);
cells here are plain text. A table column may be tagged ``"computed"`` or
``"published"`` so both renderers keep model output and published figures
visibly apart (HTML: distinct column classes and colours; Markdown: the column
headers say it).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

#: Column kinds a table may tag (``""`` = plain).
COLUMN_KINDS = ("", "computed", "published", "difference")


@dataclass(frozen=True)
class Heading:
    """Section heading; ``level`` 1 is the title, 2 a section, 3 a subsection."""

    text: str
    level: int = 2

    @property
    def anchor(self) -> str:
        """Identifier for links (lower-case, words joined by ``-``)."""
        return slug(self.text)


@dataclass(frozen=True)
class Paragraph:
    """Plain text; ``kind`` ``"note"`` or ``"warning"`` renders as a boxed remark."""

    text: str
    kind: str = ""


@dataclass(frozen=True)
class BulletList:
    """An unordered list of plain-text items."""

    items: tuple


@dataclass(frozen=True)
class Table:
    """A table of text cells.

    Attributes
    ----------
    columns : header texts.
    rows : tuple of rows, each a tuple of cell texts (same length as ``columns``).
    caption : shown above the table.
    kinds : per column one of :data:`COLUMN_KINDS` (``()`` = all plain).
    notes : footnote text shown below.
    """

    columns: tuple
    rows: tuple
    caption: str = ""
    kinds: tuple = ()
    notes: str = ""

    def __post_init__(self):
        for row in self.rows:
            if len(row) != len(self.columns):
                raise ValueError(f"table '{self.caption}': row {row!r} has {len(row)} cells, "
                                 f"expected {len(self.columns)}")
        if self.kinds and len(self.kinds) != len(self.columns):
            raise ValueError("kinds must have one entry per column")
        for kind in self.kinds:
            if kind not in COLUMN_KINDS:
                raise ValueError(f"unknown column kind {kind!r}")

    def kind(self, j: int) -> str:
        """Kind of column ``j``."""
        return self.kinds[j] if self.kinds else ""


@dataclass(frozen=True)
class Figure:
    """A rendered figure: PNG bytes, a file stem (``name``) and a caption."""

    name: str
    png: bytes
    caption: str
    width_px: int = 0
    height_px: int = 0


@dataclass
class Document:
    """An ordered list of blocks with a title."""

    title: str
    subtitle: str = ""
    blocks: list = field(default_factory=list)

    # ---- building
    def heading(self, text, level=2):
        self.blocks.append(Heading(str(text), int(level)))
        return self

    def paragraph(self, text, kind=""):
        self.blocks.append(Paragraph(str(text), kind))
        return self

    def bullets(self, items):
        self.blocks.append(BulletList(tuple(str(i) for i in items)))
        return self

    def table(self, columns, rows, caption="", kinds=(), notes=""):
        self.blocks.append(Table(tuple(str(c) for c in columns),
                                 tuple(tuple(str(c) for c in r) for r in rows),
                                 str(caption), tuple(kinds), str(notes)))
        return self

    def figure(self, fig, name, caption, dpi=150):
        """Add a matplotlib figure (rendered to PNG now, then closed)."""
        from sizing.report.figures import figure_png
        png, (w, h) = figure_png(fig, dpi=dpi)
        name = slug(name) or f"figure-{len(self.figures()) + 1}"
        if name in {f.name for f in self.figures()}:
            name = f"{name}-{len(self.figures()) + 1}"
        self.blocks.append(Figure(name, png, str(caption), w, h))
        return self

    # ---- queries
    def figures(self):
        """The figures in order."""
        return [b for b in self.blocks if isinstance(b, Figure)]

    def sections(self):
        """The level-2 headings (table of contents)."""
        return [b for b in self.blocks if isinstance(b, Heading) and b.level == 2]


def slug(text: str) -> str:
    """``"Pareto front (mass)"`` -> ``"pareto-front-mass"``."""
    return re.sub(r"[^a-z0-9]+", "-", str(text).lower()).strip("-")


def fmt(value, digits=3, unit=""):
    """Format a number with ``digits`` significant digits (``-`` for None/NaN)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value) if value is not None else "-"
    if v != v:  # NaN
        return "-"
    if v in (float("inf"), float("-inf")):
        text = "inf" if v > 0 else "-inf"
    elif v == 0:
        text = "0"
    elif abs(v) >= 1e7 or abs(v) < 1e-3:
        text = f"{v:.{max(digits - 1, 0)}e}"
    elif abs(v) >= 10 ** digits:
        text = f"{v:.0f}"
    else:
        text = f"{v:.{digits}g}"
    return f"{text} {unit}".strip() if unit else text
