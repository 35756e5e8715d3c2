"""`btrun validate --format sarif`: problems as SARIF 2.1.0, for code-scanning dashboards.

One run, tool `btrun`; one rule per diagnostic code (`unknown-node`, `port`, `v3` ...); one
result per diagnostic, located at its file (relative to the current folder when inside it, as
GitHub code scanning expects, with `uriBaseId` `%SRCROOT%`), line and column.  A hint is part of
the message text.  The output is checked against the OASIS schema in the tests
(`tests/data/sarif/sarif-schema-2.1.0.json`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from ..core.errors import Diagnostic

SARIF_SCHEMA = "https://docs.oasis-open.org/sarif/sarif/v2.1.0/errata01/os/schemas/sarif-schema-2.1.0.json"


def _uri(file: str) -> tuple[str, bool]:
    """A file as a URI reference: relative (to %SRCROOT%, the current folder) when inside it."""
    p = Path(file)
    try:
        rel = p.resolve().relative_to(Path.cwd().resolve())
        return rel.as_posix(), True
    except ValueError:
        return p.resolve().as_uri(), False


def to_sarif(results: Mapping[str, Sequence[Diagnostic]], version: str, *,
             skipped: Sequence[tuple[str, str]] = (), summary: str | None = None) -> dict[str, Any]:
    """The SARIF log of one `validate` run: `results` maps each checked file to its diagnostics;
    `skipped` (path, why) what was not looked at (a folder ends in `/`) and `summary` the run's
    summary line: both go to the run's invocation as notifications (level `note`)."""
    rules: dict[str, int] = {}
    out: list[dict[str, Any]] = []
    for file, diags in results.items():
        for d in diags:
            code = d.code or "error"
            rules.setdefault(code, len(rules))
            text = d.message + (f" (hint: {d.hint})" if d.hint else "")
            where = d.loc.file if d.loc is not None and d.loc.file else file
            uri, relative = _uri(where)
            artifact: dict[str, Any] = {"uri": uri}
            if relative:
                artifact["uriBaseId"] = "%SRCROOT%"
            physical: dict[str, Any] = {"artifactLocation": artifact}
            if d.loc is not None and d.loc.line and d.loc.line > 0:
                physical["region"] = {"startLine": d.loc.line, "startColumn": max(1, d.loc.col or 1)}
            out.append({"ruleId": code, "ruleIndex": rules[code],
                        "level": "error" if d.severity == "error" else "warning",
                        "message": {"text": text}, "locations": [{"physicalLocation": physical}]})
    driver = {"name": "btrun", "semanticVersion": version, "version": version,
              "rules": [{"id": code, "name": _rule_name(code),
                         "shortDescription": {"text": f"btrun validate: {code.replace('-', ' ')}"}}
                        for code in rules]}
    root = Path.cwd().resolve().as_uri() + "/"
    notes: list[dict[str, Any]] = []
    if summary is not None:
        notes.append({"level": "note", "message": {"text": summary}})
    for path, why in skipped:
        uri, relative = _uri(path.rstrip("/") or path)
        artifact = {"uri": uri + ("/" if path.endswith("/") and not uri.endswith("/") else "")}
        if relative:
            artifact["uriBaseId"] = "%SRCROOT%"
        notes.append({"level": "note", "message": {"text": f"not checked: {path}: {why}"},
                      "locations": [{"physicalLocation": {"artifactLocation": artifact}}]})
    invocation = {"executionSuccessful": True, "toolExecutionNotifications": notes}
    return {"$schema": SARIF_SCHEMA, "version": "2.1.0",
            "runs": [{"tool": {"driver": driver}, "results": out, "invocations": [invocation],
                      "originalUriBaseIds": {"%SRCROOT%": {"uri": root}},
                      "columnKind": "unicodeCodePoints"}]}


def _rule_name(code: str) -> str:
    return "".join(part.capitalize() for part in code.replace("_", "-").split("-")) or "Error"


__all__ = ["to_sarif", "SARIF_SCHEMA"]
