"""`btrun nodes`: the registry as a table, or as a Groot2 `<TreeNodesModel>` palette."""

from __future__ import annotations

from xml.sax.saxutils import escape, quoteattr

from ..nodes.ports import type_name


def node_table(types) -> str:
    out = []
    for kind in ("Control", "Decorator", "Action", "Condition", "SubTree"):
        group = [nt for nt in types if nt.kind == kind]
        if not group:
            continue
        out.append(f"{kind}s:" if kind != "SubTree" else "SubTree:")
        for nt in sorted(group, key=lambda t: t.id):
            ports = []
            for p in nt.ports.values():
                arrow = {"input": "", "output": "out ", "inout": "inout "}[p.direction]
                d = "" if p.required or p.default_string is None else f"={p.default_string}"
                ports.append(f"{arrow}{p.name}:{type_name(p.type)}{d}")
            line = f"  {nt.id}"
            if ports:
                line += "(" + ", ".join(ports) + ")"
            if nt.description:
                line += f"  — {nt.description}"
            if not nt.builtin and nt.source:
                line += f"  [{nt.source}]"
            out.append(line)
        out.append("")
    return "\n".join(out)


def groot_palette(types) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<root BTCPP_format="4">', "  <TreeNodesModel>"]
    for nt in sorted(types, key=lambda t: (t.kind, t.id)):
        if nt.id == "SubTree":
            continue
        tag = nt.kind
        inner = []
        for p in nt.ports.values():
            ptag = {"input": "input_port", "output": "output_port", "inout": "inout_port"}[p.direction]
            attrs = f' name={quoteattr(p.name)} type={quoteattr(type_name(p.type))}'
            if p.default_string is not None:
                attrs += f" default={quoteattr(p.default_string)}"
            desc = escape(p.description or "")
            inner.append(f"      <{ptag}{attrs}>{desc}</{ptag}>" if desc else f"      <{ptag}{attrs}/>")
        if nt.description:
            inner.append(f"      <description>{escape(nt.description)}</description>")
        if inner:
            lines.append(f"    <{tag} ID={quoteattr(nt.id)}>")
            lines.extend(inner)
            lines.append(f"    </{tag}>")
        else:
            lines.append(f"    <{tag} ID={quoteattr(nt.id)}/>")
    lines += ["  </TreeNodesModel>", "</root>", ""]
    return "\n".join(lines)


__all__ = ["node_table", "groot_palette"]
