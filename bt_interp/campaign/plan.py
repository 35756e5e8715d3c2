"""Campaign plans: YAML -> validated `Plan` -> the list of runs (`RunSpec`) to fly.

A plan names a base scenario and how to vary it:

* ``faults:`` a grid of fault kinds x injections (times in seconds, or phase names whose
  triggers live in ``phases:``), the paper's "every fault at every moment";
* ``grid:`` other scenario values to sweep (``world.current.north: [0, 0.2]``);
* ``samples:`` seeded random draws of scenario values (currents, acoustic loss and latency,
  bathymetry, sensor noise);

and the properties each run must satisfy.  The runs are the product of the fault grid, the
value grid and the samples, in that order.  Every run's seed derives from the campaign seed
and the run's own parameters, so a run is the same wherever and whenever it is flown, and
reordering a plan does not change the runs it keeps.

Errors are reported where they are, ``plan.yaml:12:5: error: ...`` with the line and a hint,
like tree and scenario files.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import os
import random
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, Sequence


from ..core.errors import Diagnostic, LoadError, did_you_mean
from ..core.model import SourceLoc
from ..core import confine
from ..core.resources import data_dir
from ..formats.yamlloc import Locator, compose, nonfinite_diagnostics, path_text, read_text, recognise, schema_validator

SCHEMA_PATH = data_dir("schemas") / "campaign.schema.json"

#: faults that call for an abort (the paper, Section III: drop the weight and surface)
ABORT_FAULTS = ("leak", "prop_stuck", "actuator_stuck", "cannot_ascend", "cannot_descend", "over_depth",
                "under_altitude", "low_battery")

#: of those, the faults that call for the irreversible drop weight (issue 24: the paper's tree answers
#: under altitude and a low battery with a powered ascent)
WEIGHT_DROP_FAULTS = ("leak", "prop_stuck", "actuator_stuck", "cannot_ascend", "cannot_descend", "over_depth")

#: injection phases for the shipped scenarios (go over Wi-Fi, continue acoustically, a lawnmower)
DEFAULT_PHASES: dict[str, dict] = {
    "transit": {"when": {"at_surface": True, "ship_distance_gt": 25}},
    "preparation": {"when": {"message_delivered": "go", "depth_gt": 2}},
    "survey_start": {"when": {"message_delivered": "continue"}, "delay": 5},
    "mid_leg": {"when": {"waypoint_reached": 2}, "delay": 60},
    "replanned_survey": {"when": {"message_delivered": "waypoints"}, "delay": 120},
}


@dataclass
class RunSpec:
    """One run of a campaign: its parameters, seed and the full scenario it flies."""

    index: int
    params: dict[str, Any]
    seed: int
    scenario: dict
    key: str = ""

    @property
    def run_id(self) -> str:
        return f"r{self.index:05d}"


@dataclass
class Plan:
    data: dict
    path: Path | None
    base: dict
    base_name: str
    seed: int
    rate: float
    sim_time: float | None
    wall_time: float
    properties: list[tuple[str, dict]]
    abort_faults: tuple[str, ...]
    weight_drop_faults: tuple[str, ...]
    name: str = "campaign"
    _nodes: dict = field(default_factory=dict, repr=False)
    #: the include roots its files (base scenario, grids) must be inside
    roots: tuple[str, ...] = ()

    def loc(self, *path: Any, key: str | None = None) -> SourceLoc | None:
        return Locator(self._nodes, self.path)(tuple(path), key)

    def expand(self) -> list[RunSpec]:
        """Every run of the plan, in order.  Raises LoadError if a variation makes a bad scenario."""
        return expand(self)


# ------------------------------------------------------------------------------------------
# loading
# ------------------------------------------------------------------------------------------

PLAN_KEYS = ("base", "faults", "grid", "samples", "properties", "phases", "limits", "seed", "rate", "name",
             "description", "abort_faults", "weight_drop_faults")


def load_plan(path: str | Path, *, include_roots: Sequence[str | os.PathLike[str]] = ()) -> Plan:
    """Load a campaign plan.  Its `base:` scenario (and that scenario's grid) must be a shipped
    scenario name or a file inside the plan's folder or `include_roots` (see `bt_interp.core.confine`)."""
    path = Path(path)
    if not path.is_file():
        shipped = data_dir("campaigns") / f"{path}.yaml"
        if "/" not in str(path) and shipped.is_file():
            path = shipped
        else:
            raise LoadError(f"campaign plan '{path}' not found", hint="give a path to a plan YAML file "
                            "(shipped: campaigns/faults.yaml, campaigns/montecarlo.yaml)", code="file-not-found")
    roots = confine.roots_for(path, include_roots)
    confine.resolve(str(path), roots, None, "campaign plan")
    return loads_plan(read_text(path, "campaign plan"), path=path, include_roots=roots)


def loads_plan(text: str, path: str | Path | None = None, *,
               include_roots: Sequence[str | os.PathLike[str]] = ()) -> Plan:
    path = Path(path) if path is not None else None
    src = text if path is None else None
    recognise(text, path, PLAN_KEYS, "campaign plan")
    roots = confine.roots_for(path, include_roots) if path is not None else \
        confine.roots_for(None, include_roots or (Path.cwd(),))
    data, nodes = compose(text, path)
    if not isinstance(data, dict):
        raise LoadError([Diagnostic("a campaign plan must be a mapping (base:, faults:, properties:, ...)",
                                    SourceLoc(str(path) if path else None, 1, 1, text=src), code="schema")])
    locate = Locator(nodes, path, src)
    diags = nonfinite_diagnostics(data, locate, "plan") or _schema_diagnostics(data, locate)
    if diags:
        raise LoadError(diags)
    diags = []
    phases = {**DEFAULT_PHASES, **data.get("phases", {})}
    for i, inj in enumerate(data.get("faults", {}).get("inject", [])):
        if isinstance(inj, str) and inj not in phases:
            diags.append(Diagnostic(f"unknown phase '{inj}'", locate(("faults", "inject", i)),
                                    did_you_mean(inj, phases) or "define it under 'phases:' "
                                    "(e.g. survey: {when: {waypoint_reached: 2}, delay: 20}) or give a time in s",
                                    code="plan"))
    for name, spec in data.get("phases", {}).items():
        if ("at" in spec) == ("when" in spec):
            diags.append(Diagnostic(f"phase '{name}' needs exactly one of 'at' or 'when'",
                                    locate(("phases", name)), "e.g. {when: {waypoint_reached: 2}, delay: 20}",
                                    code="plan"))
    if diags:
        raise LoadError(diags)

    from ..backends.sim.scenario import load_scenario
    base_ref = data["base"]
    base_path = Path(base_ref)
    if path is not None and not base_path.is_absolute():
        base_path = path.parent / base_path
    is_name = "/" not in base_ref and "\\" not in base_ref and base_path.suffix not in (".yaml", ".yml")
    try:
        if is_name and not base_path.is_file():
            base_sc = load_scenario(base_ref)  # a shipped scenario, by name
        else:
            confine.resolve(str(base_path), roots, locate(("base",)), "base scenario", shown=repr(base_ref))
            base_sc = load_scenario(base_path if base_path.is_file() else base_ref, include_roots=roots,
                                    loc=locate(("base",)))
    except LoadError as exc:
        if exc.code in ("unknown-scenario", "file-not-found"):
            raise LoadError([Diagnostic(exc.message, locate(("base",)), exc.hint, code="plan")]) from None
        raise
    limits = data.get("limits", {})
    props: list[Any] = []
    for item in data.get("properties", []) or []:
        if isinstance(item, str):
            props.append((item, {}))
        else:
            (name, args), = item.items()
            props.append((str(name), dict(args or {})))
    if not data.get("properties"):
        from .properties import DEFAULT_PROPERTIES
        props = [(n, {}) for n in DEFAULT_PROPERTIES]
    abort_faults: list[str] | tuple[str, ...] = data.get("abort_faults", ABORT_FAULTS)
    return Plan(data=data, path=path, base=base_sc.as_dict(), base_name=base_sc.name, roots=roots,
                seed=int(data.get("seed", 0)), rate=float(data.get("rate", 10.0)),
                sim_time=float(limits["sim_time"]) if "sim_time" in limits else base_sc.time_limit,
                wall_time=float(limits.get("wall_time", 120.0)), properties=props,
                abort_faults=tuple(abort_faults),
                weight_drop_faults=tuple(data.get("weight_drop_faults",
                                                  [f for f in abort_faults if f in WEIGHT_DROP_FAULTS])),
                name=str(data.get("name") or (path.stem if path else "campaign")), _nodes=nodes)


# ------------------------------------------------------------------------------------------
# expanding
# ------------------------------------------------------------------------------------------

def derive_seed(*parts: Any) -> int:
    """A 31-bit seed from any JSON-able parts (stable across processes and machines)."""
    h = hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).digest()
    return int.from_bytes(h[:4], "big") & 0x7FFFFFFF


def run_key(params: Mapping[str, Any], seed: int) -> str:
    """What identifies a run in a results file (resume skips runs whose key is there)."""
    return hashlib.sha256(json.dumps([params, seed], sort_keys=True, default=str).encode()).hexdigest()[:16]


#: the most runs one plan may make (every run is a scenario in memory before any is flown)
MAX_RUNS = 100_000


def expand(plan: Plan) -> list[RunSpec]:
    from ..backends.sim import FAULT_KINDS
    data = plan.data
    axes: list[tuple[str, list, tuple]] = []       # (parameter name, values, plan path for errors)
    faults: Any = data.get("faults")
    if faults:
        kinds = list(FAULT_KINDS) if faults["kinds"] == "all" else list(faults["kinds"])
        axes.append(("fault", kinds, ("faults", "kinds")))
        axes.append(("inject", list(faults.get("inject", [0])), ("faults", "inject")))
    for dotted, values in (data.get("grid") or {}).items():
        axes.append((dotted, list(values), ("grid", dotted)))
    samples = data.get("samples")
    n_samples = int(samples["count"]) if samples else 0
    sample_seed = int(samples.get("seed", plan.seed)) if samples else 0
    draws = [_draw(samples["vary"], random.Random(derive_seed("sample", sample_seed, j)))
             for j in range(n_samples)] if samples else [None]
    phases = {**DEFAULT_PHASES, **data.get("phases", {})}
    total = max(1, n_samples)
    for a in axes:
        total *= len(a[1])
    if total > MAX_RUNS:
        raise LoadError([Diagnostic(f"the plan makes {total:,} runs (the limit is {MAX_RUNS:,})",
                                    plan.loc(*(axes[0][2] if axes else ("samples",))), code="plan",
                                    hint="fewer fault kinds, injections, grid values or samples")])

    runs: list[RunSpec] = []
    checked: set = set()
    cells = itertools.product(*[a[1] for a in axes]) if axes else [()]
    inject_axis = next((i for i, a in enumerate(axes) if a[0] == "inject"), None)
    for cell in cells:
        if inject_axis is not None and cell[0] == "none" and cell[inject_axis] != axes[inject_axis][1][0]:
            continue          # no fault: one run per other cell, whatever the injection would have been
        for j, draw in enumerate(draws):
            params: dict[str, Any] = {}
            for (name, _, _), value in zip(axes, cell):
                params[name] = value
            if draw is not None:
                params["sample"] = j
                params.update(draw)
            sc = copy.deepcopy(plan.base)
            fault = params.get("fault")
            if fault and fault != "none":
                spec: dict[str, Any] = {"kind": fault}
                spec.update((faults.get("params") or {}).get(fault, {}))
                inj = params.get("inject", 0)
                if isinstance(inj, str):
                    spec.update(copy.deepcopy(phases[inj]))
                else:
                    spec["at"] = float(inj)
                if "clears_after" in faults:
                    spec["clears_after"] = faults["clears_after"]
                sc.setdefault("faults", [])
                sc["faults"] = list(sc["faults"]) + [spec]
            elif fault == "none":
                params["inject"] = None
            for (name, _, jp), value in zip(axes, cell):
                if name not in ("fault", "inject"):
                    _set_path(sc, name, value, plan, jp)
            if draw is not None:
                for name, value in draw.items():
                    _set_path(sc, name, value, plan, ("samples", "vary", name))
            seed = derive_seed("run", plan.seed, params)
            sc["seed"] = seed
            if plan.sim_time is not None:
                sc["time_limit"] = plan.sim_time
            sc["name"] = f"{plan.name}-r{len(runs):05d}"
            _check_scenario(sc, params, plan, axes, checked)
            runs.append(RunSpec(index=len(runs), params=params, seed=seed, scenario=sc, key=run_key(params, seed)))
    return runs


def _draw(vary: Mapping[str, Mapping[str, Any]], rng: random.Random) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in vary:                      # in file order: the stream is stable
        (dist, arg), = vary[name].items()
        if dist == "uniform":
            v: Any = rng.uniform(float(arg[0]), float(arg[1]))
        elif dist == "normal":
            v = rng.gauss(float(arg[0]), float(arg[1]))
        elif dist == "integers":
            v = rng.randint(int(arg[0]), int(arg[1]))
        else:
            v = arg[rng.randrange(len(arg))]
        out[name] = round(v, 6) if isinstance(v, float) else v
    return out


def _set_path(sc: dict, dotted: str, value: Any, plan: Plan, jp: tuple) -> None:
    parts = dotted.split(".")
    node: Any = sc
    for i, part in enumerate(parts[:-1]):
        nxt = _get(node, part)
        if nxt is None:
            if isinstance(node, dict):
                nxt = node[part] = {}
            else:
                raise LoadError([Diagnostic(f"'{dotted}': '{'.'.join(parts[:i + 1])}' is not in the base scenario",
                                            plan.loc(*jp[:-1], key=jp[-1]), code="plan")])
        node = nxt
    last = parts[-1]
    if isinstance(node, list):
        try:
            node[int(last)] = value
            return
        except (ValueError, IndexError):
            raise LoadError([Diagnostic(f"'{dotted}': no item {last} in the base scenario's list",
                                        plan.loc(*jp[:-1], key=jp[-1]), code="plan")]) from None
    if not isinstance(node, dict):
        raise LoadError([Diagnostic(f"'{dotted}': '{'.'.join(parts[:-1])}' is a value, not a mapping",
                                    plan.loc(*jp[:-1], key=jp[-1]), code="plan")])
    node[last] = value


def _get(node: Any, part: str) -> Any:
    if isinstance(node, dict):
        return node.get(part)
    if isinstance(node, list):
        try:
            return node[int(part)]
        except (ValueError, IndexError):
            return None
    return None


def _check_scenario(sc: dict, params: dict, plan: Plan, axes, checked: set) -> None:
    """Validate a varied scenario; blame the plan entry whose value made it invalid.
    Each distinct value of each axis is checked once (with whatever else it came with)."""
    sig = tuple(sorted((k, json.dumps(v, default=str)) for k, v in params.items() if k != "sample"))
    fresh = [kv for kv in sig if kv not in checked]
    if not fresh and "sample" not in params:
        return
    if "sample" in params and not fresh and params["sample"] > 0:
        return
    from ..backends.sim.scenario import scenario_from_dict
    try:
        scenario_from_dict(sc, include_roots=plan.roots)
    except LoadError as exc:
        d = exc.diagnostics[0]
        where: tuple[str, ...]
        where, key = ("faults",), "kinds"
        inj = params.get("inject")
        if d.message.startswith("faults[") and isinstance(inj, str):
            where, key = (("phases",), inj) if inj in plan.data.get("phases", {}) else (("faults",), "inject")
        elif d.message.startswith("faults[") and "fault" in params:
            where, key = ("faults",), "params" if plan.data["faults"].get("params") else "kinds"
        else:
          for name, _, jp in axes:
            if name in d.message or name.split(".")[-1] in d.message:
                where, key = jp[:-1], jp[-1]
                break
          else:
            for name in (plan.data.get("samples") or {}).get("vary", {}):
                if name.split(".")[-1] in d.message:
                    where, key = ("samples", "vary"), name
                    break
        raise LoadError([Diagnostic(f"run {params} makes an invalid scenario: {d.message}",
                                    plan.loc(*where, key=key), d.hint, code="plan")]) from None
    checked.update(fresh)


# ------------------------------------------------------------------------------------------
# locating errors (the same approach as the scenario loader: YAML nodes by JSON path)
# ------------------------------------------------------------------------------------------



@lru_cache(maxsize=1)
def _validator():
    return schema_validator(SCHEMA_PATH)


def _schema_diagnostics(data: dict, locate: Locator) -> list[Diagnostic]:
    diags: list[Diagnostic] = []
    seen: set = set()
    for err in _validator().iter_errors(data):
        if err.validator in ("oneOf", "anyOf") and err.context:
            from jsonschema.exceptions import best_match
            # the branch that got furthest into the value says what is wrong with it
            deepest = max(len(e.absolute_path) for e in err.context)
            err = best_match([e for e in err.context if len(e.absolute_path) == deepest])
        jp = tuple(err.absolute_path)
        where, v, hint = path_text(jp), err.validator, None
        if v == "additionalProperties" and "properties" in err.schema:
            allowed = sorted(err.schema["properties"])
            for extra in [k for k in err.instance if k not in err.schema["properties"]]:
                if (jp, extra) not in seen:
                    seen.add((jp, extra))
                    diags.append(Diagnostic(f"unknown key '{extra}' in {where}", locate(jp, str(extra)),
                                            did_you_mean(str(extra), allowed) or "allowed here: " + ", ".join(allowed),
                                            code="schema"))
            continue
        if v == "required":
            missing = [r for r in err.validator_value if r not in err.instance]
            msg, hint = f"{where} is missing required key '{missing[0]}'", f"add '{missing[0]}:'"
        elif v in ("enum", "const"):
            choices = [str(c) for c in (err.validator_value if v == "enum" else [err.validator_value])]
            msg = f"{where}: {err.instance!r} is not one of " + ", ".join(choices)
            hint = did_you_mean(str(err.instance), choices)
        elif v == "type":
            msg = f"{where} must be of type {err.validator_value}, not {type(err.instance).__name__}"
        else:
            msg = f"{where}: {err.message}"
        if (jp, msg) not in seen:
            seen.add((jp, msg))
            diags.append(Diagnostic(msg, locate(jp), hint, code="schema"))
    diags.sort(key=lambda d: (d.loc.line, d.loc.col) if d.loc else (0, 0))
    return diags


__all__ = ["Plan", "RunSpec", "load_plan", "loads_plan", "expand", "derive_seed", "run_key", "ABORT_FAULTS",
           "DEFAULT_PHASES", "SCHEMA_PATH"]
