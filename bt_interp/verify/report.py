"""`btrun verify` output: text (the verdict, each property, counterexamples tick by tick, the size of the
exploration and what was abstracted), json, github annotations and SARIF (as `btrun validate`)."""

from __future__ import annotations

import json
from typing import Any, Callable, Sequence

from ..core.errors import Diagnostic
from ..core.model import SourceLoc
from ..core.errors import printable
from . import EXIT_HOLDS, EXIT_INCOMPLETE, EXIT_VIOLATED, VerifyResult

MAX_LEAVES_SHOWN = 60


def text_lines(res: VerifyResult) -> list[str]:
    code = res.exit_code
    n = len(res.results)
    if code == EXIT_HOLDS:
        head = f"{n} propert{'y holds' if n == 1 else 'ies hold'} over every run"
    elif code == EXIT_VIOLATED:
        bad = sum(1 for r in res.results if r.holds is False)
        head = f"{bad} of {n} propert{'y' if n == 1 else 'ies'} violated"
    else:
        head = "not decided: the exploration was incomplete (nothing is proved)"
    out = [f"verify {res.file} (tree {res.tree_id}): {head}"]
    width = max((len(r.name) for r in res.results), default=8)
    for r in res.results:
        if r.holds is True:
            out.append(f"  {r.name:<{width}}  holds" + (f"  ({r.note})" if r.note else ""))
        elif r.holds is None:
            out.append(f"  {r.name:<{width}}  UNKNOWN  ({r.note})")
        else:
            v = r.violation
            assert v is not None
            cx = res.counterexamples.get(r.name)
            msg = cx.message if cx is not None else v.message
            where = f" at tick {v.tick}" if v.tick else ""
            out.append(f"  {r.name:<{width}}  VIOLATED{where}: {msg}")
            if cx is not None:
                loop = f", ticks {cx.loop_from}-{len(cx.ticks)} repeat forever" if cx.loop_from else ""
                out.append(f"    shortest counterexample ({len(cx.ticks)} tick{'s' if len(cx.ticks) != 1 else ''}"
                           f"{loop}):")
                for t in cx.ticks:
                    shown = ", ".join(f"{a} {b}" for a, b in t.leaves[:MAX_LEAVES_SHOWN])
                    if len(t.leaves) > MAX_LEAVES_SHOWN:
                        shown += f", ... ({len(t.leaves) - MAX_LEAVES_SHOWN} more)"
                    timers = ""
                    if t.timers:
                        timers = "  [timers: " + ", ".join("fired" if x else "not yet" for x in t.timers) + "]"
                    mark = "  <- " + r.name if t.tick == cx.tick else ""
                    out.append(f"      tick {t.tick}: root {t.status.name}: {shown or '(no plugin leaf ticked)'}"
                               f"{timers}{mark}")
    out.append(f"explored: {res.states} state(s), {res.transitions} transition(s) ({res.paths} tick paths run, "
               f"{res.summaries} node summaries) in {res.seconds:.2f} s"
               + ("" if res.complete else "  INCOMPLETE (state limit reached)"))
    out.append("abstracted:")
    out.extend(f"  - {a}" for a in res.abstracted)
    cls = res.classification
    out.append("classified (registry metadata and the tree's shape):")
    for k in ("safety checks", "abort latch", "abort goal", "safety responses", "mission actions"):
        out.append(f"  {k}: {', '.join(cls.get(k, [])) or '(none)'}")
    return [printable(line) for line in out]


def diagnostics(res: VerifyResult, loc: SourceLoc | None) -> list[Diagnostic]:
    out = []
    for r in res.results:
        if r.holds is True:
            continue
        cx = res.counterexamples.get(r.name)
        if r.holds is None:
            msg, sev = f"verify {r.name}: not decided ({r.note})", "warning"
        else:
            assert r.violation is not None
            msg = (f"verify {r.name}: violated at tick {r.violation.tick}: "
                   f"{cx.message if cx else r.violation.message}")
            if cx is not None:
                msg += " (shortest run: " + "; ".join(
                    f"tick {t.tick}: " + ", ".join(f"{a} {b}" for a, b in t.leaves[:12]) for t in cx.ticks) + ")"
            sev = "error"
        where = loc
        if r.violation is not None and r.violation.nodes:
            where = r.violation.nodes[0].node.loc or loc
        out.append(Diagnostic(msg, where, code=f"verify-{r.name}", severity=sev))
    return out


def _gh_escape(s: str) -> str:
    """A workflow command's message, escaped as GitHub's toolkit does (as `btrun validate`)."""
    return s.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def _gh_property(s: str) -> str:
    return _gh_escape(s).replace(":", "%3A").replace(",", "%2C")


def emit(results: Sequence[VerifyResult], fmt: str, echo: Callable[[str], None],
         locs: dict[str, SourceLoc | None]) -> None:
    if fmt == "json":
        echo(json.dumps(results[0].as_dict() if len(results) == 1 else [r.as_dict() for r in results], indent=2))
        return
    if fmt == "sarif":
        from importlib.metadata import version

        from ..loading.sarif import to_sarif
        echo(json.dumps(to_sarif({r.file: diagnostics(r, locs.get(r.file)) for r in results},
                                 version("bt_interp")), indent=2))
        return
    if fmt == "github":
        for r in results:
            for d in diagnostics(r, locs.get(r.file)):
                loc = d.loc
                file = _gh_property(printable(loc.file or r.file if loc else r.file))
                where = f"file={file},line={loc.line or 1},col={loc.col or 1}" if loc else f"file={file}"
                echo(f"::{'error' if d.severity == 'error' else 'warning'} {where}::{_gh_escape(printable(d.message))}")
            echo(printable(f"verify {r.file}: " + {EXIT_HOLDS: "every property holds",
                                                     EXIT_VIOLATED: "violated",
                                                     EXIT_INCOMPLETE: "incomplete"}[r.exit_code]
                           + f" ({r.states} states, {r.seconds:.2f} s)"))
        return
    for i, r in enumerate(results):
        if i:
            echo("")
        for line in text_lines(r):
            echo(line)


def run(trees: Sequence[str], *, properties: Sequence[str], spec: str | None, trace: str | None, fmt: str,
        plugins: Sequence[str], default_plugins: bool, include_roots: Sequence[str], max_states: int,
        echo: Callable[[str], None]) -> int:
    """`btrun verify`: the exit code (0 every property holds, 1 a counterexample, 4 incomplete);
    a load, spec or usage problem raises LoadError (exit 2)."""
    from ..run.runner import make_registry
    from . import verify

    if trace and len(trees) > 1:
        from ..core.errors import LoadError
        raise LoadError("--trace writes one counterexample: give one tree with it", code="usage")
    registry = make_registry(tuple(plugins), default_plugins)
    results = []
    locs: dict[str, Any] = {}
    for t in trees:
        res = verify(t, properties or None, spec, registry=registry, trace=trace if len(trees) == 1 else None,
                     include_roots=include_roots, max_states=max_states)
        results.append(res)
        locs[t] = SourceLoc(t, 1, 1)
    emit(results, fmt, echo, locs)
    if trace and len(trees) == 1 and any(r.exit_code == EXIT_VIOLATED for r in results):
        if fmt == "text":
            echo(f"counterexample trace written to {trace} (btrun replay {trace})")
    codes = [r.exit_code for r in results]
    return EXIT_VIOLATED if EXIT_VIOLATED in codes else (EXIT_INCOMPLETE if EXIT_INCOMPLETE in codes else EXIT_HOLDS)


__all__ = ["run", "emit", "text_lines", "diagnostics"]
