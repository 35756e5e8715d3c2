"""Tree diagrams with the paper's symbols: Graphviz DOT, a self-made SVG, and Mermaid.

    text = draw(doc, "svg")                              # or "dot", "mermaid", "md"
    draw_file("trees/auv_mission.xml", "tree.svg", trace="run.jsonl")   # btrun draw

The notation is the paper's (Section II): Sequence "→", Fallback "?",
Parallel "⇉" as small control boxes, decorators "◇" with what they do
("◇ Timeout 10 s"), actions as boxes, conditions as stadiums (ovals), and
SubTrees as boxes with double side bars.  Control boxes also name the exact
BT.CPP node ID, because BT.CPP has two of each (the paper's memoryless "→" is
`ReactiveSequence`; plain `Sequence` resumes at its running child).

Whether a leaf is a condition or an action comes from, in order: the explicit
XML form (`<Condition ID=...>`), the file's `<TreeNodesModel>`, the registry
(built-ins and loaded plugins), and last a guess from the ID (`IsX`, `HasX`,
`NoX`, ... are conditions).

The SVG layout is a plain layered tidy tree computed here (no Graphviz binary
needed): each subtree is as wide as its children side by side, each parent is
centred over its children, each depth level is one row.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from xml.sax.saxutils import escape, quoteattr

from ..core.model import child_labels  # trace paths and drawn paths name children alike
from ..core.model import Document, NodeSpec
from .outline import SYMBOLS

#: output formats and the file extensions `draw_file` maps to them
FORMATS = ("dot", "svg", "mermaid", "md")
LAYOUTS = ("tb", "lr")
EXTENSIONS = {".svg": "svg", ".dot": "dot", ".gv": "dot", ".md": "md", ".mmd": "mermaid"}

#: status -> (fill, stroke) for nodes coloured from a trace
STATUS_COLORS = {
    "SUCCESS": ("#c8e6c9", "#2e7d32"),
    "FAILURE": ("#ffcdd2", "#c62828"),
    "RUNNING": ("#fff3c4", "#f9a825"),
    "HALTED": ("#fff8e1", "#f9a825"),
    "SKIPPED": ("#eeeeee", "#9e9e9e"),
    "IDLE": ("#ffffff", "#9e9e9e"),
}
#: kind -> (fill, stroke) when no status is known
KIND_COLORS = {
    "Control": ("#eceff1", "#37474f"),
    "Decorator": ("#f3e5f5", "#6a1b9a"),
    "Action": ("#e3f2fd", "#1565c0"),
    "Condition": ("#e8f5e9", "#2e7d32"),
    "SubTree": ("#fff8e1", "#ef6c00"),
}

_PLAIN_CONTROLS = {"Sequence", "Fallback", "Parallel"}
_CONDITION_PREFIX = re.compile(r"^(Is|Has|Are|Can|Check|No|Not|At|In|Above|Below|Within)[A-Z0-9_]")


# ---------------------------------------------------------------------------------------
# the view tree: what every output format draws
# ---------------------------------------------------------------------------------------

@dataclass
class _View:
    key: str  # n1, n2, ... (unique, safe in every format)
    kind: str
    title: str  # the main line
    details: list[str]  # smaller lines under it
    path: str
    spec: NodeSpec
    status: str | None = None
    children: list["_View"] = field(default_factory=list)
    # layout (SVG)
    w: float = 0.0
    h: float = 0.0
    x: float = 0.0  # centre
    y: float = 0.0  # top
    left: float = 0.0  # of the subtree's box
    bw: float = 0.0  # the subtree's box
    bh: float = 0.0
    rows: list = field(default_factory=list)  # children, row by row (top-down wrapping)


def _seconds(ms: str) -> str:
    try:
        s = float(ms) / 1000.0
    except ValueError:
        return ms + " ms"  # a blackboard reference like {timeout}
    if s >= 120 and s % 60 == 0:
        return f"{s / 60:g} min"
    return f"{s:g} s"


def _decorator_text(spec: NodeSpec) -> tuple[str, list[str]]:
    """What a decorator does, in a few words ("Timeout 10 s"), and the ports it did not say."""
    p = dict(spec.ports)
    i = spec.id
    if i == "Timeout" and "msec" in p:
        return f"Timeout {_seconds(p.pop('msec'))}", _port_lines(p)
    if i == "Delay" and "delay_msec" in p:
        return f"Delay {_seconds(p.pop('delay_msec'))}", _port_lines(p)
    if i == "RetryUntilSuccessful" and "num_attempts" in p:
        return f"Retry ×{p.pop('num_attempts')}", _port_lines(p)
    if i == "Repeat" and "num_cycles" in p:
        return f"Repeat ×{p.pop('num_cycles')}", _port_lines(p)
    if i == "Precondition" and "if" in p:
        return f"if {p.pop('if')}", _port_lines(p)
    return i, _port_lines(p)


def _port_lines(ports: dict[str, str], limit: int = 3) -> list[str]:
    out = []
    for k, v in list(ports.items())[:limit]:
        text = f"{k}={v}"
        out.append(text if len(text) <= 32 else text[:31] + "…")
    if len(ports) > limit:
        out.append(f"+{len(ports) - limit} more")
    return out


class _Builder:
    def __init__(self, doc: Document, registry, statuses: dict[str, str] | None, expand: bool,
                 depth: int | None = None):
        self.doc = doc
        self.registry = registry
        self.statuses = statuses or {}
        self.expand = expand
        self.depth = depth  # SubTrees deeper than this stay one box
        self.count = 0

    def kind(self, spec: NodeSpec) -> str:
        if spec.id == "SubTree":
            return "SubTree"
        if spec.kind_hint in ("Action", "Condition", "Control", "Decorator"):
            return spec.kind_hint
        model = self.doc.models.get(spec.id)
        if model is not None and model.kind in KIND_COLORS:
            return model.kind
        if self.registry is not None:
            nt = self.registry.get(spec.id)
            if nt is not None:
                return nt.kind
        if len(spec.children) > 1:
            return "Control"
        if len(spec.children) == 1:
            return "Decorator"
        return "Condition" if _CONDITION_PREFIX.match(spec.id) else "Action"

    def view(self, spec: NodeSpec, path: str, stack: tuple[str, ...], level: int = 0) -> _View:
        self.count += 1
        kind = self.kind(spec)
        named = spec.name and spec.name != spec.id
        extra = [f"{k}: {v}" if len(v) <= 28 else f"{k}: {v[:27]}…" for k, v in spec.conditions.items()]
        if kind == "Control":
            sym = SYMBOLS.get(spec.id)
            title = (sym or spec.id) + (f" {spec.name}" if named else "")
            details = ([spec.id] if sym else []) + _port_lines(spec.ports)
        elif kind == "Decorator":
            text, rest = _decorator_text(spec)
            title = f"◇ {text}"
            details = ([spec.name or ""] if named else []) + rest
        elif kind == "SubTree":
            title = f"▸ {spec.ref or '?'}"
            details = ([spec.name] if spec.name and spec.name != spec.ref else []) + _port_lines(spec.ports)
        else:
            title = (spec.name or spec.id) if named else spec.id
            details = ([spec.id] if named else []) + _port_lines(spec.ports)
        # by path (from a trace), else by name (a leaf's name defaults to its ID)
        key = spec.name or (spec.id if kind in ("Action", "Condition") else None)
        status = self.statuses.get(path) or (self.statuses.get(key) if key else None)
        v = _View(f"n{self.count}", kind, title, details + extra, path, spec, status)
        kids: list[tuple[NodeSpec, str, tuple[str, ...]]] = []
        if kind == "SubTree":
            tree = self.doc.trees.get(spec.ref or "")
            if self.expand and tree is not None and tree.root is not None and spec.ref not in stack:
                root = tree.root
                if self.depth is not None and level > self.depth:
                    v.details.append(f"+{_count(root)} nodes")  # collapsed by --depth
                else:
                    kids.append((root, f"{path}/{root.name or root.id}", stack + (spec.ref or "",)))
        else:
            for c, label in zip(spec.children, child_labels(spec.children)):
                kids.append((c, f"{path}/{label}", stack))
        v.children = [self.view(c, p, s, level + 1) for c, p, s in kids]
        return v


def _count(spec: NodeSpec) -> int:
    return 1 + sum(_count(c) for c in spec.children)


def _root_view(doc: Document, tree_id: str | None, registry, statuses, expand: bool,
               depth: int | None = None) -> tuple[str, _View]:
    tid = tree_id or doc.main_tree_id() or next(iter(doc.trees), None)
    if tid is None:
        raise ValueError("the document has no trees to draw")
    if tid not in doc.trees:
        raise ValueError(f"no tree '{tid}' in the document (trees: {', '.join(doc.trees)})")
    tree = doc.trees[tid]
    if tree.root is None:
        raise ValueError(f"tree '{tid}' has no root node")
    if registry is None:
        from ..engine.registry import Registry
        registry = Registry()  # the built-ins, so Sequence/Timeout/Script are known
    return tid, _Builder(doc, registry, statuses, expand, depth).view(tree.root, tid, (tid,))


def _walk(v: _View):
    yield v
    for c in v.children:
        yield from _walk(c)


# ---------------------------------------------------------------------------------------
# DOT
# ---------------------------------------------------------------------------------------

_DOT_SHAPES = {"Control": "box", "Decorator": "hexagon", "Action": "box", "Condition": "ellipse",
               "SubTree": "box"}


def _dot_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _colors(v: _View) -> tuple[str, str]:
    if v.status and v.status in STATUS_COLORS:
        return STATUS_COLORS[v.status]
    return KIND_COLORS[v.kind]


def _to_dot(tid: str, root: _View, layout: str = "tb") -> str:
    lines = [f"digraph {_dot_str(tid)} {{",
             f'  graph [rankdir={layout.upper()}, ordering=out, nodesep=0.25, ranksep=0.45, fontname="Helvetica"];',
             '  node [fontname="Helvetica", fontsize=11, style=filled, penwidth=1.2];',
             '  edge [arrowhead=none, color="#607d8b"];']
    for v in _walk(root):
        fill, stroke = _colors(v)
        label = "\n".join([v.title] + v.details)
        attrs = [f"label={_dot_str(label)}", f"shape={_DOT_SHAPES[v.kind]}", f'fillcolor="{fill}"',
                 f'color="{stroke}"', f"tooltip={_dot_str(v.path)}"]
        style = ["filled"]
        if v.kind == "Condition":
            pass
        elif v.kind == "Action":
            style.append("rounded")
        elif v.kind == "SubTree":
            attrs.append("peripheries=2")
        if v.status == "HALTED" or v.status == "SKIPPED":
            style.append("dashed")
        attrs.append(f'style="{",".join(style)}"')
        lines.append(f"  {v.key} [{', '.join(attrs)}];")
    for v in _walk(root):
        for c in v.children:
            lines.append(f"  {v.key} -> {c.key};")
    lines.append("}")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------
# Mermaid
# ---------------------------------------------------------------------------------------

_MERMAID_SHAPES = {"Control": ('["', '"]'), "Decorator": ('{{"', '"}}'), "Action": ('["', '"]'),
                   "Condition": ('(["', '"])'), "SubTree": ('[["', '"]]')}


def _mermaid_text(s: str) -> str:
    # Mermaid entity codes: '#' first, since the others are written with it
    s = s.replace("#", "#35;").replace('"', "#quot;").replace("<", "#lt;").replace(">", "#gt;")
    return s.replace("&", "#amp;").replace("`", "#96;")


def _to_mermaid(tid: str, root: _View, layout: str = "tb") -> str:
    lines = ["flowchart TD" if layout == "tb" else "flowchart LR"]
    used: dict[str, list[str]] = {}
    for v in _walk(root):
        opening, closing = _MERMAID_SHAPES[v.kind]
        text = _mermaid_text(v.title)
        if v.details:
            text += "<br/><small>" + "<br/>".join(_mermaid_text(d) for d in v.details) + "</small>"
        lines.append(f"  {v.key}{opening}{text}{closing}")
        used.setdefault(v.status.lower() if v.status in STATUS_COLORS else v.kind.lower(), []).append(v.key)
    for v in _walk(root):
        for c in v.children:
            lines.append(f"  {v.key} --> {c.key}")
    for cls, keys in used.items():
        fill, stroke = STATUS_COLORS.get(cls.upper()) or KIND_COLORS[cls.capitalize() if cls != "subtree" else "SubTree"]
        dash = ",stroke-dasharray:4 3" if cls in ("halted", "skipped") else ""
        lines.append(f"  classDef {cls} fill:{fill},stroke:{stroke},color:#212121{dash}")
        lines.append(f"  class {','.join(keys)} {cls}")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------
# SVG
# ---------------------------------------------------------------------------------------

_FONT = 13.0
_SMALL = 10.5
_PAD_X, _PAD_Y = 10.0, 6.0
_GAP_X, _GAP_Y = 14.0, 34.0
_MARGIN = 16.0


def _text_width(s: str, size: float) -> float:
    """A width estimate for a sans-serif font (no font metrics needed, generous for safety)."""
    w = 0.0
    for ch in s:
        if ch in "il.,:;|!'ıjtf ":
            w += 0.32
        elif ch in "mwMW@":
            w += 0.88
        elif ch.isupper() or ch in "→⇉◇▸?×…":
            w += 0.68
        else:
            w += 0.56
    return w * size


def _measure(v: _View) -> None:
    title_size = _FONT + (5 if v.kind == "Control" and len(v.title) <= 2 else 0)
    bold = 1.1 if v.kind == "Control" else 1.0  # control titles are bold
    widths = [_text_width(v.title, title_size) * bold] + [_text_width(d, _SMALL) for d in v.details]
    v.w = max(widths) + 2 * _PAD_X + (12 if v.kind in ("Decorator", "SubTree") else 0)
    if v.kind == "Condition":
        v.w += 14
    v.w = max(v.w, 40.0)
    v.h = 2 * _PAD_Y + title_size * 1.15 + len(v.details) * _SMALL * 1.25
    for c in v.children:
        _measure(c)


_TRUNK = 18.0  # room left of wrapped rows for the line that feeds them
_GAP_LR = 36.0  # between a parent and its children in a left-right layout
#: a top-down diagram wraps a node's children into several rows when they are wider than this (px)
WRAP_WIDTH = 1600.0


def _box_tb(v: _View, wrap: float | None) -> None:
    """The size of v's subtree drawn top-down; children that do not fit in `wrap` go on more rows."""
    for c in v.children:
        _box_tb(c, wrap)
    v.rows = []
    if not v.children:
        v.bw, v.bh = v.w, v.h
        return
    limit = max([wrap or float("inf")] + [c.bw for c in v.children])
    rows: list[list[_View]] = [[]]
    width = 0.0
    for c in v.children:
        if rows[-1] and width + _GAP_X + c.bw > limit:
            rows.append([])
            width = 0.0
        width += (_GAP_X if rows[-1] else 0.0) + c.bw
        rows[-1].append(c)
    v.rows = rows
    indent = _TRUNK if len(rows) > 1 else 0.0
    widths = [sum(c.bw for c in r) + _GAP_X * (len(r) - 1) for r in rows]
    v.bw = max(v.w, indent + max(widths))
    v.bh = v.h + sum(_GAP_Y + max(c.bh for c in r) for r in rows)


def _place_tb(v: _View, left: float, top: float) -> None:
    v.x, v.y, v.left = left + v.bw / 2, top, left
    indent = _TRUNK if len(v.rows) > 1 else 0.0
    y = top + v.h + _GAP_Y
    for r in v.rows:
        width = sum(c.bw for c in r) + _GAP_X * (len(r) - 1)
        x = left + indent + (v.bw - indent - width) / 2
        for c in r:
            _place_tb(c, x, y)
            x += c.bw + _GAP_X
        y += max(c.bh for c in r) + _GAP_Y


def _box_lr(v: _View) -> None:
    for c in v.children:
        _box_lr(c)
    v.rows = [v.children] if v.children else []
    if not v.children:
        v.bw, v.bh = v.w, v.h
        return
    kids_h = sum(c.bh for c in v.children) + _GAP_X * (len(v.children) - 1)
    v.bw = v.w + _GAP_LR + max(c.bw for c in v.children)
    v.bh = max(v.h, kids_h)


def _place_lr(v: _View, left: float, top: float) -> None:
    v.x, v.y, v.left = left + v.w / 2, top + (v.bh - v.h) / 2, left
    kids_h = sum(c.bh for c in v.children) + _GAP_X * max(0, len(v.children) - 1)
    y = top + (v.bh - kids_h) / 2
    for c in v.children:
        _place_lr(c, left + v.w + _GAP_LR, y)
        y += c.bh + _GAP_X


def _edges(v: _View, layout: str) -> list[str]:
    """SVG paths from v to its children: elbows, one trunk for wrapped rows."""
    out = []
    if layout == "lr":
        x1, y1 = v.x + v.w / 2, v.y + v.h / 2
        xm = x1 + _GAP_LR / 2
        for c in v.children:
            out.append(f'<path d="M{x1:.1f},{y1:.1f} H{xm:.1f} V{c.y + c.h / 2:.1f} H{c.x - c.w / 2:.1f}"/>')
        return out
    y1 = v.y + v.h
    trunk = v.left + _TRUNK / 2
    for k, r in enumerate(v.rows):
        for c in r:
            ym = c.y - _GAP_Y / 2
            if k == 0:
                out.append(f'<path d="M{v.x:.1f},{y1:.1f} V{ym:.1f} H{c.x:.1f} V{c.y:.1f}"/>')
            else:  # down the trunk at the left, then across to the child
                y0 = v.rows[0][0].y - _GAP_Y / 2
                out.append(f'<path d="M{v.x:.1f},{y1:.1f} V{y0:.1f} H{trunk:.1f} V{ym:.1f} H{c.x:.1f} '
                           f'V{c.y:.1f}"/>')
    return out


def _shape(v: _View, fill: str, stroke: str) -> str:
    x0, y0, w, h = v.x - v.w / 2, v.y, v.w, v.h
    dash = ' stroke-dasharray="5 3"' if v.status in ("HALTED", "SKIPPED") else ""
    common = f'fill="{fill}" stroke="{stroke}" stroke-width="1.4"{dash}'
    if v.kind == "Condition":
        return f'<rect x="{x0:.1f}" y="{y0:.1f}" width="{w:.1f}" height="{h:.1f}" rx="{h / 2:.1f}" {common}/>'
    if v.kind == "Decorator":
        c = min(10.0, h / 2)
        pts = [(x0 + c, y0), (x0 + w - c, y0), (x0 + w, y0 + h / 2), (x0 + w - c, y0 + h), (x0 + c, y0 + h),
               (x0, y0 + h / 2)]
        return '<polygon points="' + " ".join(f"{a:.1f},{b:.1f}" for a, b in pts) + f'" {common}/>'
    if v.kind == "SubTree":
        return (f'<rect x="{x0:.1f}" y="{y0:.1f}" width="{w:.1f}" height="{h:.1f}" {common}/>'
                f'<line x1="{x0 + 6:.1f}" y1="{y0:.1f}" x2="{x0 + 6:.1f}" y2="{y0 + h:.1f}" stroke="{stroke}"/>'
                f'<line x1="{x0 + w - 6:.1f}" y1="{y0:.1f}" x2="{x0 + w - 6:.1f}" y2="{y0 + h:.1f}" '
                f'stroke="{stroke}"/>')
    rx = 3 if v.kind == "Control" else 6
    return f'<rect x="{x0:.1f}" y="{y0:.1f}" width="{w:.1f}" height="{h:.1f}" rx="{rx}" {common}/>'


def _to_svg(tid: str, root: _View, with_legend: bool, layout: str = "tb", wrap: float | None = WRAP_WIDTH) -> str:
    _measure(root)
    top = _MARGIN + 22.0
    if layout == "lr":
        _box_lr(root)
        _place_lr(root, _MARGIN, top)
    else:
        _box_tb(root, wrap)
        _place_tb(root, _MARGIN, top)
    width = max(root.bw + 2 * _MARGIN, 260.0)
    height = top + root.bh + _MARGIN + (26 if with_legend else 0)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
           f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="Helvetica, Arial, DejaVu Sans, sans-serif">',
           f"<title>{escape(tid)}</title>",
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="{_MARGIN}" y="{_MARGIN + 8}" font-size="14" font-weight="bold" fill="#263238">'
           f"BehaviorTree {escape(tid)}</text>",
           '<g class="edges" fill="none" stroke="#607d8b" stroke-width="1.2">']
    for v in _walk(root):
        out += _edges(v, layout)
    out.append("</g>")
    out.append('<g class="nodes">')
    for v in _walk(root):
        fill, stroke = _colors(v)
        tip = f"{v.spec.id} {v.path}" + (f" [{v.status}]" if v.status else "")
        if v.spec.loc is not None and v.spec.loc.line:
            tip += f" ({v.spec.loc.format()})"
        cls = f"node {v.kind.lower()}" + (f" {v.status.lower()}" if v.status else "")
        out.append(f"<g class={quoteattr(cls)} data-path={quoteattr(v.path)}>"
                   f"<title>{escape(tip)}</title>{_shape(v, fill, stroke)}")
        title_size = _FONT + (5 if v.kind == "Control" and len(v.title) <= 2 else 0)
        ty = v.y + _PAD_Y + title_size * 0.95
        weight = ' font-weight="bold"' if v.kind == "Control" else ""
        out.append(f'<text x="{v.x:.1f}" y="{ty:.1f}" font-size="{title_size:g}" text-anchor="middle" '
                   f'fill="#212121"{weight}>{escape(v.title)}</text>')
        dy = ty + _SMALL * 1.3
        for d in v.details:
            out.append(f'<text x="{v.x:.1f}" y="{dy:.1f}" font-size="{_SMALL:g}" text-anchor="middle" '
                       f'fill="#546e7a">{escape(d)}</text>')
            dy += _SMALL * 1.25
        out.append("</g>")
    out.append("</g>")
    if with_legend:
        x, ly = _MARGIN, height - _MARGIN - 6
        out.append('<g class="legend" font-size="11">')
        for st in ("SUCCESS", "FAILURE", "RUNNING", "HALTED", "SKIPPED"):
            fill, stroke = STATUS_COLORS[st]
            out.append(f'<rect x="{x:.1f}" y="{ly - 10:.1f}" width="14" height="12" fill="{fill}" stroke="{stroke}"/>'
                       f'<text x="{x + 18:.1f}" y="{ly:.1f}" fill="#37474f">{st.lower()}</text>')
            x += 30 + _text_width(st.lower(), 11)
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------

def draw(doc: Document, out_format: str, *, tree_id: str | None = None, expand_subtrees: bool = True,
         statuses: dict[str, str] | None = None, registry=None, layout: str = "tb", depth: int | None = None,
         wrap: float | None = WRAP_WIDTH) -> str:
    """The diagram of one tree (default: the main tree) as text: "dot", "svg", "mermaid" or "md"
    (Mermaid in a fenced block).  `statuses` ({node path or name: status}) colours the nodes.

    `layout`: "tb" (top-down) or "lr" (left-right). `depth`: SubTrees more than `depth` levels
    below the root are drawn as one box (saying how many nodes they hold). `wrap` (SVG, top-down):
    children wider than this many pixels go on several rows (None: one row, however wide)."""
    fmt = out_format.lower().lstrip(".")
    fmt = {"mmd": "mermaid", "gv": "dot"}.get(fmt, fmt)
    if fmt not in FORMATS:
        raise ValueError(f"unknown diagram format '{out_format}' (use one of: {', '.join(FORMATS)})")
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout '{layout}' (use one of: {', '.join(LAYOUTS)})")
    tid, root = _root_view(doc, tree_id, registry, statuses, expand_subtrees, depth)
    if fmt == "dot":
        return _to_dot(tid, root, layout)
    if fmt == "svg":
        return _to_svg(tid, root, with_legend=bool(statuses), layout=layout, wrap=wrap)
    text = _to_mermaid(tid, root, layout)
    return f"```mermaid\n{text}```\n" if fmt == "md" else text


def statuses_from_trace(records: list[dict]) -> dict[str, str]:
    """{node path: last status} from a trace's status records.  A node halted while running
    is "HALTED"; a later plain reset to IDLE does not hide the status it last returned."""
    out: dict[str, str] = {}
    for r in records:
        if r.get("type") != "status" or "path" not in r:
            continue
        new = r.get("new")
        if new is None:
            continue  # not a status record of this trace format
        if new == "IDLE":
            if r.get("old") == "RUNNING":
                out[r["path"]] = "HALTED"
            continue
        out[r["path"]] = new
    return out


def draw_file(tree_path: str, out_path: str, *, tree_id: str | None = None, trace: str | None = None,
              registry=None, expand_subtrees: bool = True, layout: str = "tb", depth: int | None = None,
              wrap: float | None = WRAP_WIDTH, include_roots=()) -> None:
    """`btrun draw FILE -o OUT`: the format from OUT's extension (.svg .dot .gv .md .mmd).
    `include_roots`: folders besides the tree's own whose files its includes may name."""
    ext = os.path.splitext(out_path)[1].lower()
    fmt = EXTENSIONS.get(ext)
    if fmt is None:
        got = f"'{ext}'" if ext else "no extension"
        raise ValueError(f"cannot draw to '{out_path}': {got} is not a diagram format "
                         f"(use {', '.join(EXTENSIONS)})")
    text = to_text(tree_path, fmt, tree_id=tree_id, trace=trace, registry=registry, expand_subtrees=expand_subtrees,
                   layout=layout, depth=depth, wrap=wrap, include_roots=include_roots)
    from ..core.safewrite import write_text
    write_text(out_path, text)


def to_text(tree_path: str, fmt: str, *, tree_id: str | None = None, trace: str | None = None,
            registry=None, expand_subtrees: bool = True, layout: str = "tb", depth: int | None = None,
            wrap: float | None = WRAP_WIDTH, include_roots=()) -> str:
    """`btrun draw FILE [--format FMT]`: the diagram of the tree file as text (`draw`'s formats)."""
    from ..formats import load_file

    doc = load_file(tree_path, include_roots=include_roots)
    if expand_subtrees:
        from ..formats.expansion import check_expansion
        check_expansion(doc, tree_id or doc.main_tree_id())
    statuses = None
    if trace:
        from ..engine.trace import read_jsonl
        statuses = statuses_from_trace(read_jsonl(trace))
    return draw(doc, fmt, tree_id=tree_id, expand_subtrees=expand_subtrees, statuses=statuses, registry=registry,
                layout=layout, depth=depth, wrap=wrap)


__all__ = ["draw", "draw_file", "to_text", "statuses_from_trace", "FORMATS", "LAYOUTS", "WRAP_WIDTH", "EXTENSIONS", "STATUS_COLORS", "KIND_COLORS"]
