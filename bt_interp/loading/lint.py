"""Safety lints: a static analysis of a tree against the registry's node kinds.

`btrun validate --safety` runs these after the ordinary checks.  Which conditions are
safety checks is declared, not guessed: ``@registry.condition("NoLeaks", safety=True)`` (or
``registry.register_condition(..., safety=True)``) in a plugin, or ``safety="true"`` on the
node's model in a ``<TreeNodesModel>`` (a Groot palette).  Every rule has a code, reports a
location and a hint; `docs/safety-lints.md` shows an example of each.

====  ========================  =========  ==================================================
code  name                      severity   what it finds
====  ========================  =========  ==================================================
S101  safety-not-reactive       error      a safety check under a non-reactive control
                                           (Sequence, SequenceWithMemory, IfThenElse...) with
                                           a later child that can run: it is not re-checked
S102  safety-after-mission      error      a safety branch placed after a mission branch
S103  abort-not-latched         error      an abort whose checks do not read the abort back,
                                           so a later tick can undo it
S104  unguarded-long-action     error      an asynchronous action with no Timeout and no
                                           reactive, safety-checked ancestor
S105  unreachable-child         warning    a child after an always-succeeding child of a
                                           Fallback or an always-failing child of a Sequence
S106  key-never-written         warning    a blackboard key read but written nowhere in the
                                           tree (through SubTree remapping; did-you-mean)
S107  key-never-read            warning    a blackboard key written but read nowhere
S108  reactive-multiple-async   warning    a ReactiveSequence/ReactiveFallback with more than
                                           one asynchronous child
S109  safety-check-neutralised  error      a safety check that cannot fail, or is never ticked:
                                           under ForceSuccess/ForceFailure/RunOnce, a forever
                                           Retry, a constant _skipIf/_successIf/_failureIf/
                                           _while or Precondition, an always-succeeding later
                                           sibling in a Fallback
S110  unmonitored-check         warning    a safety check needs a reading the backend named by
                                           ``--backend`` has no source for: it cannot fail
====  ========================  =========  ==================================================

A check that cannot fail is no check: only the safety checks whose result can reach the control
that uses them count as checks for S101-S104 (the same tree without the check gets the same
findings), and one that reaches no control at all is S109.  A SubTree is judged at each place it is
used, as if written there: a check its caller neutralises (ForceSuccess around the SubTree,
``_skipIf="true"`` on the SubTree node) is S109 at that call site even when the same SubTree is live
at another.

`btrun validate --safety` lints each mission file with its includes; a file that other tree
files include is linted as part of each mission that includes it, named or not, and a finding
only some of those missions show is placed at the mission (`bt_interp.loading.lint_context`).

Disable a rule on a node and everything under it with ``_lint="off:S104"`` (several:
``off:S104,S105``), or everywhere with `lint_document(..., disabled=("S104",))` (what a
config file's entry feeds).  Keys the backend seeds (``known_keys``, e.g. the mission
parameters) count as written.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Iterable, Iterator

from ..core.errors import Diagnostic, did_you_mean
from ..core.model import Document, NodeSpec, SourceLoc
from .rules import autoremap


@dataclass(frozen=True)
class Rule:
    code: str
    name: str
    severity: str
    summary: str


RULES: dict[str, Rule] = {r.code: r for r in (
    Rule("S101", "safety-not-reactive", "error", "a safety check is not re-checked while a later sibling runs"),
    Rule("S102", "safety-after-mission", "error", "a safety branch comes after a mission branch"),
    Rule("S103", "abort-not-latched", "error", "the abort can be undone by a later tick"),
    Rule("S104", "unguarded-long-action", "error", "a long-running action has no Timeout or safety guard"),
    Rule("S105", "unreachable-child", "warning", "a child can never be ticked"),
    Rule("S106", "key-never-written", "warning", "a blackboard key is read but never written"),
    Rule("S107", "key-never-read", "warning", "a blackboard key is written but never read"),
    Rule("S108", "reactive-multiple-async", "warning", "a reactive control has several asynchronous children"),
    Rule("S109", "safety-check-neutralised", "error", "a safety check cannot fail or is never ticked"),
    Rule("S110", "unmonitored-check", "warning", "a safety check needs a reading the backend cannot supply"),
)}

SEQUENCES = {"Sequence", "SequenceWithMemory", "SequenceStar", "ReactiveSequence", "AsyncSequence"}
FALLBACKS = {"Fallback", "ReactiveFallback", "AsyncFallback"}
REACTIVE = {"ReactiveSequence", "ReactiveFallback", "WhileDoElse", "Parallel", "ParallelAll"}
#: controls that resume at their running child, so earlier children are not ticked again meanwhile,
#: and their reactive counterpart.  (A Fallback is left out: its later children run only after the
#: earlier ones failed, as the response to them; whether that response is latched is S103's matter.)
NON_REACTIVE = {"Sequence": "ReactiveSequence", "SequenceWithMemory": "ReactiveSequence",
                "SequenceStar": "ReactiveSequence", "AsyncSequence": "ReactiveSequence", "IfThenElse": "WhileDoElse"}
ALWAYS_SUCCESS = {"AlwaysSuccess", "SetBlackboard", "UnsetBlackboard", "Script"}
ALWAYS_FAILURE = {"AlwaysFailure"}
ASYNC_BUILTINS = {"Sleep"}
_ABORT_SETTER = re.compile(r"(?i)^set.*abort|abort.*set$|^abort$|^setmissionabort$")
_ABORT_LATCH = re.compile(r"(?i)not.?aborted|^aborted|abort.*(latched|set)\b")
_KEY = re.compile(r"^\{([^{}]+)\}$")
_ASSIGN = re.compile(r"(?<![\w@])(@?[A-Za-z_][A-Za-z0-9_]*)\s*(?::=|=(?!=)|\+=|-=|\*=|/=)")
_READ = re.compile(r"(?<![\w@])(@?[A-Za-z_][A-Za-z0-9_]*)\b(?!\s*(?::=|=(?!=)|\+=|-=|\*=|/=))")
_STRING = re.compile(r"'[^']*'|\"[^\"]*\"")
_SCRIPT_WORDS = {"true", "false"}


def constant_truth(code: str) -> bool | None:
    """The truth value of a script that reads no blackboard entry (`true`, `1 == 1`, `!false`),
    evaluated as BT.CPP would; None when it depends on the blackboard, assigns, or fails."""
    from ..core.errors import ScriptError
    from ..script import DictEnv, compile_script
    try:
        cs = compile_script(code)
        if cs.names or not cs.pure:
            return None
        return cs.run_bool(DictEnv({}))
    except (ScriptError, ArithmeticError, ValueError):
        return None


#: (attribute, the constant value that makes the node's result not depend on its tick, why)
_NEUTRALISING = (("_skipIf", True, "is always true: it is skipped"),
                 ("_successIf", True, "is always true: it succeeds without being ticked"),
                 ("_failureIf", True, "is always true: it fails without being ticked"),
                 ("_while", False, "is always false: it is skipped"))


def _off(node: NodeSpec) -> set[str]:
    v = node.meta.get("_lint", "")
    v = v.strip()
    if not v.lower().startswith("off:"):
        return set()
    return {c.strip().upper() for c in v[4:].split(",") if c.strip()}


class _Linter:
    def __init__(self, doc: Document, registry, disabled: Iterable[str], known_keys: Iterable[str],
                 capabilities: frozenset[str] | None = None, backend: str = ""):
        self.capabilities = capabilities
        self.backend = backend
        self.doc = doc
        self.registry = registry
        self.disabled = {c.upper() for c in disabled}
        self.known = set(known_keys)
        self.diags: list[Diagnostic] = []
        self._reported: set = set()
        self._checks: dict[tuple[int, tuple[int, ...]],
                           tuple[list[NodeSpec], list[tuple[NodeSpec, NodeSpec, str, SourceLoc]]]] = {}
        #: safety checks that count somewhere / that some control sees neutralised (S109), each as
        #: (the check, the SubTree call sites it is reached through): a SubTree used at two places is
        #: two copies of its checks, as if written inline at each
        self._effective: set[tuple[int, tuple[int, ...]]] = set()
        self._neutralised: dict[tuple[int, tuple[int, ...]], tuple[NodeSpec, NodeSpec, str, SourceLoc]] = {}
        #: the SubTree call sites `visit` is under now
        self._inst: tuple[int, ...] = ()

    # ---- node facts ----------------------------------------------------------------------
    def kind(self, node: NodeSpec) -> str:
        if node.id == "SubTree":
            return "SubTree"
        nt = self.registry.get(node.id) if self.registry is not None else None
        if nt is not None:
            return nt.kind
        m = self.doc.models.get(node.id)
        if m is not None:
            return m.kind
        return node.kind_hint or ("Control" if len(node.children) > 1 else "Action")

    def is_safety(self, node: NodeSpec) -> bool:
        nt = self.registry.get(node.id) if self.registry is not None else None
        if nt is not None and getattr(nt, "safety", False):
            return True
        m = self.doc.models.get(node.id)
        return m is not None and str(m.meta.get("safety", "")).strip().lower() in ("true", "1", "yes")

    def subtree(self, node: NodeSpec) -> NodeSpec | None:
        if node.id != "SubTree" or not node.ref:
            return None
        t = self.doc.trees.get(node.ref)
        return t.root if t is not None else None

    def children(self, node: NodeSpec) -> list[NodeSpec]:
        sub = self.subtree(node)
        return [sub] if sub is not None else list(node.children)

    def is_async_leaf(self, node: NodeSpec) -> bool:
        if node.id in ASYNC_BUILTINS:
            return True
        if self.kind(node) != "Action" or node.children:
            return False
        nt = self.registry.get(node.id) if self.registry is not None else None
        if nt is not None:
            return bool(nt.is_generator) or (not nt.builtin and nt.fn is None and nt.cls is not None)
        return node.id in self.doc.models  # declared, implementation unknown: assume it may run

    def walk(self, node: NodeSpec, seen: tuple = ()) -> Iterator[NodeSpec]:
        yield node
        if node.id == "SubTree":
            if node.ref in seen:
                return
            seen = seen + (node.ref,)
        for c in self.children(node):
            yield from self.walk(c, seen)

    def has_safety(self, node: NodeSpec) -> list[NodeSpec]:
        """The safety checks in `node` whose result can decide `node`'s (a check that cannot
        fail is no check: see `neutraliser`)."""
        return self.checks(node)[0]

    def neutraliser(self, n: NodeSpec) -> tuple[str, SourceLoc] | None:
        """Why `n`'s own result does not depend on ticking what is under it (and on it), with
        where that is said; None when it may."""
        for attr, value, why in _NEUTRALISING:
            code = n.conditions.get(attr)
            if code is not None and constant_truth(code) is value:
                return f'{attr}="{code}" on {self.label(n)} {why}', n.attr_loc(attr)
        if n.id in ("ForceSuccess", "ForceFailure"):
            return f"{n.id} above it decides the result", n.loc
        if n.id == "RunOnce":
            return "RunOnce above it ticks it once only", n.loc
        if n.id == "RetryUntilSuccessful" and n.ports.get("num_attempts", "").strip() == "-1":
            return 'RetryUntilSuccessful num_attempts="-1" above it retries it until it succeeds', \
                n.attr_loc("num_attempts")
        if n.id == "Precondition" and "if" in n.ports and constant_truth(n.ports["if"]) is False:
            return f'Precondition if="{n.ports["if"]}" above it is always false: it is never ticked', \
                n.attr_loc("if")
        return None

    def checks(self, node: NodeSpec) -> tuple[list[NodeSpec], list[tuple[NodeSpec, NodeSpec, str, SourceLoc]]]:
        """(the safety checks under `node` that can decide its result, the ones that cannot:
        (check, the node at fault, why, where))."""
        cache = (id(node), self._inst)
        cached = self._checks.get(cache)
        if cached is not None:
            return cached
        eff: list[NodeSpec] = []
        neut: list[tuple[NodeSpec, NodeSpec, str, SourceLoc]] = []
        eff_keys: list[tuple[int, tuple[int, ...]]] = []
        neut_keys: list[tuple[int, tuple[int, ...]]] = []

        def go(n: NodeSpec, blocked: tuple[NodeSpec, str, SourceLoc] | None, seen: tuple,
               inst: tuple[int, ...]) -> None:
            if blocked is None:
                own = self.neutraliser(n)
                if own is not None:
                    blocked = (n, own[0], own[1])
            if self.is_safety(n):
                if blocked is None:
                    eff.append(n)
                    eff_keys.append((id(n), inst))
                else:
                    neut.append((n, *blocked))
                    neut_keys.append((id(n), inst))
            if n.id == "SubTree":
                if n.ref in seen:
                    return
                seen = seen + (n.ref,)
                inst = inst + (id(n),)
            kids = self.children(n)
            for i, c in enumerate(kids):
                why = blocked
                if why is None and n.id in FALLBACKS:
                    # a later child that always succeeds: the fallback succeeds whatever `c` says
                    later = next((k for k in kids[i + 1:] if self.always(k) == "success"), None)
                    if later is not None:
                        why = (later, f"{self.label(later)} after it in {n.id} always succeeds", later.loc)
                go(c, why, seen, inst)

        go(node, None, (), self._inst)
        self._effective.update(eff_keys)
        for key, item in zip(neut_keys, neut):
            self._neutralised.setdefault(key, item)
        self._checks[cache] = (eff, neut)
        return eff, neut

    def report_neutralised(self) -> None:
        """S109: each safety check that some control would use but that decides nothing anywhere."""
        for key, (check, at, why, loc) in self._neutralised.items():
            if key in self._effective:
                continue
            self.report("S109", at, _off(at) | _off(check), f"safety check {self.label(check)} can never stop "
                        f"anything: {why}",
                        "a check that cannot fail is no check: remove the decorator or the constant condition "
                        "(the tree is then linted as if the check were absent)", loc=loc)

    def has_async(self, node: NodeSpec) -> bool:
        return any(self.is_async_leaf(n) for n in self.walk(node))

    def is_async_child(self, node: NodeSpec) -> bool:
        """A direct child that is itself an asynchronous leaf (through decorators and SubTrees)."""
        while True:
            if self.is_async_leaf(node):
                return True
            kids = self.children(node)
            if len(kids) != 1 or self.kind(node) not in ("Decorator", "SubTree"):
                return False
            node = kids[0]

    def always(self, node: NodeSpec) -> str | None:
        """'success' / 'failure' when the node always ends so (statically), else None."""
        if "_failureIf" in node.conditions and constant_truth(node.conditions["_failureIf"]) is True:
            return "failure"
        if "_successIf" in node.conditions and constant_truth(node.conditions["_successIf"]) is True:
            return "success"
        if node.id == "ScriptCondition" and "code" in node.ports:
            truth = constant_truth(node.ports["code"])   # `code="true"`, `code="1 == 1"`: a constant
            if truth is not None:
                return "success" if truth else "failure"
        if node.id in ALWAYS_SUCCESS or node.id == "ForceSuccess":
            return "success"
        if node.id in ALWAYS_FAILURE or node.id == "ForceFailure":
            return "failure"
        if node.id == "Inverter" and node.children:
            inner = self.always(node.children[0])
            return {"success": "failure", "failure": "success"}.get(inner or "")
        sub = self.subtree(node)
        if sub is not None:
            return self.always(sub)
        return None

    # ---- reporting -----------------------------------------------------------------------
    def report(self, code: str, node: NodeSpec, off: set[str], message: str, hint: str,
               loc: SourceLoc | None = None) -> None:
        if code in self.disabled or code in off:
            return
        key = (code, id(node), message)
        if key in self._reported:
            return
        self._reported.add(key)
        rule = RULES[code]
        self.diags.append(Diagnostic(f"{message} [{code} {rule.name}]", loc or node.loc, hint,
                                     severity=rule.severity, code=code))

    @staticmethod
    def label(node: NodeSpec) -> str:
        if node.id == "SubTree":
            return f"SubTree '{node.ref}'"
        return f"{node.id} '{node.name}'" if node.name and node.name != node.id else node.id

    # ---- the structural rules ------------------------------------------------------------
    def visit(self, node: NodeSpec, off: set[str], guarded: bool, timed: bool, seen: tuple) -> None:
        off = off | _off(node)
        inst = self._inst
        if node.id == "SubTree":
            if node.ref in seen:
                return
            seen = seen + (node.ref,)
            inst = inst + (id(node),)
        kids = self.children(node)
        kind = self.kind(node)
        if self.capabilities is not None and self.is_safety(node):
            self.check_readings(node, off)
        if kind == "Action" and not kids and self.is_async_leaf(node) and not guarded and not timed:
            self.report("S104", node, off, f"long-running action {self.label(node)} has no Timeout ancestor "
                        "and no safety check re-checked while it runs",
                        "put it under a ReactiveSequence/ReactiveFallback whose earlier child holds the safety "
                        "checks, or under a <Timeout msec=...>")
        if node.id == "Timeout":
            timed = True
        if node.id in NON_REACTIVE and len(kids) > 1:
            for i, child in enumerate(kids[:-1]):
                checks = self.has_safety(child)
                later = [c for c in kids[i + 1:] if self.has_async(c)]
                if checks and later:
                    names = ", ".join(dict.fromkeys(c.id for c in checks))
                    self.report("S101", node, off,
                                f"{node.id} does not re-check the safety check(s) {names} in "
                                f"{self.label(child)} while {self.label(later[0])} runs",
                                f"{node.id} resumes at its running child; use {NON_REACTIVE[node.id]} "
                                "so the checks are ticked every tick")
        if node.id in SEQUENCES:
            mission = None
            for child in kids:
                checks = self.has_safety(child)
                if checks and mission is not None:
                    self.report("S102", child, off, f"safety branch {self.label(child)} comes after the mission "
                                f"branch {self.label(mission)}",
                                "put the safety branch first: a sequence ticks its children in order")
                if not checks and mission is None and self.has_async(child):
                    mission = child
        if node.id in ("ReactiveSequence", "ReactiveFallback"):
            asyncs = [c for c in kids if self.is_async_child(c)]
            if len(asyncs) > 1:
                self.report("S108", node, off, f"{node.id} has {len(asyncs)} asynchronous children "
                            f"({', '.join(self.label(c) for c in asyncs)})",
                            "a reactive control halts and restarts its running child as earlier ones change: "
                            "give each long action its own Fallback with its postcondition")
        if node.id in FALLBACKS | SEQUENCES:
            stop = "success" if node.id in FALLBACKS else "failure"
            for i, child in enumerate(kids[:-1]):
                if self.always(child) == stop:
                    nxt = kids[i + 1]
                    self.report("S105", nxt, off, f"{self.label(nxt)} can never be ticked: {self.label(child)} "
                                f"always {'succeeds' if stop == 'success' else 'fails'} before it in {node.id}",
                                "remove the unreachable children or the constant one before them")
                    break
        if node.id in FALLBACKS and len(kids) > 1:
            self.check_latch(node, kids, off)
        for i, child in enumerate(kids):
            g = guarded
            if node.id in REACTIVE and any(self.has_safety(c) for c in kids[:i]):
                g = True
            if node.id in SEQUENCES and any(self.always(c) == "failure" for c in kids[:i]):
                g = True   # never ticked (S105 says so): nothing of it runs unguarded
            if node.id in ("Parallel", "ParallelAll") and any(self.has_safety(c) for c in kids if c is not child):
                g = True
            outer, self._inst = self._inst, inst   # (a SubTree's children are under its call site)
            try:
                self.visit(child, off, g, timed, seen)
            finally:
                self._inst = outer

    def check_readings(self, node: NodeSpec, off: set[str]) -> None:
        """S110: the readings a safety check's plugin declares it needs (its callable's `readings`)
        that the backend does not supply."""
        nt = self.registry.get(node.id) if self.registry is not None else None
        needs = tuple(getattr(getattr(nt, "fn", None), "readings", ()) or ())
        missing = [r for r in needs if r not in (self.capabilities or ())]
        if missing:
            self.report("S110", node, off, f"safety check {self.label(node)} needs the reading(s) "
                        f"{', '.join(missing)}, which the {self.backend or 'chosen'} backend cannot supply: "
                        "what needs them is unmonitored (passes unchecked)",
                        "add a check the backend can evaluate, or monitor it beside the tree "
                        "(the vehicle's own failsafes); the run's summary lists it as unmonitored")

    def check_latch(self, node: NodeSpec, kids: list[NodeSpec], off: set[str]) -> None:
        checks = [n for c in kids[:1] for n in self.walk(c)]
        if not self.has_safety(kids[0]):
            return
        for branch in kids[1:]:
            setters = [n for n in self.walk(branch) if self._sets_abort(n)]
            if not setters:
                continue
            if not any(self._reads_abort(n) for n in checks):
                self.report("S103", setters[0], off,
                            f"{self.label(setters[0])} sets the abort but the checks of {self.label(node)} do not "
                            "read it back: when the fault clears, a later tick halts the abort",
                            "latch it: start the checks with MissionNotAborted (or a check of the abort key)")

    def _sets_abort(self, n: NodeSpec) -> bool:
        if self.kind(n) == "Action" and _ABORT_SETTER.search(n.id):
            return True
        if n.id == "SetBlackboard" and "abort" in n.ports.get("output_key", "").lower():
            return True
        if n.id == "Script" and re.search(r"(?i)abort\w*\s*:?=", n.ports.get("code", "")):
            return True
        return False

    def _reads_abort(self, n: NodeSpec) -> bool:
        if self.kind(n) == "Condition" and _ABORT_LATCH.search(n.id):
            return True
        if n.id == "ScriptCondition" and "abort" in n.ports.get("code", "").lower():
            return True
        return any("abort" in v.lower() for v in n.conditions.values())

    # ---- blackboard keys -----------------------------------------------------------------
    def keys(self, root: NodeSpec, tree_id: str) -> None:
        reads: list[tuple[str, str, NodeSpec, set]] = []   # (global key, local key, node, off)
        writes: list[tuple[str, str, NodeSpec, set]] = []

        def resolve(mapping, scope: str, key: str) -> str:
            if key.startswith("@"):
                return key
            if key in mapping:
                return mapping[key]
            return f"{scope}/{key}" if scope else key

        def go(node: NodeSpec, mapping: dict, scope: str, off: set, seen: tuple):
            off = off | _off(node)
            nt = self.registry.get(node.id) if self.registry is not None else None
            for pname, value in node.ports.items():
                m = _KEY.match(value.strip()) if isinstance(value, str) else None
                if not m or node.id == "SubTree":   # a SubTree's ports are remaps: below
                    continue
                if nt is not None and pname in nt.ports:
                    direction = nt.ports[pname].direction
                else:
                    # a port no model declares may read or write: count both, report neither
                    model = self.doc.models.get(node.id)
                    pm = next((p for p in model.ports if p.name == pname), None) if model else None
                    direction = pm.direction if pm else "inout"
                g = resolve(mapping, scope, m.group(1))
                if node.id == "SetBlackboard" and pname == "output_key":
                    writes.append((g, m.group(1), node, off))
                elif direction == "output":
                    writes.append((g, m.group(1), node, off))
                elif direction == "inout":
                    writes.append((g, m.group(1), node, off))
                    reads.append((g, m.group(1), node, off))
                else:
                    reads.append((g, m.group(1), node, off))
            if node.id == "SetBlackboard" and node.ports.get("output_key", "").strip() \
                    and not _KEY.match(node.ports["output_key"]):
                k = node.ports["output_key"].strip()
                writes.append((resolve(mapping, scope, k), k, node, off))
            codes = [node.ports.get("code", "")] if node.id in ("Script", "ScriptCondition") else []
            for code in codes + list(node.conditions.values()):
                code = _STRING.sub("''", code)
                for k in _ASSIGN.findall(code):
                    writes.append((resolve(mapping, scope, k), k, node, off))
                # a script's other names are reads (or enum names: never reported as unwritten)
                for k in _READ.findall(code):
                    if k not in _SCRIPT_WORDS:
                        reads.append((resolve(mapping, scope, k), k, node, off | {"S106"}))
            if node.id == "SubTree":
                if node.ref in seen or node.ref not in self.doc.trees:
                    return
                sub = self.doc.trees[node.ref].root
                if sub is None:
                    return
                auto = autoremap(node)  # the rule set's reading of _autoremap (lint runs on valid files)
                child_scope = f"{scope}/{node.ref}" if not auto else scope
                child_map: dict = {}
                if auto:
                    child_map = dict(mapping)
                for k, v in node.ports.items():
                    m = _KEY.match(v.strip())
                    if m:
                        target = resolve(mapping, scope, m.group(1))
                        child_map[k] = target
                        # the remap both feeds the child and takes its result: count it as used
                        reads.append((target, m.group(1), node, off | {"S106"}))
                    else:
                        child_map[k] = f"{child_scope}/{k}"
                        writes.append((f"{child_scope}/{k}", k, node, off | {"S107"}))
                go(sub, child_map, child_scope, off, seen + (node.ref,))
                return
            for c in node.children:
                go(c, mapping, scope, off, seen)

        go(root, {}, "", set(), (tree_id,))
        written = {g for g, *_ in writes} | set(self.known) | {"@" + k for k in self.known}
        read = {g for g, *_ in reads}
        local_written = sorted({k for _, k, *_ in writes} | set(self.known))
        for g, k, node, off in reads:
            if g not in written:
                self.report("S106", node, off, f"blackboard key '{k}' is read by {self.label(node)} but written "
                            "nowhere in the tree",
                            did_you_mean(k, local_written) or "write it first (an output port, SetBlackboard or a "
                            "Script), remap it into the SubTree, or declare it as seeded by the backend")
        for g, k, node, off in writes:
            if g not in read:
                self.report("S107", node, off, f"blackboard key '{k}' is written by {self.label(node)} but read "
                            "nowhere in the tree", "remove the write, or read the key where it is needed")

    def run(self) -> list[Diagnostic]:
        main = self.doc.main_tree or (next(iter(self.doc.trees)) if self.doc.trees else None)
        tree = self.doc.trees.get(main) if main else None
        if tree is None or tree.root is None:
            return []
        assert main is not None
        self.visit(tree.root, set(), False, False, (main,))
        self.report_neutralised()
        self.keys(tree.root, main)
        self.diags.sort(key=lambda d: ((d.loc.file or "") if d.loc else "", d.loc.line if d.loc else 0,
                                       d.loc.col if d.loc else 0, d.code))
        return self.diags


def backend_capabilities(name: str) -> frozenset[str]:
    """The readings the registered backend `name` (``sim``, ``mavlink``, an installed package's)
    declares (`BackendFactory.capabilities`), for `btrun validate --safety --backend NAME`; known
    without connecting.  ValueError for a name no backend is registered under."""
    from ..backends import backend_factory, backend_names
    from ..core.errors import LoadError
    if name not in backend_names():
        raise ValueError(f"no backend '{name}' (registered: {', '.join(backend_names())})")
    try:
        return frozenset(backend_factory(name).capabilities)
    except LoadError as exc:
        raise ValueError(exc.message) from None


def lint_document(doc: Document, registry, *, disabled: Iterable[str] = (),
                  known_keys: Iterable[str] = (), capabilities: frozenset[str] | None = None,
                  backend: str = "") -> list[Diagnostic]:
    """The safety-lint diagnostics of `doc`'s main tree (includes resolved), in file order.

    disabled:     rule codes not to report (e.g. from a config file's entry)
    known_keys:   blackboard keys the backend seeds (mission parameters): they count as written
    capabilities: the readings the backend (named `backend`) supplies (`Vehicle.capabilities`):
                  S110 reports the safety checks needing others; None: no backend named, no S110
    """
    return _Linter(doc, registry, disabled, known_keys, capabilities, backend).run()


#: blackboard keys the shipped backends seed (the scenario's mission parameters)
SEEDED_KEYS = ("waypoints", "waypoint_tolerance", "depth_tolerance", "max_depth", "min_altitude", "min_battery",
               "ship", "stand_off", "target_depth", "target_altitude", "speed", "bottom_lock_required",
               "bottom_lock_grace", "safe_depth")


def lint_file(path: str, registry, *, models=None, disabled: Iterable[str] = (),
              known_keys: Iterable[str] = SEEDED_KEYS, include_roots: Iterable[str] = (),
              capabilities: frozenset[str] | None = None, backend: str = "") -> list[Diagnostic]:
    """Load `path` (includes resolved) and lint it; a file that does not load gives no lint."""
    from .. import formats
    from ..core.errors import LoadError
    try:
        doc = formats.load_file(path, include_roots=tuple(include_roots))
    except LoadError:
        return []
    for node_id, model in (models or {}).items():
        doc.models.setdefault(node_id, model)
    return lint_document(doc, registry, disabled=disabled, known_keys=known_keys, capabilities=capabilities,
                         backend=backend)


def rules_text() -> str:
    return "\n".join(f"{r.code}  {r.name:<24} {r.severity:<8} {r.summary}" for r in RULES.values())


__all__ = ["lint_document", "lint_file", "backend_capabilities", "RULES", "Rule", "rules_text", "SEEDED_KEYS"]
