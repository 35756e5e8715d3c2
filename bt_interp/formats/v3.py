"""BT.CPP v3 files: find every v3 construct (`detect`) and rewrite what is unambiguous (`convert`).

A v3 file often loads in v4 without complaint and means something else: the
classic case is a SubTree remap without braces, `<SubTree ID="T" goal="target"/>`,
which in v3 connects the subtree's `goal` to the parent's `target` entry and in
v4 passes the text "target".  Each construct is reported at its line with the
v4 replacement; `convert` applies the replacement when the v4 meaning is
exactly the v3 one and reports what it had to leave alone.

Constructs (v3 -> v4):

* no `BTCPP_format` / `BTCPP_format="3"` -> `BTCPP_format="4"`
* `SequenceStar` -> `SequenceWithMemory`
* `SubTreePlus` (`__autoremap`) -> `SubTree` (`_autoremap`)
* `SubTree` remaps without braces (v3 files only) -> `port="{key}"`;
  `__shared_blackboard="true"` has no exact v4 equivalent (`_autoremap` is close)
* `BlackboardCheckInt/Double/String/Bool` -> a ReactiveSequence/ReactiveFallback
  with a `ScriptCondition` (the check is repeated every tick, as in v3)
* `RetryUntilSuccesful` (v3 spelling) -> `RetryUntilSuccessful`
* `Parallel success_threshold/failure_threshold` -> `success_count/failure_count`
* `ManualSelector` (v3/Groot1 only): no v4 equivalent
"""

from __future__ import annotations

import re

from ..core.errors import Diagnostic, printable
from ..core.model import Document, NodeSpec, SourceLoc

RENAMES = {
    "SequenceStar": "SequenceWithMemory",
    "SubTreePlus": "SubTree",
    "RetryUntilSuccesful": "RetryUntilSuccessful",
}
CHECKS = {"BlackboardCheckInt": "int", "BlackboardCheckDouble": "double", "BlackboardCheckString": "string",
          "BlackboardCheckBool": "bool"}
PARALLEL_PORTS = {"success_threshold": "success_count", "failure_threshold": "failure_count"}
NO_EQUIVALENT = {"ManualSelector": "there is no v4 node: choose the branch with a Switch or a script"}
#: v3 element names the XML reader reads as SubTree nodes (their ID attribute names the tree); the
#: reader keeps its own copy of this name (`formats.xml.SUBTREE_TAGS`: v3 imports the reader)
SUBTREE_TAGS = ("SubTreePlus",)

_KEY = re.compile(r"^\{([A-Za-z_][A-Za-z0-9_]*)\}$")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _is_v4(doc: Document) -> bool:
    return doc.format_version == "4"


def _diag(message: str, loc: SourceLoc | None, hint: str | None, severity: str = "error") -> Diagnostic:
    return Diagnostic(message, loc, hint, severity=severity, code="v3")


#: the node IDs `_scan` looks at (every other node is v4 as it stands)
LOOKED_AT = frozenset(RENAMES) | frozenset(CHECKS) | frozenset(NO_EQUIVALENT) | {"Parallel", "SubTree"}


def _walk(doc: Document) -> list[NodeSpec]:
    """The nodes `_scan` looks at, in file order: preorder, with an explicit stack (no recursion
    however deep, and no node's location is computed to order them)."""
    out = []
    looked_at = LOOKED_AT
    for tree in doc.trees.values():
        if tree.root is None:
            continue
        stack = [tree.root]
        pop, push = stack.pop, stack.extend
        while stack:
            node = pop()
            if node.id in looked_at:
                out.append(node)
            if node.children:
                push(reversed(node.children))
    return out


def _format_diag(doc: Document) -> Diagnostic | None:
    loc = doc.loc or SourceLoc(doc.path, 1, 1)
    if doc.source_format != "xml":
        # YAML: btcpp_format may be left out, but another version than 4 is refused as in XML
        # (`convert` would write XML that says BTCPP_format="3"); the reader put `loc` at the value
        if doc.format_version is None or str(doc.format_version).strip() == "4":
            return None
        shown = printable(str(doc.format_version))[:40]
        return _diag(f"btcpp_format: {shown}: this is not a BT.CPP v4 file", loc,
                     "v4 tree files say btcpp_format: 4 (BT.CPP v3 files are XML; `btrun convert --from-v3` "
                     "rewrites them)")
    if doc.format_version is None:
        return _diag("<root> has no BTCPP_format: this may be a BT.CPP v3 file", loc,
                     'add BTCPP_format="4" once the file is v4 (`btrun convert --from-v3` does both)', "warning")
    if doc.format_version != "4":
        return _diag(f'BTCPP_format="{doc.format_version}": this is not a BT.CPP v4 file', loc,
                     'v4 files say BTCPP_format="4"; `btrun convert --from-v3` rewrites v3 files')
    return None


def _check_script(node: NodeSpec, kind: str) -> tuple[str, str] | None:
    """(script comparing A and B, status on mismatch) for a BlackboardCheck node, or None when ambiguous."""
    a, b = node.ports.get("value_A"), node.ports.get("value_B")
    mismatch = node.ports.get("return_on_mismatch", "FAILURE") or ""
    if a is None or b is None or mismatch not in ("FAILURE", "SUCCESS") or set(node.ports) - {
            "value_A", "value_B", "return_on_mismatch"}:
        return None

    def operand(v: str) -> str | None:
        m = _KEY.match(v)
        if m:
            return m.group(1)
        if kind == "string":
            return None if "'" in v or "\n" in v else f"'{v}'"
        if kind == "int":
            return v if re.fullmatch(r"[+-]?\d+", v) else None
        if kind == "double":
            try:
                float(v)
            except ValueError:
                return None
            return v
        return v if v in ("true", "false") else None

    left, right = operand(a), operand(b)
    if left is None or right is None or (not _KEY.match(a) and not _KEY.match(b)):
        return None
    op = "==" if mismatch == "FAILURE" else "!="
    return f"{left} {op} {right}", mismatch


def _scan(doc: Document, fix: bool, nodes: list[NodeSpec] | None = None) -> list[Diagnostic]:
    """The v3 constructs at `nodes` (default: every node `_walk` finds, in file order)."""
    diags: list[Diagnostic] = []
    v3_file = not _is_v4(doc) and doc.source_format == "xml"
    for node in (_walk(doc) if nodes is None else nodes):
        nid = node.id
        if nid in RENAMES:
            new = RENAMES[nid]
            if nid == "SequenceStar":
                msg = "SequenceStar is the v3 name of SequenceWithMemory"
                sev = "warning"  # BT.CPP 4 still accepts the old name
            elif nid == "SubTreePlus":
                msg = "SubTreePlus is v3: in v4 SubTree itself remaps {key} ports and passes literals"
                sev = "error"
            else:
                msg = "RetryUntilSuccesful is the v3 spelling of RetryUntilSuccessful"
                sev = "error"
            if fix:
                node.id = new
                if nid == "SubTreePlus" and "__autoremap" in node.meta:
                    node.meta["_autoremap"] = node.meta.pop("__autoremap")
                diags.append(_diag(f"converted {nid} to {new}", node.loc, None, "warning"))
            else:
                diags.append(_diag(msg, node.loc, f"use {new}" + (" (and _autoremap instead of __autoremap)"
                                                            if nid == "SubTreePlus" else "")
                                   + "; `btrun convert --from-v3` rewrites the file", sev))
            if nid == "SubTreePlus":
                continue
        if nid in CHECKS:
            conv = _check_script(node, CHECKS[nid])
            if fix and conv is not None and len(node.children) == 1:
                script, mismatch = conv
                control = "ReactiveSequence" if mismatch == "FAILURE" else "ReactiveFallback"
                cond = NodeSpec("ScriptCondition", node.loc, ports={"code": script})
                node.id = control
                node.kind_hint = None
                node.ports = {}
                node.children = [cond] + node.children
                diags.append(_diag(f"converted {nid} to {control} with ScriptCondition \"{script}\"", node.loc, None,
                                   "warning"))
            else:
                example = conv[0] if conv else "key == value"
                hint = (f'v4 has no BlackboardCheck: use <ReactiveSequence><ScriptCondition code="{example}"/>'
                        f"<child/></ReactiveSequence> (a Precondition checks only before the child starts)")
                msg = f"{nid} is v3 (removed in v4)"
                if fix:
                    msg += "; not converted: the values or return_on_mismatch cannot be translated exactly"
                diags.append(_diag(msg, node.loc, hint))
        if nid == "Parallel":
            old = [p for p in PARALLEL_PORTS if p in node.ports]
            if old:
                if fix:
                    node.ports = {PARALLEL_PORTS.get(k, k): v for k, v in node.ports.items()}
                    diags.append(_diag("converted Parallel " + ", ".join(old) + " to "
                                       + ", ".join(PARALLEL_PORTS[p] for p in old), node.loc, None, "warning"))
                else:
                    for p in old:
                        diags.append(_diag(f"Parallel port '{p}' is v3", node.attr_loc(p),
                                           f"v4 calls it {PARALLEL_PORTS[p]}"))
        if nid in NO_EQUIVALENT:
            diags.append(_diag(f"{nid} is a v3 node", node.loc, NO_EQUIVALENT[nid]))
        if nid == "SubTree":
            shared = node.meta.get("__shared_blackboard")
            if shared is not None:
                if shared.strip().lower() in ("false", "0") and fix:
                    del node.meta["__shared_blackboard"]
                    diags.append(_diag("removed __shared_blackboard=\"false\" (v4 subtrees are isolated by default)",
                                       node.loc, None, "warning"))
                elif shared.strip().lower() in ("false", "0"):
                    diags.append(_diag("__shared_blackboard is v3", node.attr_loc("__shared_blackboard"),
                                       "v4 subtrees are isolated by default: remove it", "warning"))
                else:
                    diags.append(_diag(
                        "__shared_blackboard=\"true\" is v3 and has no exact v4 equivalent",
                        node.attr_loc("__shared_blackboard"),
                        "v4 SubTree _autoremap=\"true\" connects ports to entries of the same name; "
                        "or remap each port: port=\"{key}\""))
            shared_true = shared is not None and shared.strip().lower() not in ("false", "0")
            if v3_file and not shared_true:  # a shared-blackboard v3 SubTree ignored its remaps
                for port, value in list(node.ports.items()):
                    if _KEY.match(value) or not _IDENT.match(value):
                        continue
                    if fix:
                        node.ports[port] = "{" + value + "}"
                        diags.append(_diag(f"converted SubTree remap {port}=\"{value}\" to {port}=\"{{{value}}}\"",
                                           node.attr_loc(port), None, "warning"))
                    else:
                        diags.append(_diag(
                            f"SubTree remap without braces: in v3 {port}=\"{value}\" connected port '{port}' "
                            f"to the entry '{value}'; in v4 it passes the text \"{value}\"",
                            node.attr_loc(port), f'write {port}="{{{value}}}" to keep the v3 meaning', "warning"))
    return diags


def explain(doc: Document, diags: list[Diagnostic], nodes: list[NodeSpec] | None = None) -> list[Diagnostic]:
    """`diags` (schema and rule problems) with the v3 constructs of `doc` put first: a problem at the
    location of a v3 error is that construct seen by a v4 rule, so only the v3 diagnostic, which names
    the v4 replacement, is kept.  The one place v3 knowledge meets the v4 rules (`bt_interp.loading.validation`).

    `nodes`: the document's nodes whose ID is in `LOOKED_AT`, when the caller's walk collected them."""
    def key(d: Diagnostic):
        return (d.loc.file, d.loc.line, d.loc.col) if d.loc else None

    found = detect(doc, nodes)
    if not found:
        return list(diags)
    # only a v3 *error* stands for the v4 problems at its place: beside a v3 warning (SequenceStar,
    # which v4 still runs) a v4 problem is still reported
    at = {key(d) for d in found if d.loc and d.severity == "error"}
    first = sorted(found, key=lambda d: (d.loc.line or 0, d.loc.col or 0) if d.loc else (0, 0))
    return first + [d for d in diags if key(d) not in at]


def detect(doc: Document, nodes: list[NodeSpec] | None = None) -> list[Diagnostic]:
    """Every v3 construct in the document, located, with its v4 replacement (code "v3"); `nodes`:
    the nodes to look at, when already collected (default: a walk of every tree)."""
    diags = []
    fd = _format_diag(doc)
    if fd is not None:
        diags.append(fd)
    diags.extend(_scan(doc, fix=False, nodes=nodes))
    return diags


def convert(text: str, path: str | None = None) -> tuple[str, list[Diagnostic]]:
    """Rewrite a v3 XML file as v4 (Groot2 layout).

    Returns the new text and the diagnostics: warnings for each change made, errors for each
    v3 construct left as it was because its v4 meaning would differ.  Raises LoadError when
    the file cannot be parsed at all.
    """
    from .xml import dumps, parse

    doc = parse(text, path=path)
    diags = _scan(doc, fix=True)
    if doc.format_version != "4":
        diags.insert(0, _diag(f"set BTCPP_format=\"4\" (was {doc.format_version or 'missing'})",
                              doc.loc, None, "warning"))
    doc.format_version = "4"
    return dumps(doc), diags


__all__ = ["detect", "convert", "explain", "RENAMES", "CHECKS", "PARALLEL_PORTS", "NO_EQUIVALENT", "SUBTREE_TAGS"]
