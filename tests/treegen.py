"""Seeded random BT.CPP v4 trees over the deterministic built-ins, with leaf scripts.

`generate(seed)` returns a `Case`: XML text (a ``Main`` tree plus zero or more
subtree definitions) and the `Script` that drives its leaves (see
btcpp_oracle). The same seed always gives the same case, so a failing seed is a
reproduction.

Covered: Sequence, SequenceWithMemory, ReactiveSequence, Fallback,
ReactiveFallback, AsyncSequence, AsyncFallback, Parallel (success_count /
failure_count, negative and out-of-range values), ParallelAll (max_failures),
IfThenElse, WhileDoElse, Switch2..6, Inverter, ForceSuccess, ForceFailure,
Repeat, RetryUntilSuccessful, KeepRunningUntilFailure, RunOnce, SubTree
(explicit remapping, ``{=}``, literals, ``_autoremap``, none), AlwaysSuccess,
AlwaysFailure, SetBlackboard, UnsetBlackboard, and scripted leaves C/A/K.

Left out on purpose:
- Sleep, Delay, Timeout: BT.CPP runs them on wall-clock timer threads, so their
  outcome per tick is not deterministic (tests/test_nodes_tables.py covers them
  with a manual clock);
- trees BT.CPP rejects when it builds them (wrong child counts, and a
  ReactiveSequence with two AsyncSequence children), which test_diff_btcpp covers
  by hand. Out-of-range Parallel thresholds are generated: BT.CPP raises during
  the tick and bt_interp must raise too.
- literal SubTree port values for keys the subtree writes with SetBlackboard
  (BT.CPP 4.8.2 and 4.10 throw on the second write; test_diff_btcpp covers it);
- Switch values whose integer prefix differs from the whole (``1.5`` vs ``1``):
  4.8.2 matches those by mistake (docs/btcpp-differences.md).
"""

from __future__ import annotations

import random
from typing import Any
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from btcpp_oracle import Script

KEYS = ("x", "y", "z", "@x")          # blackboard keys used by writers and readers
VALUES = ("1", "2", "3", "a", "b", "1.0")

SEQUENCES = ("Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback",
             "ReactiveFallback", "AsyncSequence", "AsyncFallback")
SIMPLE_DECORATORS = ("Inverter", "ForceSuccess", "ForceFailure", "KeepRunningUntilFailure")


@dataclass(frozen=True)
class Case:
    seed: int
    xml: str
    script: Script

    def describe(self) -> str:
        return f"seed {self.seed}\n{self.xml}\nscript:\n{self.script.describe()}"


class _Node:
    __slots__ = ("tag", "attrs", "children")

    def __init__(self, tag: str, attrs: dict[str, str] | None = None,
                 children: list["_Node"] | None = None) -> None:
        self.tag = tag
        self.attrs = attrs or {}
        self.children = children or []

    def render(self, indent: int, out: list[str]) -> None:
        attrs = "".join(f" {k}={quoteattr(v)}" for k, v in self.attrs.items())
        pad = "  " * indent
        if not self.children:
            out.append(f"{pad}<{self.tag}{attrs}/>")
            return
        out.append(f"{pad}<{self.tag}{attrs}>")
        for child in self.children:
            child.render(indent + 1, out)
        out.append(f"{pad}</{self.tag}>")


class _Generator:
    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)
        self.conditions: dict[str, tuple[str, ...]] = {}
        self.actions: dict[str, tuple[tuple[int, str], ...]] = {}
        self.readers: dict[str, str] = {}
        self.subtrees: dict[str, _Node] = {}
        self.in_progress: set[str] = set()

    # -- leaves ------------------------------------------------------------------
    def condition(self) -> _Node:
        node_id = f"C{len(self.conditions)}"
        self.conditions[node_id] = tuple(
            self.rng.choice(("SUCCESS", "FAILURE")) for _ in range(self.rng.randint(1, 4)))
        return _Node(node_id)

    def action(self) -> _Node:
        node_id = f"A{len(self.actions)}"
        self.actions[node_id] = tuple(
            (self.rng.choice((0, 1, 1, 2, 3)), self.rng.choice(("SUCCESS", "FAILURE")))
            for _ in range(self.rng.randint(1, 3)))
        return _Node(node_id)

    def reader(self) -> _Node:
        node_id = f"K{len(self.readers)}"
        self.readers[node_id] = self.rng.choice(KEYS)
        return _Node(node_id)

    def leaf(self) -> _Node:
        r = self.rng.random()
        if r < 0.33:
            return self.condition()
        if r < 0.70:
            return self.action()
        if r < 0.78:
            return self.reader()
        if r < 0.84:
            return self.setter()
        if r < 0.87:
            return _Node("UnsetBlackboard", {"key": self.rng.choice(KEYS)})
        return _Node(self.rng.choice(("AlwaysSuccess", "AlwaysFailure")))

    def setter(self) -> _Node:
        return _Node("SetBlackboard", {"output_key": self.rng.choice(KEYS),
                                       "value": self.rng.choice(VALUES)})

    # -- inner nodes -------------------------------------------------------------
    def children(self, depth: int, low: int = 1, high: int = 4) -> list[_Node]:
        return [self.node(depth + 1) for _ in range(self.rng.randint(low, high))]

    def node(self, depth: int) -> _Node:
        if depth >= self.max_depth or self.rng.random() < 0.12 * depth:
            return self.leaf()
        r = self.rng.random()
        if r < 0.40:
            tag = self.rng.choice(SEQUENCES)
            kids = self.children(depth)
            if tag == "ReactiveSequence":
                kids = self._at_most_one_async_sequence(kids, depth)
            return _Node(tag, children=kids)
        if r < 0.48:
            kids = self.children(depth, 1, 4)
            n = len(kids)
            return _Node("Parallel", {
                "success_count": str(self.rng.randint(-n - 2, n + 1)),
                "failure_count": str(self.rng.randint(-n - 2, n + 1))}, kids)
        if r < 0.52:
            kids = self.children(depth, 1, 4)
            n = len(kids)
            return _Node("ParallelAll", {"max_failures": str(self.rng.randint(-n - 2, n + 1))}, kids)
        if r < 0.58:
            tag = self.rng.choice(("IfThenElse", "WhileDoElse"))
            if self.rng.random() < 0.7:   # mostly a plain condition, as in real trees
                first = self.rng.choice((self.condition, self.action, self.reader))()
                return _Node(tag, children=[first] + self.children(depth, 1, 2))
            return _Node(tag, children=self.children(depth, 2, 3))
        if r < 0.64:
            return self.switch(depth)
        if r < 0.80:
            return _Node(self.rng.choice(SIMPLE_DECORATORS), children=[self.node(depth + 1)])
        if r < 0.86:
            attr = self.rng.choice(("Repeat:num_cycles", "RetryUntilSuccessful:num_attempts"))
            tag, port = attr.split(":")
            return _Node(tag, {port: str(self.rng.choice((-1, 0, 1, 2, 3)))},
                         [self.node(depth + 1)])
        if r < 0.91:
            attrs = {}
            choice = self.rng.choice(("true", "false", None))
            if choice is not None:
                attrs["then_skip"] = choice
            return _Node("RunOnce", attrs, [self.node(depth + 1)])
        return self.subtree(depth)

    def _at_most_one_async_sequence(self, kids: list[_Node], depth: int) -> list[_Node]:
        # BT.CPP 4.8.2 refuses to build a ReactiveSequence with two AsyncSequence children.
        seen = False
        for i, kid in enumerate(kids):
            if kid.tag == "AsyncSequence":
                if seen:
                    kids[i] = _Node("Sequence", children=kid.children)
                seen = True
        return kids

    def switch(self, depth: int) -> _Node:
        n_cases = self.rng.randint(2, 6)
        key = self.rng.choice(KEYS)
        attrs = {"variable": "{" + key + "}"}
        for i in range(1, n_cases + 1):
            attrs[f"case_{i}"] = self.rng.choice(VALUES)
        switch = _Node(f"Switch{n_cases}", attrs,
                       [self.node(depth + 1) for _ in range(n_cases + 1)])
        if self.rng.random() < 0.5:   # make the chosen branch depend on a setter just before
            return _Node("Sequence", children=[self.setter_for(key), switch])
        return switch

    def setter_for(self, key: str) -> _Node:
        return _Node("SetBlackboard", {"output_key": key, "value": self.rng.choice(VALUES)})

    def subtree(self, depth: int) -> _Node:
        # reuse a definition now and then: two instances of one subtree
        finished = sorted(set(self.subtrees) - self.in_progress)   # never recurse
        if finished and self.rng.random() < 0.3:
            tree_id = self.rng.choice(finished)
        else:
            if len(self.in_progress) >= 2:
                return self.leaf()
            tree_id = f"Sub{len(self.subtrees)}"
            self.subtrees[tree_id] = _Node("placeholder")   # reserve the ID
            self.in_progress.add(tree_id)
            self.subtrees[tree_id] = self.node(depth + 1)
            self.in_progress.discard(tree_id)
        attrs = {"ID": tree_id}
        written = _written_keys(self.subtrees[tree_id], self.subtrees)
        mode = self.rng.choice(("isolated", "remap", "remap", "autoremap"))
        if mode == "autoremap":
            attrs["_autoremap"] = "true"
        elif mode == "remap":
            for inner in self.rng.sample(("x", "y", "z"), self.rng.randint(1, 3)):
                how = self.rng.random()
                if how < 0.5:
                    attrs[inner] = "{" + self.rng.choice(("x", "y", "z")) + "}"
                elif how < 0.75:
                    attrs[inner] = "{=}"
                elif inner not in written:
                    # BT.CPP bug: a SetBlackboard overwriting a literal SubTree port
                    # breaks on its second write (docs/btcpp-differences.md)
                    attrs[inner] = self.rng.choice(VALUES)
        return _Node("SubTree", attrs)

    def build(self) -> str:
        self.max_depth = self.rng.randint(1, 5)
        root = self.node(0)
        out = ['<root BTCPP_format="4" main_tree_to_execute="Main">']
        _Node("BehaviorTree", {"ID": "Main"}, [root]).render(1, out)
        for tree_id in sorted(self.subtrees):
            _Node("BehaviorTree", {"ID": tree_id}, [self.subtrees[tree_id]]).render(1, out)
        out.append("</root>")
        return "\n".join(out) + "\n"


def _written_keys(node: _Node, subtrees: dict[str, _Node]) -> set[str]:
    """Keys of this scope that SetBlackboard writes, through nested SubTree remaps."""
    if node.tag == "SetBlackboard":
        return {node.attrs["output_key"]}
    if node.tag == "SubTree":
        inner = _written_keys(subtrees[node.attrs["ID"]], subtrees)
        if node.attrs.get("_autoremap") == "true":
            return set(inner)
        return {value[1:-1] for key, value in node.attrs.items()
                if key in inner and value.startswith("{") and value != "{=}"} | (
            {key for key, value in node.attrs.items() if key in inner and value == "{=}"})
    keys: set[str] = set()
    for child in node.children:
        keys |= _written_keys(child, subtrees)
    return keys


def script_of(gen: Any) -> Script:
    """What a generator's leaves do, as it drew them while building."""
    return Script(dict(gen.conditions), dict(gen.actions), dict(gen.readers))


def case_of(gen_cls: type, seed: int) -> Case:
    """The case a generator class builds for ``seed`` (deterministic)."""
    gen = gen_cls(seed)
    xml = gen.build()
    return Case(seed, xml, script_of(gen))


def generate(seed: int) -> Case:
    """The random case for ``seed`` (deterministic)."""
    return case_of(_Generator, seed)


# ----------------------------------------------------------------------------------
# Scripted trees (issue 4): pre/post-conditions, Script, ScriptCondition, Precondition,
# Loop*, SkipUnlessUpdated, WaitValueUpdate, WasEntryUpdated
# ----------------------------------------------------------------------------------

#: entries the scripts write (created by the initial Script); SetBlackboard keeps to KEYS,
#: because BT.CPP 4.8.2 breaks when SetBlackboard writes a typed (script-created) entry
SCRIPT_KEYS = ("n", "m", "f", "s")
#: one output key per Loop type: BT.CPP refuses two port types for one entry
LOOP_KEYS = {"LoopInt": "vi", "LoopDouble": "vd", "LoopString": "vs", "LoopBool": "vb"}
LOOP_QUEUES = {"LoopInt": ("1;2;3", "0", "5;-1", ""), "LoopDouble": ("1.5;2", "0.25"),
               "LoopString": ("a;b;c", "x"), "LoopBool": ("true;false", "1;0;true")}
#: the root entries a scripted tree may write, for the final blackboard comparison (not
#: "q": BT.CPP turns a string queue into a deque in place, get_string then fails)
FINAL_KEYS = ("n", "m", "f", "s", "x", "y", "z", "vi", "vd", "vs", "vb")
PRE_CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while")
POST_CONDITIONS = ("_onSuccess", "_onFailure", "_post", "_onHalted")


class _ScriptedGenerator(_Generator):
    """`_Generator` plus the scripting nodes and attributes (see `generate_scripted`)."""

    def __init__(self, seed: int) -> None:
        super().__init__(seed)
        self.subtree_depth = 0

    # -- script text ---------------------------------------------------------------
    def key(self, name: str) -> str:
        # inside a SubTree the script entries live on the root blackboard: '@n' finds
        # them; a bare name there is a local entry (or an error), now and then on purpose
        if self.subtree_depth and self.rng.random() < 0.9:
            return "@" + name
        if not self.subtree_depth and self.rng.random() < 0.15:
            return "@" + name
        return name

    def expression(self) -> str:
        k, rng = self.key, self.rng
        small = lambda: str(rng.randint(0, 4))  # noqa: E731
        forms = [
            lambda: f"{k('n')} > {small()}",
            lambda: f"{k('n')} < {small()}",
            lambda: f"{k('n')} == {small()}",
            lambda: f"{k('m')} >= {small()}",
            lambda: f"{k('n')} != {k('m')}",
            lambda: k("f"),
            lambda: f"!{k('f')}",
            lambda: f"{k('s')} == 'a'",
            lambda: f"{k('n')} > {small()} && {k('m')} < {small()}",
            lambda: f"{k('n')} == {small()} || {k('f')}",
            lambda: f"{k('n')} + {k('m')} >= {small()}",
            lambda: rng.choice(("true", "false", "1", "0")),
        ]
        if rng.random() < 0.04:   # a SetBlackboard key: a string, and maybe not there yet
            return f"{rng.choice(KEYS)} == '1'"
        return rng.choice(forms)()

    def assignment(self) -> str:
        k, rng = self.key, self.rng
        forms = [
            lambda: f"{k('n')} += 1",
            lambda: f"{k('n')} := {k('n')} + 1",
            lambda: f"{k('m')} := {rng.randint(0, 3)}",
            lambda: f"{k('m')} -= 1",
            lambda: f"{k('f')} := !{k('f')}",
            lambda: f"{k('f')} := {k('n')} > {rng.randint(0, 3)}",
            lambda: f"{k('s')} := {k('s')} == 'a' ? 'b' : 'a'",
            lambda: f"{k('n')} := {k('n')} > 3 ? 0 : {k('n')} + 1",
            lambda: f"{k('m')} := {k('n')} - {k('m')} - 1",
            lambda: f"{k('m')} *= 2",
        ]
        return "; ".join(rng.choice(forms)() for _ in range(rng.choice((1, 1, 2))))

    def init_script(self) -> _Node:
        rng = self.rng
        code = (f"n := {rng.randint(0, 2)}; m := {rng.randint(0, 2)}; "
                f"f := {rng.choice(('true', 'false'))}; s := '{rng.choice('ab')}'")
        return _Node("Script", {"code": code})

    # -- leaves ------------------------------------------------------------------------
    def reader(self) -> _Node:
        node_id = f"K{len(self.readers)}"
        pool = KEYS + SCRIPT_KEYS + tuple(LOOP_KEYS.values())
        self.readers[node_id] = self.key(self.rng.choice(pool)) if self.rng.random() < 0.5 \
            else self.rng.choice(pool)
        return _Node(node_id)

    def leaf(self) -> _Node:
        r = self.rng.random()
        if r < 0.18:
            node = _Node("Script", {"code": self.assignment()})
        elif r < 0.28:
            node = _Node("ScriptCondition", {"code": self.expression()})
        elif r < 0.32:
            node = _Node("WasEntryUpdated", {"entry": self.entry()})
        else:
            node = super().leaf()
        return self.decorate(node)

    def instant(self, depth: int) -> _Node:
        """A subtree that never returns RUNNING (no actions), for the *Updated decorators:
        BT.CPP 4.8.2's EntryUpdatedDecorator::halt() does not halt a RUNNING child."""
        r = self.rng.random()
        if r < 0.3:
            return _Node("Script", {"code": self.assignment()})
        if r < 0.5:
            return _Node("ScriptCondition", {"code": self.expression()})
        if r < 0.7 or depth >= self.max_depth:
            return self.condition()
        return _Node(self.rng.choice(("Sequence", "Fallback")),
                     children=[self.instant(depth + 1) for _ in range(self.rng.randint(1, 3))])

    def entry(self) -> str:
        name = self.rng.choice(("n", "m", "f", "x", "vi"))
        key = self.key(name) if name in SCRIPT_KEYS else name
        # not "{x}": the BT::Any port makes x an Any entry, and BT.CPP's SetBlackboard
        # then fails to write it (test_diff_scripted.test_entry_port_breaks_set_blackboard)
        return "{" + key + "}" if name != "x" and self.rng.random() < 0.5 else key

    # -- inner nodes -------------------------------------------------------------------
    def node(self, depth: int) -> _Node:
        if depth < self.max_depth and self.rng.random() < 0.22:
            return self.decorate(self.scripting_node(depth))
        node = super().node(depth)
        if node.tag.startswith(("C", "A", "K")) and node.tag[1:].isdigit():
            return node   # a leaf: decorated in leaf()
        return self.decorate(node)

    def scripting_node(self, depth: int) -> _Node:
        r = self.rng.random()
        if r < 0.25:
            return _Node("Precondition", {
                "if": self.expression(),
                "else": self.rng.choice(("SUCCESS", "FAILURE", "SKIPPED", "RUNNING", "FAILURE"))},
                [self.node(depth + 1)])
        if r < 0.55:
            tag = self.rng.choice(tuple(LOOP_KEYS))
            attrs = {"value": "{" + LOOP_KEYS[tag] + "}"}
            if self.rng.random() < 0.5:
                attrs["if_empty"] = self.rng.choice(("SUCCESS", "FAILURE", "SKIPPED"))
            if tag == "LoopInt" and self.rng.random() < 0.3 and not self.subtree_depth:
                # a queue on the blackboard, written by a Script just before the loop
                attrs["queue"] = "{q}"
                values = ";".join(str(self.rng.randint(0, 3)) for _ in range(self.rng.randint(1, 3)))
                return _Node("Sequence", children=[
                    _Node("Script", {"code": f"q := '{values}'"}),
                    _Node(tag, attrs, [self.node(depth + 1)])])
            attrs["queue"] = self.rng.choice(LOOP_QUEUES[tag])
            return _Node(tag, attrs, [self.node(depth + 1)])
        tag = self.rng.choice(("SkipUnlessUpdated", "WaitValueUpdate"))
        child = self.instant(depth + 1)
        updated = _Node(tag, {"entry": self.entry()}, [child])
        if self.rng.random() < 0.5:   # something that writes the entry, now and then
            writer = _Node("Script", {"code": self.assignment()})
            return _Node("Sequence", children=[writer, updated])
        return updated

    def decorate(self, node: _Node) -> _Node:
        rng = self.rng
        if rng.random() < 0.3:
            for attr in rng.sample(PRE_CONDITIONS, rng.choice((1, 1, 2))):
                node.attrs[attr] = self.expression()
        if rng.random() < 0.25:
            for attr in rng.sample(POST_CONDITIONS, rng.choice((1, 1, 2))):
                node.attrs[attr] = self.assignment() if attr != "_onHalted" else self.constant()
        return node

    def constant(self) -> str:
        """An `_onHalted` script that cannot fail: BT.CPP halts the tree in its destructor
        (after a tick that threw), where a throwing script aborts the process."""
        name = self.rng.choice(("m", "s", "f"))
        value = {"m": str(self.rng.randint(0, 3)), "s": "'h'", "f": "true"}[name]
        return f"{self.key(name)} := {value}"

    def subtree(self, depth: int) -> _Node:
        self.subtree_depth += 1
        try:
            return super().subtree(depth)
        finally:
            self.subtree_depth -= 1

    def build(self) -> str:
        self.max_depth = self.rng.randint(1, 5)
        body = self.node(0)
        if self.rng.random() < 0.95:
            body = _Node("Sequence", children=[self.init_script(), body])
        out = ['<root BTCPP_format="4" main_tree_to_execute="Main">']
        _Node("BehaviorTree", {"ID": "Main"}, [body]).render(1, out)
        for tree_id in sorted(self.subtrees):
            _Node("BehaviorTree", {"ID": tree_id}, [self.subtrees[tree_id]]).render(1, out)
        out.append("</root>")
        return "\n".join(out) + "\n"


def generate_scripted(seed: int) -> Case:
    """A random tree for ``seed`` mixing scripted pre/post-conditions, script nodes and
    blackboard writes with the control nodes of `generate` (deterministic)."""
    return case_of(_ScriptedGenerator, seed)


if __name__ == "__main__":   # python tests/treegen.py SEED: print one case
    import sys

    # python tests/treegen.py --scripted SEED: a scripted case (generate_scripted)
    args = [a for a in sys.argv[1:] if a != "--scripted"]
    make = generate_scripted if "--scripted" in sys.argv[1:] else generate
    print(make(int(args[0]) if args else 0).describe())
