"""`btrun`: the command line. The only place that prints and picks exit codes.

Exit codes: 0 the tree returned SUCCESS / the mission finalised / validation clean;
1 FAILURE / problems found; 2 load or usage error; 3 a plugin crashed in --strict mode;
4 a safe abort (aborted and surfaced); 5 finalised with harm or missed waypoints
(`bt_interp.run.verdict`); 6 an outcome of 0 with a --trace/--log file that could not be written;
128 + N a signal; 70 a bug of bt_interp.
"""

from __future__ import annotations

import json
import math
import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Mapping, Sequence, TypeVar

import click

from .cliopts import BackendName, FiniteFloat
from .run.observer import RunObserver
from ._version import __version__
from .core.errors import EXIT_INTERNAL, EXIT_LOAD, BTError, Diagnostic, printable, safe_line, safe_lines

from .formats import TREE_EXTENSIONS as TREE_SUFFIXES  # noqa: E402 - the one suffix table

if TYPE_CHECKING:  # pragma: no cover
    from .core.model import NodeModel
    from .engine.registry import Registry
    from .run.runner import RunOptions

F = TypeVar("F", bound=Callable[..., Any])


class DefaultGroup(click.Group):
    """`btrun FILE ...` means `btrun run FILE ...`."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        from .core.interrupts import end_startup
        end_startup()                     # from here a Ctrl-C is a KeyboardInterrupt that _handled reports
        _DEBUG["on"] = False              # (--debug sets it again for this command)
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h", "--version"):
            args = ["run"] + list(args)
        if not args or args[0] != "run":  # `btrun run` resumes the cyclic GC once set up (_fly)
            from .core._startup import resume_gc
            resume_gc()
        return super().parse_args(ctx, args)

    def invoke(self, ctx: click.Context) -> Any:
        with _handled():                  # every subcommand, and its own argument parsing
            return super().invoke(ctx)


def _include_root_option(fn: F) -> F:
    return click.option("--include-root", "include_roots", multiple=True, metavar="DIR",
                        type=click.Path(exists=True, file_okay=False),
                        help="Also read referenced files (includes, grids, plan bases) inside DIR "
                             "(repeatable; default: only the folder of the file named).")(fn)


#: `--debug`: a plugin's exception is printed with its whole traceback
_DEBUG = {"on": False}


def _set_debug(ctx: click.Context, param: click.Parameter, value: bool) -> bool:
    if value:
        _DEBUG["on"] = True
    return value


def _debug_option(fn: F) -> F:
    return click.option("--debug", is_flag=True, callback=_set_debug, expose_value=True, is_eager=True,
                        help="Print the whole traceback of a plugin's exception (loading or ticking).")(fn)


def _echo_traceback(exc: BaseException) -> None:
    """`--debug`: the traceback of what a plugin raised (the exception a bt_interp error wraps)."""
    if not _DEBUG["on"]:
        return
    inner = getattr(exc, "original", None) or exc.__cause__
    if inner is None or inner.__traceback__ is None:
        return
    import traceback
    _echo_err("".join(traceback.format_exception(type(inner), inner, inner.__traceback__)).rstrip("\n"))


def _echo_err(text: str) -> None:
    from .run.stdio import current
    own = current()                         # while a tree flies: btrun's own stderr (bt_interp.run.stdio)
    click.echo(safe_lines(text), err=True, **({"file": own[1]} if own else {}))


def _report(exc: BTError) -> int:
    for d in exc.diagnostics:
        _echo_err(d.format())
    n = sum(1 for d in exc.diagnostics if d.severity == "error")
    if n > 1:
        _echo_err(f"{n} errors")
    return exc.exit_code


@contextmanager
def _handled() -> Iterator[None]:
    """The one place that turns what a command raises into a message and an exit code (every
    subcommand runs inside it, `DefaultGroup.invoke`): a bt_interp error says itself and exits
    with its own code (2 load/usage, 3 a tick-time or plugin error that stopped a run), Ctrl-C
    exits 128 + the signal, a closed stdout quietly, an unreadable file 2, and anything else is
    a bug of bt_interp: exit 70 with a hint, never a traceback (unless BTRUN_DEBUG is set)."""
    try:
        yield
    except click.exceptions.Exit:
        raise
    except click.ClickException:
        raise
    except BTError as exc:
        _echo_traceback(exc)
        sys.exit(_report(exc))
    except KeyboardInterrupt as exc:
        from .core.interrupts import Interrupted
        signum = exc.signum if isinstance(exc, Interrupted) else 2
        _echo_err("interrupted" + (f" by {exc.name}" if isinstance(exc, Interrupted) else ""))
        sys.exit(128 + signum)
    except BrokenPipeError:
        # the reader of stdout went away (`btrun nodes | head -1`): stop quietly, as a shell's
        # SIGPIPE would (btrun run keeps flying instead: see _Stdout)
        _Stdout.echo("")
        sys.exit(128 + 13)
    except OSError as exc:
        _echo_err(f"error: {exc.filename or ''}: {exc.strerror or exc}".replace(": : ", ": "))
        sys.exit(EXIT_LOAD)
    except Exception as exc:  # noqa: BLE001 - last line of defence: a clear message, not a traceback
        if os.environ.get("BTRUN_DEBUG"):
            raise
        _echo_err(f"internal error: {type(exc).__name__}: {exc}\n"
                  f"  hint: this is a bug in bt_interp; rerun with BTRUN_DEBUG=1 for the traceback")
        sys.exit(EXIT_INTERNAL)


@click.group(cls=DefaultGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(version=__version__, prog_name="btrun")
def main() -> None:
    """btrun: run, validate and convert BehaviorTree.CPP v4 trees (XML or YAML).

    \b
    Examples:
      btrun trees/auv_mission.xml --sim            fly the AUV mission in the simulator
      btrun trees/auv_mission.xml --sim --scenario leak --plot run.png
      btrun validate trees/                        check every tree file (CI)
      btrun nodes --groot -o palette.xml           a node palette for Groot2
    """


# ---------------------------------------------------------------------------------------------
@main.command("run")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--sim", is_flag=True, help="Fly against the built-in AUV simulator (simulated time).")
@click.option("--scenario", metavar="NAME_OR_PATH", help="Simulator scenario (default: nominal).")
@click.option("--seed", type=int, default=None, help="Random seed of the simulator (default: the scenario's).")
@click.option("--backend", type=BackendName(), help="Another vehicle backend: a registered name (entry points "
              "bt_interp.backends; 'mavlink' flies a MAVLink vehicle, ArduSub) or MODULE:FACTORY, FACTORY(scenario, seed).")
@click.option("--connect", metavar="CONNECTION", help="--backend mavlink: tcp:HOST:PORT, udpin:HOST:PORT, "
              "udpout:HOST:PORT or a serial device (default tcp:127.0.0.1:5760).")
@click.option("--vehicle-config", metavar="NAME_OR_PATH",
              help="--backend mavlink: the vehicle mapping: ardusub-sitl, bluerov2-blueos or a YAML file "
                   "(see docs/mavlink.md).")
@click.option("--mission", "mission", type=click.Path(dir_okay=False), metavar="FILE",
              help="Mission parameters (YAML, schemas/mission.schema.json): over the scenario's with --sim, "
                   "the only source with a vehicle.")
@click.option("--tree", "tree_id", metavar="ID", help="The tree to run (default: main_tree_to_execute).")
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE_OR_PATH", help="Load a plugin (repeatable).")
@click.option("--no-default-plugins", is_flag=True, help="Do not load installed plugins (entry points).")
@click.option("--ticks", type=click.IntRange(min=1), help="Stop after N ticks.")
@click.option("--rate", type=FiniteFloat(min=0.001), default=10.0, show_default=True,
              help="Tick rate in Hz (of simulated time under --sim).")
@click.option("--trace", type=click.Path(dir_okay=False), help="Write every status change as JSON Lines.")
@click.option("--strict", is_flag=True, help="A plugin exception stops the run (exit code 3).")
@click.option("--quiet", "-q", is_flag=True, help="Say less: no narrative, only the summary.")
@click.option("--verbose", "-v", is_flag=True, help="Say more: narrate halts of running actions too.")
@click.option("--live", is_flag=True, help="Show the tree with live statuses in the terminal.")
@click.option("--plot", type=click.Path(dir_okay=False), help="Save a picture of the run (.png or .svg).")
@click.option("--realtime", type=FiniteFloat(min=0.01), metavar="FACTOR",
              help="Slow a simulation to FACTOR x real time (for demos).")
@click.option("--time-limit", type=FiniteFloat(min=0), metavar="SECONDS", help="Simulated time limit.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("--groot", "groot_port", type=click.IntRange(1, 65534), is_flag=False, flag_value=1667, default=None,
              metavar="[PORT]", help="Serve the running tree to Groot2 on PORT and PORT+1 (default 1667); "
                                     "a simulation then runs at real time unless --realtime is given.")
@click.option("--groot-address", default="127.0.0.1", show_default=True, metavar="ADDRESS",
              help="Interface the Groot2 server binds (0.0.0.0: every interface).")
@click.option("--groot-control", is_flag=True,
              help="Let Groot2 clients insert hooks and breakpoints (they decide results: marked in the trace, "
                   "narrative and summary); without it --groot is watch-only.")
@click.option("--log", "log_file", type=click.Path(dir_okay=False), metavar="FILE",
              help="Log every status change in BT.CPP's format: FILE.btlog (Groot2 replays it) or FILE.db3.")
@click.option("--no-config", is_flag=True, help="Ignore btrun.toml / [tool.btrun] (plugins, scenarios folders).")
@_debug_option
@_include_root_option
def run_cmd(file: str, sim: bool, scenario: str | None, seed: int | None, backend: str | None, connect: str | None,
            vehicle_config: str | None, mission: str | None, tree_id: str | None, plugins: tuple[str, ...], no_default_plugins: bool,
            ticks: int | None, rate: float, trace: str | None, strict: bool, quiet: bool, verbose: bool, live: bool,
            plot: str | None, realtime: float | None, time_limit: float | None, as_json: bool, groot_port: int | None,
            groot_address: str, log_file: str | None, include_roots: tuple[str, ...] = (),
            no_config: bool = False, debug: bool = False, groot_control: bool = False) -> None:
    """Load, build and tick a tree file.

    \b
    Examples:
      btrun trees/auv_mission.xml --sim
      btrun trees/auv_mission.xml --sim --scenario leak --trace leak.jsonl
      btrun my_tree.xml --plugin my_nodes.py --ticks 100

    \b
    Exit codes:
      0  the mission finalised (a tree without the mission's phases: returned SUCCESS)
      1  the tree returned FAILURE, timed out, hit --ticks, aborted below the surface
      4  a safe abort: aborted and surfaced
      5  finalised, but measured otherwise: harm, or waypoints missed at the true position
      6  it would exit 0, but a --trace or --log file could not be written (disk full)
      2  load or usage error; 3 plugin error with --strict; 128+N signal N
    """
    from .run.runner import RunOptions

    if not Path(file).exists():
        raise click.BadParameter(f"'{file}' does not exist", param_hint="FILE")
    from .run.project import project_options
    plugins, no_default_plugins, scenario = project_options(file, plugins, no_default_plugins, scenario,
                                                            use_config=not no_config)
    # every option is checked before anything flies
    if plot and Path(plot).suffix.lower() not in _plot_formats():
        raise click.BadParameter(f"cannot write a plot to '{plot}': use .png or .svg", param_hint="--plot")
    if scenario and not sim and not backend:
        sim = True
    from .backends import check_backend_options   # an option only some backend reads goes with that one
    check_backend_options("sim" if sim else backend, {f: flag for f, flag, v in (
        ("connect", "--connect", connect), ("vehicle_config", "--vehicle-config", vehicle_config)) if v is not None})
    if mission and not (sim or backend):
        raise click.UsageError("--mission goes with --sim or --backend (without a vehicle nothing reads it)")
    if groot_control and groot_port is None:
        raise click.UsageError("--groot-control goes with --groot [PORT]")
    attach = None
    if groot_port is not None or log_file:
        from .groot.cli import Attachments
        attach = Attachments(groot=groot_port, address=groot_address, log=log_file, registry=None,
                             echo=lambda text: click.echo(text, err=True), control=groot_control)
        if groot_port is not None and sim and realtime is None:
            realtime = 1.0  # a simulation Groot2 can follow
    tmp_trace = None
    if plot and not trace:
        import tempfile
        fd, tmp_trace = tempfile.mkstemp(prefix="btrun-", suffix=".jsonl")
        os.close(fd)
        trace = tmp_trace
    opts = RunOptions(file=file, tree_id=tree_id, plugins=tuple(plugins), default_plugins=not no_default_plugins,
                      sim=sim, scenario=scenario, seed=seed, backend=backend, ticks=ticks, rate=rate, trace=trace,
                      strict=strict, realtime=realtime, time_limit=time_limit, need_backend=not (sim or backend),
                      connect=connect, vehicle_config=vehicle_config, include_roots=tuple(include_roots),
                      mission=mission, groot_control=groot_control)
    if groot_port is not None and hasattr(opts, "overrun_factor"):
        opts.overrun_factor = 0.0  # a tick held at a breakpoint is no overrun
    from .run.stdio import release, streams
    from .engine.trace import on_write_error
    streams()                               # btrun's output out of the plugins' reach (bt_interp.run.stdio)
    on_write_error(lambda msg: _echo_err(f"error: {msg}"))  # a log the disk cannot take: said at once
    try:
        _fly(opts, quiet=quiet, verbose=verbose, live=live, plot=plot, as_json=as_json, show_trace=not tmp_trace,
             attach=attach)
    finally:
        for what in release():
            _echo_err(f"warning: a plugin closed {what} during the run out of btrun's sight (not through "
                      "os.close: C code); btrun's narrative and summary went to a copy of it, and it is open again")
        if tmp_trace:                       # whatever the ending (exit 2, 3, a signal): no temporary left
            Path(tmp_trace).unlink(missing_ok=True)


class _Stdout:
    """stdout that a closed pipe (`btrun ... | head -1`) does not break: once the reader is gone,
    output stops and the run goes on to its end and its own exit code (the trace is complete)."""

    closed = False

    @classmethod
    def echo(cls, text: str = "", **kw: Any) -> None:
        if cls.closed:
            return
        from .run.stdio import current
        own = current()                     # while a tree flies: btrun's own stdout (bt_interp.run.stdio)
        if own is not None:
            kw.setdefault("file", own[1] if kw.pop("err", False) else own[0])
        try:
            click.echo(text, **kw)          # click flushes every line: a closed reader shows at once
        except BrokenPipeError:
            cls.closed = True
            # Python's final flush of stdout would fail again: point it at /dev/null
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                for fd in {sys.stdout.fileno(), *((own[0].fileno(),) if own is not None else ())}:
                    os.dup2(devnull, fd)
                os.close(devnull)
            except (OSError, ValueError):
                pass


def _say(text: str = "", **kw: Any) -> None:
    _Stdout.echo(text, **kw)


def _fly(opts: RunOptions, *, quiet: bool, verbose: bool, live: bool, plot: str | None, as_json: bool,
         show_trace: bool, attach: Any = None) -> None:
    """`btrun run` once every option is checked: fly, print, exit with the run's code."""
    from .render.narrative import Narrative
    from .run.runner import make_registry, run_file
    from .engine.trace import EXIT_WRITE_FAILED, write_errors

    view = None
    if live and not as_json:
        from .render.live import LiveView, live_unsupported
        why = live_unsupported()
        if why is None:
            view = LiveView(title=Path(opts.file).name, realtime=opts.realtime, verbose=verbose)
            opts.pacer = view.pacer
        else:
            _echo_err(f"note: {why}; narrating instead")
            live = False
    narrative = Narrative(_say, quiet=quiet or as_json, live=live, verbose=verbose)
    if attach is not None:
        attach.on_decision = narrative.on_hook  # a result a Groot2 hook decided is always said
    report = None
    show_progress = quiet and not as_json and view is None
    if show_progress:  # a bar on a terminal, a line every 10 s in a log
        from .render.progress import ProgressReport
        report = ProgressReport("run", sys.stderr)
        narrative.progress = report.update
        narrative.progress_total = opts.time_limit

    def plugin_error(err: BTError) -> None:
        _echo_traceback(err)
        text = err.format() if hasattr(err, "format") else str(err)
        if view is not None:  # on the screen, not under it; the summary repeats it
            view.events.append(text.splitlines()[0])
        else:
            _echo_err(text)

    def overrun(rec: dict[str, Any]) -> None:
        from .run.overrun import describe
        _echo_err(describe(rec))

    registry = make_registry(opts.plugins, opts.default_plugins)
    _warn_entry_points(registry)
    if attach is not None:
        attach.registry = registry
    if opts.backend:
        _echo_err(f"backend: {opts.backend}")
    elif not opts.sim:
        _echo_err("backend: none: a vehicle that does nothing, in wall-clock time (--sim flies the simulator, "
                  "--backend MODULE:FACTORY your own)")
    # this process runs one tree and exits: what is alive now (imports, plugins) lives to the
    # end, so keep the cyclic GC from rescanning it during the run (no collect first: start-up
    # leaves little garbage, and a full collection costs more than it frees)
    from .core._startup import resume_gc
    resume_gc(freeze=True)                # (the GC was paused while btrun started: bt_interp.core._startup)
    try:
        shown: Any = view if view is not None else narrative
        fly = _TickingFlyObserver if view is not None or show_progress else _FlyObserver
        result = run_file(opts, registry=registry, observer=fly(shown, plugin_error, overrun, _load_warnings_then(attach)))
    finally:                              # (a strict-mode error goes on to _handled: exit 3)
        if view is not None:
            view.close()
        if report is not None:
            report.close()
        if attach is not None:
            attach.close()
    if as_json:
        data: dict[str, Any] = {
            "status": result.status.value, "outcome": result.outcome, "ticks": result.ticks,
            "sim_time": result.sim_time, "wall_time": round(result.wall_time, 3),
            "summary": result.summary, "plugin_errors": result.plugin_errors}
        if result.signal:
            data["signal"] = result.signal
        if result.overruns:
            data["overruns"] = result.overruns
        if result.hook_decision_count:
            data["hook_decisions"] = {"count": result.hook_decision_count, "first": result.hook_decisions[:10],
                                      "groot_control": result.groot_control}
        if write_errors():
            data["write_errors"] = write_errors()
        _say(json.dumps(data, indent=2))
    else:
        narrative.summary(result)
    if result.signal:
        _echo_err(f"interrupted by {result.signal}: the tree was halted"
                  + (f"; the trace {opts.trace} is complete" if opts.trace and show_trace else ""))
    elif plot and opts.trace is not None:  # --plot always records a trace (a temporary one at least)
        from .render.plot import plot_trace_file
        plot_trace_file(opts.trace, plot)
        _say(f"plot written to {plot}")
    code = result.exit_code
    for msg in write_errors():              # the record is incomplete: said again under the summary
        _echo_err(f"error: {msg.split(': could not write', 1)[0]} is incomplete (could not write it, above)")
        code = EXIT_WRITE_FAILED if code == 0 else code
    sys.exit(code)


# ---------------------------------------------------------------------------------------------
def validate_file(path: str, registry: Registry, *, resolve_includes: bool = True,
                  models: Mapping[str, NodeModel] | None = None,
                  include_roots: Sequence[str | os.PathLike[str]] = (), runnable: bool = False) -> list[Diagnostic]:
    """Every problem in one file (`bt_interp.validate`: parse, includes, schema, rules, v3 constructs).

    `models`: extra node declarations (NodeModel by ID, e.g. from a Groot palette file).
    `include_roots`: folders besides the file's own whose files it may include.
    `runnable`: judge as `btrun run` does (every node implemented, a main tree chosen)."""
    from .loading.validation import validate

    return validate(Path(path), registry=registry, models=models, include_roots=include_roots,
                    resolve_includes=resolve_includes, runnable=runnable)


@main.command("validate")
@click.argument("paths", nargs=-1, type=click.Path(exists=True))
@click.option("--format", "fmt", type=click.Choice(["text", "json", "github", "sarif"]), default="text",
              show_default=True, help="Output format; github prints workflow annotations, sarif a SARIF 2.1.0 log.")
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE_OR_PATH", help="Load a plugin (repeatable).")
@click.option("--no-default-plugins", is_flag=True, default=None, help="Do not load installed plugins (entry points).")
@click.option("--models", "model_files", multiple=True, type=click.Path(exists=True, dir_okay=False),
              metavar="PALETTE", help="A file whose <TreeNodesModel> declares more nodes (repeatable).")
@click.option("--warnings-as-errors/--no-warnings-as-errors", "-W", default=None, help="Exit 1 on warnings too.")
@click.option("--exclude", "excludes", multiple=True, metavar="GLOB", help="Skip paths matching GLOB (repeatable).")
@click.option("--verbose", "-v", is_flag=True, help="Say more: list the files skipped as not trees (and why), "
              "and each clean tree's size with its SubTrees expanded.")
@click.option("--skip-non-trees", is_flag=True, help="Skip the named files that are not trees (by content, as in "
              "folders) instead of reporting them as errors (the pre-commit hook passes it).")
@click.option("--allow-empty", is_flag=True, help="Exit 0 when no tree file was checked (default: exit 2).")
@click.option("--config", "config_file", type=click.Path(exists=True, dir_okay=False), metavar="FILE",
              help="Settings file (btrun.toml or pyproject.toml); default: the nearest one.")
@click.option("--no-config", is_flag=True, help="Ignore btrun.toml / [tool.btrun].")
@click.option("--show-config", is_flag=True, help="Print the resolved settings and where each came from; exit.")
@click.option("--safety", is_flag=True, help="Also run the safety lints (docs/safety-lints.md).")
@click.option("--lint-disable", "lint_disable", multiple=True, metavar="CODE",
              help="A safety-lint rule not to report, e.g. S105 (repeatable).")
@click.option("--backend", "lint_backend", type=BackendName(factories=False), default=None,
              help="With --safety: warn about safety checks this backend has no reading for (S110).")
@click.option("--runnable", is_flag=True, help="Judge as `btrun run` loads: every node implemented by the "
              "registry or a plugin (a TreeNodesModel declaration is not enough), a main tree chosen.")
@_include_root_option
def validate_cmd(paths: tuple[str, ...], fmt: str, plugins: tuple[str, ...], no_default_plugins: bool | None,
                 model_files: tuple[str, ...], warnings_as_errors: bool | None, excludes: tuple[str, ...],
                 verbose: bool, config_file: str | None, no_config: bool, show_config: bool, safety: bool = False,
                 lint_disable: tuple[str, ...] = (), include_roots: tuple[str, ...] = (),
                 runnable: bool = False, skip_non_trees: bool = False, allow_empty: bool = False,
                 lint_backend: str | None = None) -> None:
    """Check tree files (or directories of them) without running them.

    Checks well-formedness, the JSON Schema, unknown node IDs (registry, plugins and each
    file's TreeNodesModel), child counts, ports and their value types, SubTree references,
    include and recursion cycles and BT.CPP v3 constructs. --safety adds the safety lints
    (S101-S110, docs/safety-lints.md). Exit 0 clean, 1 problems, 2 usage.

    A file named here is always checked as a tree (not a tree: an error). In folders, files
    are recognised by content: XML whose root is <root>, YAML with the tree keys (btcpp_format,
    main_tree, trees); others are skipped, and so are hidden folders and virtual environments
    (each named in the summary). --skip-non-trees treats named files so too. A run that checked
    no file exits 2 unless --allow-empty. Settings come from btrun.toml or [tool.btrun] in
    pyproject.toml (plugins, models, include_roots, exclude, warnings_as_errors, safety,
    lint_disable, default_plugins); flags override. `btrun run` and
    `campaign` read plugins and default_plugins too, and the scenarios and campaigns folders.

    \b
    Examples:
      btrun validate trees/
      btrun validate --format github trees/*.xml
      btrun validate --format sarif . > btrun.sarif
      btrun validate --models nav2_tree_nodes.xml behavior_trees/
      btrun validate --show-config
      btrun validate --safety trees/auv_mission.xml
      btrun validate --safety --backend mavlink trees/auv_mission.xml
    """
    from . import formats
    from .run.config import load_settings
    from .loading import validate_report as vr
    from .formats.discover import discover
    from .run.runner import make_registry

    settings = load_settings(config_file, use_config=not no_config)
    settings.override("plugins", plugins)
    settings.override("models", model_files)
    settings.override("exclude", excludes)
    settings.override("warnings_as_errors", warnings_as_errors)
    settings.override("default_plugins", False if no_default_plugins else None)
    settings.override("safety", True if safety else None)
    settings.override("lint_disable", lint_disable)
    if show_config:
        click.echo(json.dumps(settings.as_dict(), indent=2) if fmt == "json" else settings.format(), nl=False)
        sys.exit(0)
    if not paths:
        raise click.UsageError("give the tree files or folders to check (or --show-config)")
    # a folder named on the command line is an include root of every file found in it, and so is
    # each --include-root / include_roots setting (see bt_interp.core.confine)
    roots = tuple(p for p in paths if os.path.isdir(p)) + tuple(include_roots) + tuple(settings.include_roots or ())
    registry = make_registry(tuple(settings.plugins), settings.default_plugins)
    _warn_entry_points(registry)
    found = discover(paths, settings.exclude, skip_non_trees=skip_non_trees)
    files = found.trees
    if verbose:
        for f, why in found.skipped:
            _echo_err(f"skipped {f}: {why}")
    models = {}
    for mf in settings.models:
        models.update(formats.load_file(mf, resolve_includes=False, include_roots=roots).models)
    results = {f: validate_file(f, registry, models=models, include_roots=roots, runnable=runnable)
               if vr.is_tree_suffix(f) else [vr.not_a_tree_file(f)] for f in files}
    notes: list[str] = []
    if settings.safety:
        from .loading.lint_context import MissionLinter   # a file others include is linted in their missions
        caps = None
        if lint_backend is not None:
            from .loading.lint import backend_capabilities
            caps = backend_capabilities(lint_backend)
        linter = MissionLinter(registry, models=models, disabled=tuple(settings.lint_disable), include_roots=roots,
                               named_dirs=[p for p in paths if os.path.isdir(p)], checked=files,
                               capabilities=caps, backend=lint_backend or "")
        for f, ds in results.items():
            if vr.is_tree_suffix(f) and not any(d.severity == "error" for d in ds):
                ds.extend(linter.for_file(f))
        notes = linter.notes
    clean = sum(1 for ds in results.values() if not ds)
    problems = vr.dedupe(results)   # one problem once, at its place, with the files that reach it
    shown = {f: [p.shown() for p in ps] for f, ps in problems.items()}
    n_err = sum(1 for ds in shown.values() for d in ds if d.severity == "error")
    n_warn = sum(1 for ds in shown.values() for d in ds if d.severity != "error")
    summary = vr.summary_line(len(files), clean, n_err, n_warn, found.skipped, verbose)
    if fmt == "json":
        click.echo(json.dumps({"files": {f: [p.as_dict() for p in ps] for f, ps in problems.items()},
                               "errors": n_err, "warnings": n_warn, "checked": len(files),
                               "skipped": {f: why for f, why in found.skipped},
                               "skipped_folders": {f: why for f, why in vr.skipped_folders(found.skipped)},
                               "summary": summary}, indent=2))
    elif fmt == "sarif":
        from .loading.sarif import to_sarif
        click.echo(json.dumps(to_sarif(shown, __version__, skipped=found.skipped, summary=summary),
                              indent=2))
    elif fmt == "github":
        for f, ds in shown.items():
            for d in ds:
                level = "error" if d.severity == "error" else "warning"
                loc = d.loc
                file = _gh_property(printable(loc.file or f if loc else f))
                where = f"file={file},line={loc.line or 1},col={loc.col or 1}" if loc else f"file={file}"
                msg = printable(d.message + (f" (hint: {d.hint})" if d.hint else ""))
                click.echo(f"::{level} {where}::{_gh_escape(msg)}")
        click.echo(f"::notice title=btrun validate::{_gh_escape(summary)}")
    else:
        for f, ds in shown.items():
            for d in ds:
                click.echo(d.format())
        click.echo(summary)
        if verbose:
            _echo_expanded_sizes(files, results, roots)
    for note in notes:
        _echo_err(note)
    if not files and not allow_empty:
        _echo_err(vr.nothing_checked(found.skipped))
        sys.exit(EXIT_LOAD)
    bad = n_err > 0 or (settings.warnings_as_errors and n_warn > 0)
    sys.exit(1 if bad else 0)


def _echo_expanded_sizes(files: list[str], results: Mapping[str, list[Diagnostic]],
                         roots: Sequence[str]) -> None:
    """`validate -v`: each clean file's main tree as it will run, SubTrees expanded (the
    bound that `bt_interp.formats.expansion` enforces; a file past it already has its error)."""
    from . import formats
    from .core.errors import LoadError
    from .formats.expansion import MAX_EXPANDED_NODES, expand_sizes
    from .formats.limits import MAX_DEPTH

    for f in files:
        if any(d.severity == "error" for d in results.get(f, ())):
            continue
        try:
            doc = formats.load_file(f, include_roots=roots)
        except LoadError:
            continue
        tid = doc.main_tree_id()
        e = expand_sizes(doc).get(tid) if tid else None
        if e is not None:
            _echo_err(printable(f"{f}: tree '{tid}': {e.nodes:,} nodes, {e.depth} levels with its SubTrees "
                                f"expanded (limits {MAX_EXPANDED_NODES:,} and {MAX_DEPTH})"))


def _plot_formats() -> Any:
    from .render.plot import FORMATS  # imported only for --plot: the plot module is not start-up's cost
    return FORMATS


class _FlyObserver(RunObserver):
    """`btrun run`'s observer: the narrative (or the --live screen, `shown`) tells the status
    changes and the backend's events (`_TickingFlyObserver`: each tick too, for the progress and the
    screen); plugin errors and overruns go to stderr; `on_tree` attaches --groot / --log before the
    first tick."""

    def __init__(self, shown: Any, plugin_error: Callable[[BTError], None],
                 overrun: Callable[[dict[str, Any]], None], on_tree: Callable[[Any], None]) -> None:
        self.shown, self.plugin_error, self.overrun, self.tree_ready = shown, plugin_error, overrun, on_tree
        if getattr(shown, "tells_status", True) is False:
            # nothing is told of a status change (--quiet): the run does not listen for them, and
            # the tree runs the code that reports none (bt_interp.engine.fastpath, "unobserved")
            self.on_status = None  # type: ignore[assignment,method-assign]

    def on_tree(self, tree: Any) -> None:
        self.tree_ready(tree)

    def on_status(self, change: Any) -> None:
        self.shown.on_status(change)

    def on_sim_event(self, event: dict[str, Any]) -> None:
        self.shown.on_sim_event(event)

    def on_mission(self, state: Any) -> None:
        self.shown.on_mission(state)

    def on_plugin_error(self, error: BTError) -> None:
        self.plugin_error(error)

    def on_overrun(self, record: dict[str, Any]) -> None:
        self.overrun(record)


class _TickingFlyObserver(_FlyObserver):
    """`_FlyObserver` that shows each tick too (a method left out is not called: no cost a tick)."""

    def on_tick(self, tree: Any, status: Any) -> None:
        self.shown.on_tick(tree, status)


def _load_warnings_then(attach: Any) -> Callable[[Any], None]:
    """The run's on_tree: print what loading warned about (`validate`'s v3 warnings: no BTCPP_format),
    then attach Groot2 / the log (`attach`, or None)."""
    def on_tree(tree: Any) -> None:
        for d in getattr(tree, "load_warnings", ()):
            _echo_err(d.format())
        if attach is not None:
            attach(tree)
    return on_tree


def _warn_entry_points(registry: Registry) -> None:
    for name, msg in registry.entry_point_errors:
        _echo_err(f"warning: installed plugin '{name}' could not be loaded: {msg}")
    for name, module, spec in registry.replaced_defaults:
        _echo_err(f"note: plugin {_shown(spec)} replaces the installed plugin '{name}' ({module})")


def _shown(spec: str) -> str:
    from .core.errors import shown_path
    return shown_path(spec) if spec.endswith(".py") else spec


def _gh_escape(s: str) -> str:
    """A workflow command's message, escaped as GitHub's toolkit does (`escapeData`)."""
    return s.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def _gh_property(s: str) -> str:
    """A workflow command's property value (file=...), escaped as GitHub's toolkit does
    (`escapeProperty`: also ':' and ',', which would end the value)."""
    return _gh_escape(s).replace(":", "%3A").replace(",", "%2C")


# ---------------------------------------------------------------------------------------------
@main.command("nodes")
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE_OR_PATH", help="Load a plugin (repeatable).")
@click.option("--no-default-plugins", is_flag=True, help="Do not load installed plugins (entry points).")
@click.option("--groot", is_flag=True, help="Write a <TreeNodesModel> that Groot2 imports as a palette.")
@click.option("--builtins/--no-builtins", default=True, show_default=True,
              help="Include BT.CPP built-in nodes. --no-builtins with --plugin: only the given plugins' nodes.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write to a file instead of stdout.")
def nodes_cmd(plugins: tuple[str, ...], no_default_plugins: bool, groot: bool, builtins: bool,
              output: str | None) -> None:
    """List the node IDs the registry knows, with their ports.

    \b
    Examples:
      btrun nodes
      btrun nodes --plugin my_nodes.py --groot -o my_palette.xml
    """
    from .render.palette import groot_palette, node_table
    from .run.runner import make_registry

    # --no-builtins --plugin my.py: the palette of my.py alone, not of every installed plugin too
    only_given = plugins and not builtins
    registry = make_registry(plugins, not no_default_plugins and not only_given)
    _warn_entry_points(registry)
    types = [nt for nt in registry if builtins or not nt.builtin]
    text = groot_palette(types) if groot else node_table(types)
    if output:
        from .core.safewrite import write_text
        write_text(output, text)
        click.echo(f"wrote {len(types)} node(s) to {output}")
    else:
        click.echo(text, nl=False)


@main.command("show")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("--tree", "tree_id", metavar="ID", help="The tree to show (default: main tree).")
@click.option("--expand", is_flag=True, help="Show SubTrees expanded in place.")
@click.option("--compiled", is_flag=True, help="Build the tree and print the Python code generated to tick it "
              "(as tracebacks name it).")
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE_OR_PATH",
              help="--compiled: load a plugin (repeatable).")
@click.option("--no-default-plugins", is_flag=True, help="Do not load installed plugins (entry points).")
@_include_root_option
def show_cmd(file: str, tree_id: str | None, expand: bool, compiled: bool = False, plugins: tuple[str, ...] = (),
             no_default_plugins: bool = False, include_roots: tuple[str, ...] = ()) -> None:
    """Print a tree as a unicode outline (node IDs, names, ports), or the code that ticks it.

    \b
    Examples:
      btrun show trees/auv_mission.xml --expand
      btrun show trees/auv_mission.xml --compiled
    """
    from . import formats
    from .core.errors import did_you_mean
    from .render.outline import outline

    doc = formats.load_file(file, include_roots=include_roots)
    if tree_id and tree_id not in doc.trees:
        hint = did_you_mean(tree_id, doc.trees)
        raise click.BadParameter(f"no tree '{tree_id}'" + (f"; {hint}" if hint else ""), param_hint="--tree")
    if compiled:  # built as `btrun run` builds it (no vehicle, nothing ticked), then specialised
        from .api import load
        from .engine.fastpath import compiled_listing
        from .run.runner import make_registry
        tree = load(file, make_registry(plugins, not no_default_plugins), tree_id=tree_id, include_roots=include_roots)
        tree.specialise()
        click.echo(safe_lines(compiled_listing(tree.nodes)), nl=False)
        return
    if expand:
        from .formats.expansion import check_expansion
        check_expansion(doc, tree_id or doc.main_tree_id())
    click.echo(safe_lines(outline(doc, tree_id, expand_subtrees=expand)), nl=False)


@main.command("convert")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Output file (format from its extension).")
@click.option("--to", "to_fmt", type=click.Choice(["xml", "yaml"]), help="Output format (default: the other one).")
@click.option("--from-v3", is_flag=True, help="Rewrite a BT.CPP v3 XML file as v4.")
@click.option("--with-includes", is_flag=True, help="Copy the included files beside the output (default: rebase "
              "the include paths, when the output can still read them from where it is written).")
@_include_root_option
def convert_cmd(file: str, output: str | None, to_fmt: str | None, from_v3: bool,
                include_roots: tuple[str, ...] = (), with_includes: bool = False) -> None:
    """Convert XML <-> YAML, or a BT.CPP v3 file to v4.

    \b
    Examples:
      btrun convert trees/auv_mission.xml -o auv_mission.yaml
      btrun convert old_v3_tree.xml --from-v3 -o new_tree.xml
    """
    from . import formats

    copies: list[tuple[str, str]] = []
    note = ""
    if from_v3:
        from .core import confine
        from .formats import limits, v3
        confine.resolve(file, confine.roots_for(file, include_roots), None, "tree file")
        text = limits.decode_source(formats.read_file(file), file)  # a regular file, size-checked
        out, diags = v3.convert(text, path=file)
        for d in diags:
            _echo_err(d.format())
        if to_fmt == "yaml" or (output and output.endswith((".yaml", ".yml"))):
            out = formats.dumps(formats.parse(out, path=file, format="xml"), "yaml")
    else:
        doc = formats.load_file(file, resolve_includes=False, include_roots=include_roots)
        if output:
            from .formats.rebase import plan_includes
            # includes stay relative to the file that has them, and must load from where it is written
            doc, copies, note = plan_includes(doc, file, output, with_includes=with_includes,
                                              include_roots=include_roots)
        if to_fmt is None:
            if output:
                to_fmt = "yaml" if output.endswith((".yaml", ".yml")) else "xml"
            else:
                to_fmt = "xml" if doc.source_format == "yaml" else "yaml"
        out = formats.dumps(doc, to_fmt)
    _loads_back(out, to_fmt or ("yaml" if output and output.endswith((".yaml", ".yml")) else "xml"), file)
    if output:
        from .core.safewrite import make_dir, write_bytes, write_text
        for src, dst in copies if not from_v3 else ():
            if Path(dst).exists() and Path(dst).read_bytes() != Path(src).read_bytes():
                raise click.UsageError(f"--with-includes: {dst} already exists (and differs from {src}); "
                                       "nothing was written")
        for src, dst in copies if not from_v3 else ():
            make_dir(Path(dst).parent)
            write_bytes(dst, Path(src).read_bytes())     # never through a link already there
        write_text(output, out)
        click.echo(f"wrote {output}" + (f" {note}" if not from_v3 and note.startswith("with") else ""))
        if not from_v3 and note and not note.startswith("with"):
            click.echo(note)
    else:
        click.echo(out, nl=False)


def _loads_back(out: str, fmt: str, file: str) -> None:
    """Whatever `convert` writes must load: refuse (exit 2) rather than write a file `btrun` would
    then reject (a limit of the output format that the input format does not have)."""
    from . import formats
    from .core.errors import LoadError
    from .core.model import SourceLoc
    try:
        formats.parse(out, format=fmt)
    except LoadError as exc:
        first = exc.diagnostics[0]
        raise LoadError([Diagnostic(f"the {fmt.upper()} this file converts to would not load back "
                                    f"({first.message})", SourceLoc(file),
                                    hint="nothing was written; split the tree into SubTrees or files",
                                    code="convert")]) from None


@main.command("replay")
@click.argument("trace", type=click.Path(exists=True, dir_okay=False))
@click.option("--plot", type=click.Path(dir_okay=False), help="Save a picture of the run (.png or .svg).")
@click.option("--quiet", "-q", is_flag=True, help="Say less: no narrative, only the summary.")
@click.option("--verbose", "-v", is_flag=True, help="Say more: narrate halts of running actions too.")
def replay_cmd(trace: str, plot: str | None, quiet: bool, verbose: bool = False) -> None:
    """Re-read a trace written with --trace: narrative, summary, plot.

    \b
    Example:
      btrun replay leak.jsonl --plot leak.png
    """
    from .render.narrative import replay
    from .engine.trace import read_jsonl

    if Path(trace).suffix.lower() in TREE_SUFFIXES:
        raise click.BadParameter(f"'{trace}' is a tree file, not a trace; `btrun {trace} --sim --trace run.jsonl` "
                                 "writes one to replay", param_hint="TRACE")
    from .groot.cli import is_btlog
    if is_btlog(trace):  # a .btlog (ours or BT.CPP's FileLogger2)
        from .groot.btlog import btlog_records, read_btlog
        try:
            records = btlog_records(read_btlog(trace), file=trace)
        except ValueError as exc:  # the message names the file and what is wrong
            raise click.BadParameter(str(exc), param_hint="TRACE")
    else:
        records = read_jsonl(trace)  # a TraceError (exit 2) located at the bad line
    if records and records[0].get("type") != "run":
        raise click.BadParameter(f"'{trace}' is not a trace written by --trace (it does not start with a run "
                                 "record)", param_hint="TRACE")
    replay(records, click.echo, quiet=quiet, verbose=verbose)
    if plot:
        from .render.plot import plot_records
        plot_records(records, plot)
        click.echo(f"plot written to {plot}")


@main.command("export")
@click.argument("trace", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="run.btlog (BT.CPP FileLogger2, Groot2 replays it) or run.db3 (BT.CPP's SQLite logger).")
@click.option("--tree-file", type=click.Path(exists=True, dir_okay=False),
              help="The tree file the trace was recorded from (default: the one the trace names).")
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE_OR_PATH", help="Load a plugin (repeatable).")
@click.option("--no-default-plugins", is_flag=True, help="Do not load installed plugins (entry points).")
def export_cmd(trace: str, output: str, tree_file: str | None, plugins: tuple[str, ...],
               no_default_plugins: bool = False) -> None:
    """Write a --trace JSONL file in BT.CPP's log formats (.btlog or .db3).

    \b
    Example:
      btrun export leak.jsonl -o leak.btlog
    """
    from .groot.cli import export_trace
    from .run.runner import make_registry

    registry = make_registry(plugins, not no_default_plugins)
    _warn_entry_points(registry)
    n, src = export_trace(trace, output, registry, tree_file=tree_file)
    click.echo(f"wrote {output}: {n} transitions of {src}")


@main.command("verify")
@click.argument("trees", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False))
@click.option("--property", "properties", multiple=True, metavar="NAME",
              help="Check only this property (repeatable): a default one or one of the spec's.")
@click.option("--spec", type=click.Path(exists=True, dir_okay=False), metavar="FILE",
              help="A YAML file of user properties and assumptions (docs/verify.md).")
@click.option("--trace", type=click.Path(dir_okay=False), metavar="CEX.jsonl",
              help="Write the first counterexample as a trace (btrun replay / draw --trace read it).")
@click.option("--format", "fmt", type=click.Choice(["text", "json", "github", "sarif"]), default="text",
              show_default=True, help="Output format (as btrun validate).")
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE_OR_PATH", help="Load a plugin (repeatable).")
@click.option("--no-default-plugins", is_flag=True, help="Do not load installed plugins (entry points).")
@click.option("--max-states", type=click.IntRange(1, 10_000_000), default=200_000, show_default=True,
              help="Stop exploring after this many states (the verdict is then incomplete, exit 6).")
@_include_root_option
def verify_cmd(trees: tuple[str, ...], properties: tuple[str, ...], spec: str | None, trace: str | None, fmt: str,
               plugins: tuple[str, ...], no_default_plugins: bool, max_states: int,
               include_roots: tuple[str, ...] = ()) -> None:
    """Prove a tree's safety properties over every possible run (docs/verify.md).

    The interpreter is the model: every plugin condition is a free boolean each tick, every
    plugin action returns any status it can; controls, decorators, scripts and halts run as they
    do in flight. Default properties: reactive-safety, abort-latched, no-mission-after-abort,
    abort-completes, checks-every-tick, reachable. Exit 0 every property holds, 1 a
    counterexample (the shortest run is printed), 2 usage or load error, 6 incomplete (--max-states reached).

    \b
    Examples:
      btrun verify trees/auv_mission.xml
      btrun verify trees/fragile_mission.xml --trace cex.jsonl; btrun replay cex.jsonl
      btrun verify trees/auv_mission.xml --spec docs/auv_mission.verify.yaml --property leak-aborts
    """
    from .verify.report import run as verify_run

    sys.exit(verify_run(trees, properties=properties, spec=spec, trace=trace, fmt=fmt, plugins=plugins,
                        default_plugins=not no_default_plugins, include_roots=include_roots,
                        max_states=max_states, echo=click.echo))


@main.command("draw")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Output file: .svg, .dot, .md (Mermaid in Markdown) or .mmd (default: print to stdout).")
@click.option("--format", "fmt", type=click.Choice(["svg", "dot", "mermaid", "md"]), default=None,
              help="The diagram format (default: from --output's extension; mermaid on stdout).")
@click.option("--tree", "tree_id", metavar="ID", help="The tree to draw (default: main tree).")
@click.option("--trace", type=click.Path(exists=True, dir_okay=False), help="Colour nodes by their last status.")
@click.option("--no-expand", is_flag=True, help="Draw SubTrees as single nodes.")
@click.option("--layout", type=click.Choice(["tb", "lr"]), default="tb", show_default=True,
              help="Top-down or left-right.")
@click.option("--depth", type=click.IntRange(min=0), metavar="N",
              help="Draw SubTrees more than N levels below the root as one box.")
@click.option("--wrap", type=click.IntRange(min=0), default=1600, show_default=True, metavar="PX",
              help="SVG, top-down: put children wider than PX pixels on several rows (0: never).")
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE_OR_PATH", help="Load a plugin (repeatable).")
@click.option("--no-default-plugins", is_flag=True, help="Do not load installed plugins (entry points).")
@_include_root_option
def draw_cmd(file: str, output: str | None, tree_id: str | None, trace: str | None, no_expand: bool, layout: str,
             depth: int | None, wrap: int, plugins: tuple[str, ...], include_roots: tuple[str, ...] = (),
             fmt: str | None = None, no_default_plugins: bool = False) -> None:
    """Draw a tree with the paper's symbols (→ ? ⇉ ◇, boxes for actions, ovals for conditions).

    \b
    Examples:
      btrun draw trees/auv_mission.xml -o auv.svg
      btrun draw trees/auv_mission.xml -o auv.md --trace run.jsonl
      btrun draw trees/auv_mission.xml -o auv.svg --layout lr --depth 1
      btrun draw trees/auv_mission.xml --depth 0          Mermaid on stdout (--format dot|svg|md)
    """
    from .render.draw import draw_file
    from .run.runner import make_registry

    if output is not None and not output.lower().endswith((".svg", ".dot", ".gv", ".md", ".mmd")):
        raise click.BadParameter("use .svg, .dot, .md or .mmd", param_hint="--output")
    registry = make_registry(plugins, not no_default_plugins)
    _warn_entry_points(registry)
    if output is None or fmt is not None:   # to stdout, or a format that the extension does not say
        from .render.draw import to_text
        text = to_text(file, fmt or "mermaid", tree_id=tree_id, trace=trace, registry=registry,
                       expand_subtrees=not no_expand, layout=layout, depth=depth, wrap=wrap or None,
                       include_roots=include_roots)
        if output is None:
            click.echo(safe_lines(text), nl=False)
            return
        Path(output).write_text(text, encoding="utf-8")
    else:
        draw_file(file, output, tree_id=tree_id, trace=trace, registry=registry, expand_subtrees=not no_expand,
                  layout=layout, depth=depth, wrap=wrap or None, include_roots=include_roots)
    click.echo(f"wrote {output}")


@main.command("serve-sim")
@click.option("--mavlink", "connect", required=True, metavar="CONNECTION",
              help="Where to serve: tcpin:HOST:PORT, udpin:HOST:PORT, udpout:HOST:PORT or a serial device.")
@click.option("--scenario", default="nominal", show_default=True, metavar="NAME_OR_PATH", help="Simulator scenario.")
@click.option("--seed", type=int, default=None, help="Random seed (default: the scenario's).")
@click.option("--speedup", type=FiniteFloat(min=0.01), default=1.0, show_default=True, metavar="X",
              help="Run the simulated vehicle up to X times faster than real time.")
@click.option("--vehicle-config", metavar="NAME_OR_PATH",
              help="Vehicle mapping (a shipped name or a file): which relay/servo is the drop weight and the payload.")
@click.option("--gcs-timeout", type=FiniteFloat(min=0.1), default=5.0, show_default=True, metavar="SECONDS",
              help="GCS failsafe: vehicle seconds without a ground-station HEARTBEAT.")
@click.option("--gcs-failsafe", type=click.Choice(["surface", "hold", "disarm", "warn", "off"]), default="surface",
              show_default=True, help="What the GCS failsafe does (FS_GCS_ENABLE: SURFACE mode, ALT_HOLD, disarm, "
              "a warning, nothing).")
@click.option("--link-loss", metavar="START:DURATION",
              help="Cut the link from vehicle second START for DURATION vehicle seconds (testing).")
@click.option("--quiet", "-q", is_flag=True, help="Say less: do not print the vehicle's events.")
def serve_sim_cmd(connect: str, scenario: str, seed: int | None, speedup: float, vehicle_config: str | None,
                  gcs_timeout: float, gcs_failsafe: str, link_loss: str | None, quiet: bool) -> None:
    """Serve the built-in simulator as an ArduSub-flavoured MAVLink vehicle.

    Fly it with `btrun TREE --backend mavlink --connect ...`, MAVProxy or QGroundControl.
    The simulated world starts when a ground station arms it or changes its mode; Ctrl-C stops it.

    \b
    Examples:
      btrun serve-sim --mavlink tcpin:127.0.0.1:5760 --scenario leak --speedup 10
      btrun trees/auv_mission.xml --backend mavlink --connect tcp:127.0.0.1:5760 --scenario leak
    """
    from .backends.mavlink import SimServer, load_vehicle_config
    from .backends.sim import load_scenario

    loss = None
    if link_loss:
        start, sep, duration = link_loss.partition(":")
        try:
            loss = (float(start), float(duration))
        except ValueError:
            loss = None
        if not sep or loss is None or not all(map(math.isfinite, loss)) or loss[0] < 0 or loss[1] <= 0:
            raise click.BadParameter("expected START:DURATION in vehicle seconds, e.g. 300:200",
                                     param_hint="--link-loss")
    server = SimServer(load_scenario(scenario), connect, speedup=speedup, seed=seed,
                       config=load_vehicle_config(vehicle_config), gcs_timeout=gcs_timeout,
                       gcs_failsafe={"hold": "ALT_HOLD"}.get(gcs_failsafe, gcs_failsafe.upper()), link_loss=loss,
                       log=(lambda text: None) if quiet else (lambda text: click.echo(text)))
    click.echo(f"serving scenario '{server.sim.scenario.name}' as MAVLink system 1 on {connect} "
               f"(up to {speedup:g}x real time); waiting for a ground station", err=True)
    try:
        server.serve()
    except KeyboardInterrupt:
        pass
    click.echo(f"stopped at vehicle time {server.sim.time:.1f} s", err=True)


@main.command("send")
@click.argument("kind", type=click.Choice(["go", "continue", "surface", "abort", "waypoints"]))
@click.option("--data", metavar="JSON", help='The message\'s fields: {"waypoints": [[north, east], ...]}, '
              '{"channel": "acoustic"}.')
@click.option("--connect", required=True, metavar="CONNECTION",
              help="A link of the vehicle: tcp:HOST:PORT, udpin:HOST:PORT, udpout:HOST:PORT or a serial device "
                   "(ArduSub SITL: its second port).")
@click.option("--target-system", type=click.IntRange(1, 255), default=1, show_default=True,
              help="The vehicle's SYSID_THISMAV.")
@click.option("--system-id", type=click.IntRange(1, 255), default=254, show_default=True,
              help="Ours: an operator console (not the ground station the vehicle's GCS failsafe watches).")
@click.option("--timeout", type=FiniteFloat(min=0.1, max=600), default=10.0, show_default=True,
              metavar="SECONDS", help="How long to wait for the vehicle's HEARTBEAT.")
def send_cmd(kind: str, data: str | None, connect: str, target_system: int, system_id: int, timeout: float) -> None:
    """Send an operator message to a running `btrun --backend mavlink`, as a ground station would.

    The vehicle routes it to every other link, so `btrun` hears it wherever it is connected.

    \b
    Examples:
      btrun send go --connect tcp:127.0.0.1:5762
      btrun send continue --connect tcp:127.0.0.1:5762 --data '{"channel": "acoustic"}'
      btrun send waypoints --connect tcp:127.0.0.1:5762 --data '{"waypoints": [[40, -20], [60, -20]]}'
    """
    from .backends.mavlink.operator import operator_message, send_operator

    message = operator_message(kind, data)
    n = send_operator(message, connect, target_system=target_system, system_id=system_id, timeout=timeout)
    click.echo(f"sent '{kind}' to system {target_system} on {connect} ({n} STATUSTEXT{'s' if n > 1 else ''} "
               f"from system {system_id})")


@main.command("campaign")
@click.argument("tree", type=click.Path(exists=True, dir_okay=False))
@click.option("--plan", required=True, type=click.Path(dir_okay=False), metavar="NAME_OR_PATH",
              help="Campaign plan (YAML): base scenario, variations, properties; a name is looked up in the "
                   "project's campaigns/ first, then the shipped plans.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Local worker processes.")
@click.option("--dask", metavar="ADDRESS", help="Run on a Dask cluster: tcp://host:8786, or local:N.")
@click.option("-o", "--out", default="results", show_default=True, type=click.Path(file_okay=False),
              help="Results folder (a rerun resumes from it).")
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE_OR_PATH", help="Load a plugin (repeatable).")
@click.option("--no-default-plugins", is_flag=True, help="Do not load installed plugins (entry points).")
@click.option("--fresh", is_flag=True, help="Discard the results folder's earlier runs and fly every run.")
@click.option("--no-report", is_flag=True,
              help="Write runs.csv and the failure files only, no report.md/report.html (no re-flown, "
                   "drawn failures: faster, for CI gates).")
@click.option("--no-config", is_flag=True, help="Ignore btrun.toml / [tool.btrun] (plugins, campaigns folders).")
@_include_root_option
def campaign_cmd(tree: str, plan: str, jobs: int, dask: str | None, out: str, plugins: tuple[str, ...],
                 no_default_plugins: bool, fresh: bool, include_roots: tuple[str, ...] = (),
                 no_config: bool = False, no_report: bool = False) -> None:
    """Fly the mission under every fault and condition of a plan; check safety properties.

    Exit 0 when every run satisfies every property, 1 otherwise.

    \b
    Examples:
      btrun campaign trees/auv_mission.xml --plan campaigns/faults.yaml -j 2
      btrun campaign trees/auv_mission.xml --plan campaigns/montecarlo.yaml --dask local:2
    """
    from .campaign import run_campaign
    from .core.interrupts import Interrupted, handle_signals

    from .render.progress import ProgressReport

    from .run.project import project_options
    plugins, no_default_plugins, found_plan = project_options(tree, plugins, no_default_plugins, None,
                                                              use_config=not no_config, plan=plan)
    plan = found_plan or plan
    if not no_default_plugins:
        from .engine.registry import replaced_defaults
        for ep, spec in replaced_defaults(plugins):
            if spec is not None:
                _echo_err(f"note: plugin {_shown(spec)} replaces the installed plugin '{ep.name}' "
                          f"({ep.value.split(':')[0]})")
    state = {"done": 0, "total": 0}
    report = ProgressReport("campaign", sys.stderr)  # a bar on a terminal, plain lines in a log

    def progress(done: int, total: int, failures: int, eta: float | None) -> None:
        state["done"], state["total"] = done, total
        eta_txt = f", {eta:,.0f}s left" if eta is not None and done < total else ""
        report.update(f"{done}/{total} runs, {failures} failing{eta_txt}", done, total)

    try:
        # SIGINT, SIGTERM, SIGHUP: the workers are ended, every finished row is already on disk
        with handle_signals():
            result = run_campaign(tree, plan, jobs=jobs, dask=dask, out=out, plugins=tuple(plugins),
                                  progress=progress, default_plugins=not no_default_plugins, fresh=fresh,
                                  include_roots=tuple(include_roots), report=not no_report)
    except Interrupted as exc:
        report.close()
        _echo_err(f"interrupted by {exc.name}: {state['done']} of {state['total']} runs are recorded in "
                  f"'{Path(out) / 'runs.csv'}'; the same command resumes from there")
        sys.exit(128 + exc.signum)
    finally:
        report.close()
    for why, count in result.stale.items():
        _echo_err(f"note: {count} earlier run(s) in '{out}' flown again: {why} changed")
    for why, count in getattr(result, "untrusted", {}).items():
        _echo_err(f"note: {count} earlier run(s) in '{out}' flown again: {why}")
    for why, count in getattr(result, "discarded", {}).items():
        _echo_err(f"warning: {count} worker answer(s) discarded: {why}")
    if result.resumed:
        _echo_err(f"note: {result.resumed} run(s) reused from '{out}' (same tree, plugins, scenario, plan entry, "
                  f"seed and bt_interp version; --fresh flies them again)")
    n = len(result.rows)
    n_fail = len(result.failures)
    _say(f"{n} runs, {n - n_fail} passed every property, {n_fail} failed")
    if getattr(result, "report_path", None):
        _say(f"report: {result.report_path}")
    sys.exit(1 if n_fail else 0)


@main.command("examples")
@click.argument("folder", type=click.Path(file_okay=False), default="bt_examples")
@click.option("--force", is_flag=True, help="Overwrite files that already exist.")
def examples_cmd(folder: str, force: bool) -> None:
    """Copy the shipped trees, scenarios, campaign plans and the AUV plugin into FOLDER to edit.

    \b
    Example:
      btrun examples my_missions && cd my_missions
      btrun trees/auv_mission.xml --sim --scenario scenarios/leak.yaml
    """
    from .core.resources import copy_examples

    try:
        written = copy_examples(folder, force=force)
    except FileExistsError as exc:
        raise click.UsageError(str(exc))
    kinds = sorted({p.relative_to(folder).parts[0] for p in written if len(p.relative_to(folder).parts) > 1})
    click.echo(f"wrote {len(written)} file(s) to {folder}/ ({', '.join(k + '/' for k in kinds)}, btrun.toml: "
               f"the copied plugins/auv.py replaces the installed one there)")
    click.echo(f"try: cd {folder} && btrun trees/auv_mission.xml --sim")


if __name__ == "__main__":  # pragma: no cover
    main()
