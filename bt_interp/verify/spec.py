"""User properties for `btrun verify --spec FILE` (docs/verify.md), checked with `schemas/verify-spec.schema.json`.

```yaml
verify: 1
assume:
  - NoLeaks stays false once false        # or: "X stays true once true", "X never returns FAILURE"
properties:
  - name: leak-surfaces
    within: 3                             # ticks
    after: returned(NoLeaks, FAILURE)
    then: ticked(GoToSurface)
  - name: no-payload-off-in-mission
    never: ticked(ShutdownPayload) and not bb.mission_aborted
  - name: abort-stays
    always: bb.mission_aborted -> running(AbortMission)
  - name: ends
    eventually: returned(WaitForRecovery, RUNNING)
```

Expressions, per tick: `ticked(ID)`, `returned(ID, STATUS)` (the node ticked in that tick and
returned STATUS), `running(ID)` (RUNNING after the tick), `bb.KEY` (the root blackboard entry is
true after the tick), `bb.KEY == VALUE` / `!=`; with `not`, `and`, `or`, `->`, parentheses. ID is
a node's name or registration ID.  `eventually` and `within` are checked on every run, finite
(the root returned) or infinite (fair cycles: an action that can finish does not stay RUNNING).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..core.errors import Diagnostic, LoadError, did_you_mean
from ..core.model import SourceLoc
from ..core.status import RUNNING, Status
from .explore import END, Edge, Graph
from .props import Monitor, PropResult, check_monitor

SPEC_KEYS = ("verify", "assume", "properties")
#: the deepest parenthesised expression read (the parser recurses)
MAX_NESTING = 40
_STATUS_NAMES = ("SUCCESS", "FAILURE", "RUNNING", "SKIPPED", "IDLE")


@dataclass
class Assumption:
    text: str
    node: str
    kind: str          # "stuck_false" | "stuck_true" | "never"
    status: str = ""
    loc: SourceLoc | None = None


@dataclass
class Expr:
    op: str
    args: list[Any]
    loc: SourceLoc | None = None

    def names(self) -> set[str]:
        out: set[str] = set()
        if self.op in ("ticked", "returned", "running"):
            out.add(self.args[0])
        for a in self.args:
            if isinstance(a, Expr):
                out |= a.names()
        return out


@dataclass
class UserProperty:
    name: str
    kind: str                     # always | never | eventually | within
    expr: Expr
    then: Expr | None = None
    n: int = 0
    loc: SourceLoc | None = None


@dataclass
class Spec:
    path: str
    properties: list[UserProperty]
    assumptions: list[Assumption] = field(default_factory=list)
    ids: dict[str, list[Any]] = field(default_factory=dict)   # name/ID -> nodes

    def watched(self) -> set[str]:
        out: set[str] = set()
        for p in self.properties:
            out |= p.expr.names()
            if p.then is not None:
                out |= p.then.names()
        return out

    def stuck_false(self) -> set[str]:
        return {a.node for a in self.assumptions if a.kind == "stuck_false"}

    def resolve(self, tree: Any, registry: Any, path: str) -> None:
        """Every ID the spec names must be a node of the tree (a located error otherwise)."""
        known: dict[str, list[Any]] = {}
        for n in tree.nodes:
            known.setdefault(n.name, []).append(n)
            if n.node_id != n.name:
                known.setdefault(n.node_id, []).append(n)
        diags = []
        for p in self.properties:
            for name in sorted(p.expr.names() | (p.then.names() if p.then else set())):
                if name not in known:
                    diags.append(Diagnostic(f"property '{p.name}': no node named '{name}' in the tree",
                                            p.loc, did_you_mean(name, list(known)) or None, code="verify-spec"))
        for a in self.assumptions:
            if a.node not in known:
                diags.append(Diagnostic(f"assumption '{a.text}': no node named '{a.node}' in the tree", a.loc,
                                        did_you_mean(a.node, list(known)) or None, code="verify-spec"))
            elif a.kind in ("stuck_false", "stuck_true") and not all(n.KIND == "Condition" for n in known[a.node]):
                diags.append(Diagnostic(f"assumption '{a.text}': '{a.node}' is not a condition", a.loc,
                                        code="verify-spec"))
        if diags:
            raise LoadError(diags)
        self.ids = known


# -- reading -------------------------------------------------------------------------------------
_SCHEMA: Any = None


def _validator() -> Any:
    global _SCHEMA
    if _SCHEMA is None:
        from ..core.resources import data_dir
        from ..formats.yamlloc import schema_validator
        _SCHEMA = schema_validator(data_dir("schemas") / "verify-spec.schema.json")
    return _SCHEMA


def load_spec(path: str) -> Spec:
    from ..core.confine import read_text
    return loads_spec(read_text(path, "verify spec"), path)


def loads_spec(text: str, path: str | None = None) -> Spec:
    from ..formats.yamlloc import Locator, compose, path_text, recognise
    p = Path(path) if path else None
    recognise(text, p, SPEC_KEYS, "verify spec")
    data, nodes = compose(text, p)
    src = text if p is None else None
    locate = Locator(nodes, p, src)
    if not isinstance(data, dict):
        raise LoadError([Diagnostic("a verify spec must be a mapping (properties:, assume:)",
                                    SourceLoc(path, 1, 1, text=src), code="verify-spec")])
    diags: list[Diagnostic] = []
    for err in sorted(_validator().iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        jp = tuple(err.absolute_path)
        msg = err.message
        hint = None
        if err.validator == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            extra = [k for k in err.instance if k not in err.schema.get("properties", {})]
            msg = f"unknown key '{extra[0]}' in {path_text(jp)}" if extra else msg
            hint = (did_you_mean(str(extra[0]), allowed) if extra else None) or "allowed here: " + ", ".join(allowed)
            diags.append(Diagnostic(msg, locate(jp, str(extra[0]) if extra else None), hint, code="verify-spec"))
            continue
        diags.append(Diagnostic(f"{path_text(jp)}: {msg}", locate(jp), hint, code="verify-spec"))
    if diags:
        raise LoadError(diags)
    props: list[UserProperty] = []
    seen: set[str] = set()
    from .props import DEFAULT_PROPERTIES
    for i, d in enumerate(data.get("properties") or []):
        loc = locate(("properties", i))
        name = str(d["name"])
        if name in seen or name in DEFAULT_PROPERTIES:
            diags.append(Diagnostic(f"property name '{name}' is used twice" if name in seen else
                                    f"property name '{name}' is a default property's", locate(("properties", i, "name")),
                                    "give each property its own name", code="verify-spec"))
            continue
        seen.add(name)
        try:
            if "within" in d:
                props.append(UserProperty(name, "within", parse(str(d["after"]), locate(("properties", i, "after"))),
                                          parse(str(d["then"]), locate(("properties", i, "then"))), int(d["within"]),
                                          loc))
            else:
                kind = next(k for k in ("always", "never", "eventually") if k in d)
                props.append(UserProperty(name, kind, parse(str(d[kind]), locate(("properties", i, kind))), loc=loc))
        except LoadError as exc:
            diags.extend(exc.diagnostics)
    assumptions: list[Assumption] = []
    for i, a in enumerate(data.get("assume") or []):
        loc = locate(("assume", i))
        text_a = str(a).strip()
        m = re.fullmatch(r"([A-Za-z_][\w]*)\s+stays\s+(false|true)\s+once\s+(false|true)", text_a)
        m2 = re.fullmatch(r"([A-Za-z_][\w]*)\s+never\s+returns\s+(SUCCESS|FAILURE|RUNNING)", text_a)
        if m and m.group(2) == m.group(3):
            assumptions.append(Assumption(text_a, m.group(1), "stuck_" + m.group(2), loc=loc))
        elif m2:
            assumptions.append(Assumption(text_a, m2.group(1), "never", m2.group(2), loc=loc))
        else:
            diags.append(Diagnostic(f"assumption not understood: '{text_a}'", loc,
                                    "write 'ID stays false once false', 'ID stays true once true' or "
                                    "'ID never returns STATUS'", code="verify-spec"))
    for a in assumptions:
        if a.kind == "stuck_true":
            diags.append(Diagnostic(f"assumption '{a.text}' is not supported yet (only 'stays false once false' "
                                    "and 'never returns')", a.loc, code="verify-spec"))
        if a.kind == "never":
            diags.append(Diagnostic(f"assumption '{a.text}' is not supported yet (only 'stays false once false')",
                                    a.loc, code="verify-spec"))
    if diags:
        raise LoadError(diags)
    return Spec(path or "<spec>", props, assumptions)


_TOKEN = re.compile(r"\s*(->|==|!=|\(|\)|,|[A-Za-z_@][\w.@]*|\"[^\"]*\"|'[^']*'|-?\d+(?:\.\d+)?)")


def parse(text: str, loc: SourceLoc | None = None) -> Expr:
    """`a -> b`, `a or b`, `a and b`, `not a`, atoms (see the module docstring)."""
    toks: list[str] = []
    pos = 0
    depth = 0
    for ch in text:
        depth += 1 if ch == "(" else -1 if ch == ")" else 0
        if depth > MAX_NESTING:
            raise _bad(f"expression nested more than {MAX_NESTING} parentheses deep", loc)
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            if text[pos:].strip() == "":
                break
            raise _bad(f"cannot read '{text[pos:].strip()[:20]}' in '{text}'", loc)
        toks.append(m.group(1))
        pos = m.end()
    k = 0

    def peek() -> str | None:
        return toks[k] if k < len(toks) else None

    def take(want: str | None = None) -> str:
        nonlocal k
        t = peek()
        if t is None or (want is not None and t != want):
            raise _bad(f"expected {want or 'more'} in '{text}'" + (f", found '{t}'" if t else ""), loc)
        k += 1
        return t

    def imp() -> Expr:
        a = disj()
        if peek() == "->":
            take()
            return Expr("->", [a, imp()], loc)
        return a

    def disj() -> Expr:
        a = conj()
        while peek() == "or":
            take()
            a = Expr("or", [a, conj()], loc)
        return a

    def conj() -> Expr:
        a = neg()
        while peek() == "and":
            take()
            a = Expr("and", [a, neg()], loc)
        return a

    def neg() -> Expr:
        n = 0
        while peek() == "not":
            take()
            n += 1
        e = atom()
        for _ in range(n):
            e = Expr("not", [e], loc)
        return e

    def atom() -> Expr:
        t = take()
        if t == "(":
            e = imp()
            take(")")
            return e
        if t in ("ticked", "running"):
            take("(")
            name = take()
            take(")")
            return Expr(t, [name], loc)
        if t == "returned":
            take("(")
            name = take()
            take(",")
            st = take()
            take(")")
            if st not in _STATUS_NAMES:
                raise _bad(f"'{st}' is not a status (SUCCESS, FAILURE, RUNNING, SKIPPED)", loc)
            return Expr("returned", [name, st], loc)
        if t.startswith("bb."):
            key = t[3:]
            if peek() in ("==", "!="):
                op = take()
                v = take()
                return Expr("bb" + op, [key, _value(v)], loc)
            return Expr("bb", [key], loc)
        if t in ("true", "false"):
            return Expr("const", [t == "true"], loc)
        raise _bad(f"unknown term '{t}' in '{text}'", loc)

    e = imp()
    if peek() is not None:
        raise _bad(f"unexpected '{peek()}' in '{text}'", loc)
    return e


def _value(v: str) -> Any:
    if v[:1] in "\"'":
        return v[1:-1]
    if v in ("true", "false"):
        return v == "true"
    try:
        return int(v)
    except ValueError:
        try:
            return float(v)
        except ValueError:
            return v


def _bad(msg: str, loc: SourceLoc | None) -> LoadError:
    return LoadError([Diagnostic(msg, loc, "atoms: ticked(ID), returned(ID, STATUS), running(ID), bb.KEY, "
                                 "bb.KEY == VALUE; with not, and, or, ->", code="verify-spec")])


# -- checking ------------------------------------------------------------------------------------
class _Eval:
    def __init__(self, graph: Graph, spec: Spec) -> None:
        self.g = graph
        self.m = graph.model
        self.spec = spec
        self.uids: dict[str, set[int]] = {name: {n.uid for n in nodes} for name, nodes in spec.ids.items()}
        m = self.m
        self.offset: dict[int, int] = {}
        k = 0
        for i in m.all_idxs():
            st = m.states[i]
            self.offset[st.node.uid] = k
            k += 1 + len(st.attrs)

    def value(self, e: Expr, edge: Edge) -> bool:
        op = e.op
        if op == "not":
            return not self.value(e.args[0], edge)
        if op == "and":
            return self.value(e.args[0], edge) and self.value(e.args[1], edge)
        if op == "or":
            return self.value(e.args[0], edge) or self.value(e.args[1], edge)
        if op == "->":
            return (not self.value(e.args[0], edge)) or self.value(e.args[1], edge)
        if op == "const":
            return bool(e.args[0])
        if op in ("ticked", "returned"):
            uids = self.uids.get(e.args[0], set())
            want = e.args[1] if op == "returned" else None
            return any(t[0] == "t" and t[1] in uids and (want is None or t[2].name == want) for t in edge.label)
        if op == "running":
            snap = edge.post[0] if edge.post is not None else None
            if snap is None:
                return False
            return any(snap[self.offset[u]] is RUNNING for u in self.uids.get(e.args[0], set()))
        bb = edge.post[1] if edge.post is not None else self.g.states[edge.src][1]
        data = dict(bb[self.m.bb.root_index][0])
        v = data.get(e.args[0])
        if op == "bb":
            return v is not None and v is not False and v != "false" and v != 0
        if op == "bb==":
            return _eq(v, e.args[1])
        return not _eq(v, e.args[1])


def _eq(v: Any, want: Any) -> bool:
    if isinstance(want, bool):
        return v is want or (isinstance(v, str) and v.lower() == str(want).lower())
    return bool(v == want or (isinstance(v, str) and v == str(want)))


class _UserMonitor(Monitor):
    def __init__(self, ev: _Eval, p: UserProperty) -> None:
        super().__init__(ev.m)
        self.ev = ev
        self.p = p
        self.name = p.name
        self.loop_message = ("the run can go on forever and the expression never holds" if p.kind == "eventually"
                             else f"the run can go on forever after 'after' without 'then' within {p.n} tick(s)")

    def init(self) -> Any:
        return None if self.p.kind != "eventually" else "wait"

    def pending(self, mon: Any) -> bool:
        return mon == "wait" or (self.p.kind == "within" and isinstance(mon, int))

    def step(self, mon: Any, edge: Edge, graph: Graph) -> tuple[Any, str | None]:
        p, v = self.p, self.ev.value
        if p.kind == "always":
            return None, None if v(p.expr, edge) else "the expression is false in this tick"
        if p.kind == "never":
            return None, "the expression holds in this tick" if v(p.expr, edge) else None
        if p.kind == "eventually":
            if mon == "wait" and v(p.expr, edge):
                mon = "done"
            if mon == "wait" and edge.dst == END:
                return mon, f"the run ends (root {edge.status.name}) and the expression never held"
            return mon, None
        # within N: mon = ticks left (None: nothing pending)
        assert p.then is not None
        if mon is not None:
            if v(p.then, edge):
                mon = None
            else:
                mon -= 1
                if mon < 0:
                    return mon, f"'then' did not hold within {p.n} tick(s) of 'after'"
        if mon is None and v(p.expr, edge):
            if not v(p.then, edge):
                mon = p.n - 1
                if mon < 0:
                    return mon, "'then' does not hold in the tick of 'after' (within 0)"
        if mon is not None and edge.dst == END:
            return mon, f"the run ends (root {edge.status.name}) before 'then' held"
        return mon, None


def check_user(graph: Graph, spec: Spec, names: list[str]) -> list[PropResult]:
    ev = _Eval(graph, spec)
    out = []
    for p in spec.properties:
        if p.name not in names:
            continue
        v = check_monitor(graph, _UserMonitor(ev, p))
        if v is not None:
            out.append(PropResult(p.name, False, v))
        elif not graph.complete:
            out.append(PropResult(p.name, None, note="exploration incomplete"))
        else:
            out.append(PropResult(p.name, True))
    return out


__all__ = ["Spec", "UserProperty", "Assumption", "load_spec", "loads_spec", "parse", "check_user", "Status",
           "Callable"]
