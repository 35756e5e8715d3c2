"""`btrun --live`: a terminal UI drawn with `rich` while the tree runs.

What it shows, on every frame and whatever the terminal's size:

* a header with the tick counter, the simulated time, the root's status, the running phase and
  the real-time factor (and "paused");
* the tree collapsed to what fits: the running path expanded, every other branch folded into
  one line, SubTrees merged with their root (`▸ Safety`), coloured by status; when even that is
  too tall, the deepest lines off the running path go first (`TreeFold`); `e` shows the whole tree,
  scrolled with the arrow keys / PgUp / PgDn;
* the vehicle (depth, altitude, position, battery, leak, weight, faults), the blackboard and the
  last lines of the narrative (faults, operator messages, the abort) in panes beside the tree.

Keys: space/p pause, s (or n) one tick while paused, + / - double / halve the real-time factor,
0 as fast as possible, e expand all, arrows / PgUp / PgDn scroll, q quit (the tree is halted).

Frames are drawn at most `fps` times per wall second and take at most a tenth of the wall time
between them, and are drawn at once when something decides the run (a fault, an operator
message, the abort flag, the root finishing), so a run costs a few frames, not one per tick.
`benchmarks/live_bench.py` measures what it costs.
"""

from __future__ import annotations

import collections
import os
import sys
import time
from dataclasses import dataclass
from typing import Any

from ..core.mission import ABORTED_STATES
from ..run.observer import RunObserver
from ..run.pacing import Pacer
from ..core.status import Status
from .narrative import Narrative, _fmt_time, mission_phase
from .outline import SYMBOLS, STATUS_MARK, reported_status

STATUS_STYLE = {"RUNNING": "bold yellow", "SUCCESS": "green", "FAILURE": "bold red", "IDLE": "bright_black",
                "SKIPPED": "blue"}
#: sim events that decide a run: drawn at once, whatever the frame rate
_URGENT_EVENTS = ("fault_injected", "fault_cleared", "message_delivered", "surfaced", "collision",
                  "seabed_contact", "battery_empty", "weight_dropped")
LIVE_MARK = {**STATUS_MARK, "IDLE": "·"}


# ---------------------------------------------------------------------------------------------
@dataclass
class TreeLine:
    depth: int
    status: str
    label: str
    hidden: int = 0  # descendants folded into this line
    keep: bool = False  # on the running path, or a top-level branch: never dropped to fit
    parent: int = -1


def _is_subtree(node) -> bool:
    return getattr(node, "KIND", "") == "SubTree"


def _label(node) -> str:
    if _is_subtree(node):
        return f"▸ {node.name}"
    sym = SYMBOLS.get(node.node_id, "")
    kind = getattr(node, "KIND", "")
    name = node.name or node.node_id
    if kind == "Condition":
        name += "?"
    return f"{sym} {name}" if sym else name


def _count(node) -> int:
    return sum(1 + _count(c) for c in node.children)


def tree_lines(root, *, expand_all: bool = False) -> list[TreeLine]:
    """The runtime tree as lines: running nodes (and the root) show their children, every other
    node is one line with the number of nodes folded into it. A SubTree and its root are one line."""
    lines: list[TreeLine] = []

    def walk(node, depth: int, parent: int, top: bool) -> None:
        shown = node
        if _is_subtree(node) and len(node.children) == 1:
            shown = node.children[0]  # "▸ Safety" stands for the SubTree and its root
        st = reported_status(node)
        running = st == "RUNNING" or reported_status(shown) == "RUNNING"
        expand = expand_all or running or depth == 0
        lines.append(TreeLine(depth, st, _label(node), 0 if expand else _count(shown), keep=running or top or
                              depth == 0, parent=parent))
        if expand:
            me = len(lines) - 1
            for c in shown.children:
                walk(c, depth + 1, me, depth == 0)

    walk(root, 0, -1, True)
    return lines


def fit_lines(lines: list[TreeLine], height: int) -> list[TreeLine]:
    """At most `height` lines: drop the deepest lines that are not kept (their parent then counts
    them as folded), as long as the tree is too tall."""
    if len(lines) <= height:
        return lines
    alive = [True] * len(lines)
    hidden = [ln.hidden for ln in lines]
    n = len(lines)
    order = sorted((i for i, ln in enumerate(lines) if not ln.keep), key=lambda i: (-lines[i].depth, -i))
    for i in order:
        if n <= height:
            break
        alive[i] = False
        n -= 1
        p = lines[i].parent
        while p >= 0 and not alive[p]:
            p = lines[p].parent
        if p >= 0:
            hidden[p] += 1 + hidden[i]
    out = []
    for i, ln in enumerate(lines):
        if alive[i]:
            out.append(TreeLine(ln.depth, ln.status, ln.label, hidden[i], ln.keep, ln.parent))
    return out[:height]


# ---------------------------------------------------------------------------------------------
class KeyReader:
    """Single keys from a terminal's stdin (cbreak mode, no echo), restored on close."""

    def __init__(self, stream=None):
        self.fd = None
        self._saved = None
        stream = stream if stream is not None else sys.stdin
        try:
            if stream is None or not stream.isatty():
                return
            import termios
            import tty
            self.fd = stream.fileno()
            self._saved = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)
        except (ImportError, OSError, ValueError, AttributeError):
            self.fd = None

    def read(self) -> list[str]:
        if self.fd is None:
            return []
        import select
        keys: list[str] = []
        while select.select([self.fd], [], [], 0)[0]:
            data = os.read(self.fd, 64)
            if not data:
                break
            keys.extend(_split_keys(data.decode("utf-8", "replace")))
        return keys

    def close(self) -> None:
        if self.fd is not None and self._saved is not None:
            import termios
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self.fd = None


_ESCAPES = {"\x1b[A": "up", "\x1b[B": "down", "\x1b[5~": "pgup", "\x1b[6~": "pgdn", "\x1b[H": "home",
            "\x1b[F": "end"}


def _split_keys(text: str) -> list[str]:
    out = []
    i = 0
    while i < len(text):
        for seq, name in _ESCAPES.items():
            if text.startswith(seq, i):
                out.append(name)
                i += len(seq)
                break
        else:
            out.append(text[i])
            i += 1
    return out


# ---------------------------------------------------------------------------------------------
class LiveView(RunObserver):
    """The --live screen: a `RunObserver` (`on_status`, `on_sim_event`, `on_tick`, `on_mission`);
    give `pacer` to the run loop; `close()` leaves the last frame on the terminal."""

    def __init__(self, console=None, *, title: str = "", fps: float = 10.0, realtime: float | None = None,
                 keys: KeyReader | None = None, verbose: bool = False):
        from rich.console import Console
        self.console = console if console is not None else Console()
        self.title = title
        self.min_interval = 1.0 / fps if fps > 0 else 0.0
        self.keys = keys if keys is not None else KeyReader()
        self.pacer = Pacer(realtime, poll=self._poll)
        self.events: collections.deque[str] = collections.deque(maxlen=200)
        self.narrative = Narrative(self.events.append, verbose=verbose)
        self.tree: Any = None  # the running Tree, from the first tick on
        self.status = Status.IDLE
        self.frames = 0
        self.draw_time = 0.0  # wall seconds spent drawing
        self.faults: dict[str, bool] = {}  # fault kind -> still active
        self.expand_all = False
        self.scroll = 0
        self._next_frame = 0.0
        self._next_poll = 0.0
        self._urgent = False
        self._aborted = False
        self._wall0 = time.perf_counter()
        self._sim0 = None
        self._live: Any = None  # rich.live.Live while the screen is up

    # -- run callbacks ---------------------------------------------------------------------
    def on_status(self, ev) -> None:
        self.narrative.on_status(ev)
        if ev.path.count("/") <= 1 and ev.new in (Status.SUCCESS, Status.FAILURE):
            self._urgent = True

    def on_sim_event(self, ev: dict) -> None:
        self.narrative.on_sim_event(ev)
        kind = str(ev.get("kind", ""))
        if kind in ("fault_injected", "fault_cleared"):
            what = str(ev.get("fault") or ev.get("detail", "")).split()[0]
            self.faults[what] = kind == "fault_injected"
        if kind.startswith(_URGENT_EVENTS):
            self._urgent = True

    def on_mission(self, state) -> None:
        """The mission hook's state: an abort (or its end) is drawn at once."""
        aborted = state in ABORTED_STATES
        if aborted != self._aborted:
            self._aborted = aborted
            self._urgent = True

    def on_tick(self, tree, status) -> None:
        self.tree = tree
        self.status = status
        if self._sim0 is None:
            self._sim0 = tree.clock.now()
            self._wall0 = time.perf_counter()  # the achieved factor counts from the first tick
            self._start()
        if (self._urgent or status is not Status.RUNNING or self.pacer.paused
                or time.perf_counter() >= self._next_frame):
            self.draw()

    # -- screen --------------------------------------------------------------------------
    def _start(self) -> None:
        from rich.live import Live
        self._live = Live(console=self.console, auto_refresh=False, screen=True, redirect_stdout=False,
                          redirect_stderr=False)
        self._live.start()

    def draw(self) -> None:
        if self.tree is None:
            return
        self._urgent = False
        t0 = time.perf_counter()
        self.frames += 1
        if self._live is not None:
            self._live.update(self.render(), refresh=True)
        # at most `fps` frames a second, and drawing at most a tenth of the run's time: a slow
        # terminal or a big screen gets fewer frames, not a slower run
        spent = time.perf_counter() - t0
        self.draw_time += spent
        self._next_frame = t0 + spent + max(self.min_interval, 9.0 * spent)

    def close(self) -> None:
        try:
            if self._live is not None:
                frame = self.render() if self.tree is not None else None
                self._live.stop()
                self._live = None
                if frame is not None:  # the last frame stays in the scrollback, above the summary
                    self.console.print(frame, height=self.console.size.height - 1)
        finally:
            self.keys.close()

    # -- keys --------------------------------------------------------------------------------
    def _poll(self) -> None:
        now = time.perf_counter()
        if now < self._next_poll:
            return
        self._next_poll = now + 0.03  # keys are read ~30 times a second, not on every tick
        keys = self.keys.read()
        if not keys:
            return
        for k in keys:
            self.key(k)
        self.draw()

    def key(self, k: str) -> None:
        p = self.pacer
        if k in (" ", "p"):
            p.pause(not p.paused)
        elif k in ("s", "n", "."):
            p.step()
        elif k in ("+", "="):
            p.set_factor((p.factor or 64.0) * 2)
        elif k == "-":
            p.set_factor(max(0.125, (p.factor or 128.0) / 2))
        elif k == "0":
            p.set_factor(None)
        elif k == "1":
            p.set_factor(1.0)
        elif k == "e":
            self.expand_all = not self.expand_all
            self.scroll = 0
        elif k in ("up", "k"):
            self.scroll = max(0, self.scroll - 1)
        elif k in ("down", "j"):
            self.scroll += 1
        elif k == "pgup":
            self.scroll = max(0, self.scroll - 10)
        elif k == "pgdn":
            self.scroll += 10
        elif k == "home":
            self.scroll = 0
        elif k == "q":
            raise KeyboardInterrupt

    # -- rendering ----------------------------------------------------------------------------
    def header(self) -> str:
        tree = self.tree
        t = _fmt_time(tree.clock.now()).strip()
        f = self.pacer.factor
        speed = "max" if f is None else f"{f:g}x"
        elapsed = time.perf_counter() - self._wall0
        if self._sim0 is not None and elapsed > 0:
            speed += f" ({(tree.clock.now() - self._sim0) / elapsed:,.0f}x)"
        parts = [f"tick {tree.tick_count}", f"t={t}", self.status.value, mission_phase(tree), speed]
        if self._aborted:
            parts.append("ABORT")
        if self.pacer.paused:
            parts.append("PAUSED")
        return "  ".join(parts)

    def render(self):
        from rich.layout import Layout
        from rich.panel import Panel
        from rich.text import Text

        width, height = self.console.size
        head = Text(self.header(), style="bold reverse", no_wrap=True, overflow="ellipsis")
        if self.title:
            head = Text.assemble(head, Text(f"  {self.title}", style="bold"), no_wrap=True, overflow="ellipsis")
        keys = Text("space pause  s step  +/- speed  0 max  e expand  ↑↓ scroll  q quit", style="dim",
                    no_wrap=True, overflow="ellipsis")
        body_h = max(3, height - 2)
        side_w = 30 if width < 100 else 40
        tree_w = max(20, width - side_w)
        # left: the tree, as tall as it needs, and the narrative's last lines under it;
        # right: the vehicle and the blackboard
        if self.expand_all:
            tree_h, ev_h = body_h, 0
        else:
            shown = len(self._tree_lines(max(1, body_h - 2 - 4)))
            tree_h = min(body_h, max(3, shown + 2))
            ev_h = body_h - tree_h
            if ev_h < 3:
                tree_h, ev_h = body_h, 0
        left = Layout()
        parts = [Layout(Panel(self._tree_text(tree_h - 2), title="tree", border_style="blue", padding=(0, 1)),
                          size=tree_h)]
        if ev_h:
            parts.append(Layout(Panel(self._events_text(ev_h - 2), title="events", border_style="magenta"),
                                size=ev_h))
        left.split_column(*parts)
        veh = self._vehicle_text()
        veh_h = min(len(veh.plain.splitlines()) + 2, max(3, body_h // 2))
        side = Layout()
        side.split_column(Layout(Panel(veh, title="vehicle", border_style="cyan"), size=veh_h),
                          Layout(Panel(self._blackboard_text(body_h - veh_h - 2), title="blackboard",
                                       border_style="green")))
        body = Layout()
        body.split_row(Layout(left, size=tree_w), Layout(side))
        root = Layout()
        root.split_column(Layout(head, size=1), Layout(body, size=body_h), Layout(keys, size=1))
        return root

    def _tree_lines(self, height: int) -> list[TreeLine]:
        lines = tree_lines(self.tree.root, expand_all=self.expand_all)
        if self.expand_all:
            top = min(self.scroll, max(0, len(lines) - height))
            self.scroll = top
            return lines[top:top + height]
        return fit_lines(lines, height)

    def _tree_text(self, height: int):
        from rich.text import Text
        shown = self._tree_lines(height)
        text = Text(no_wrap=True, overflow="ellipsis")
        for i, ln in enumerate(shown):
            if i:
                text.append("\n")
            text.append("  " * ln.depth)
            text.append(LIVE_MARK.get(ln.status, "?") + " ", style=STATUS_STYLE.get(ln.status, ""))
            text.append(ln.label, style=STATUS_STYLE.get(ln.status, "") if ln.status != "IDLE" else "")
            if ln.hidden:
                text.append(f" +{ln.hidden}", style="dim")
        return text

    def _vehicle_text(self):
        from rich.text import Text
        v = getattr(self.tree.ctx, "vehicle", None) if self.tree is not None else None
        text = Text(no_wrap=True, overflow="ellipsis")
        rows = []

        def get(name):
            try:
                return getattr(v, name)
            except Exception:  # noqa: BLE001 - a backend's property may fail: show "-"
                return None

        from ..backends.base import NullVehicle
        if v is None or isinstance(v, NullVehicle) or get("depth") is None:
            rows.append(("vehicle", "none"))
        else:
            def num(name, fmt):
                x = get(name)
                return fmt.format(x) if isinstance(x, (int, float)) else "-"
            rows.append(("depth", num("depth", "{:.1f} m")))
            rows.append(("altitude", num("altitude", "{:.1f} m")))
            x, y = get("x"), get("y")
            rows.append(("position", f"{x:.0f}, {y:.0f}" if isinstance(x, (int, float)) and
                         isinstance(y, (int, float)) else "-"))
            b = get("battery")
            rows.append(("battery", f"{100 * b:.0f}%" if isinstance(b, (int, float)) else "-"))
            rows.append(("leak", "YES" if get("leak") else "no"))
            rows.append(("weight", "dropped" if get("weight_dropped") else "on board"))
            rows.append(("faults", ", ".join(k if on else f"{k} (cleared)" for k, on in self.faults.items())
                         or "none"))
        for i, (k, val) in enumerate(rows):
            if i:
                text.append("\n")
            bad = (k == "leak" and val == "YES") or (k == "weight" and val == "dropped") or (
                k == "faults" and val != "none")
            text.append(f"{k:<9}", style="bold")
            text.append(val, style="bold red" if bad else "")
        return text

    def _events_text(self, height: int):
        from rich.text import Text
        lines = list(self.events)[-max(1, height):]
        text = Text(no_wrap=True, overflow="ellipsis")
        for i, line in enumerate(lines):
            if i:
                text.append("\n")
            body = line.split(". ", 1)[-1].strip()  # drop the narrative's numbering
            style = "bold red" if ("[fault" in body or " no" in body or "failed" in body or
                                    "Abort" in body) else ""
            text.append(body, style=style)
        return text

    def _blackboard_text(self, height: int):
        from rich.text import Text
        text = Text(no_wrap=True, overflow="ellipsis")
        try:
            items = sorted(self.tree.blackboard.items())
        except Exception:  # noqa: BLE001 - a blackboard value that cannot be listed: show none
            items = []
        for i, (k, val) in enumerate(items[:max(1, height)]):
            if i:
                text.append("\n")
            s = val if isinstance(val, str) and val.isprintable() else repr(val)  # no control characters
            if isinstance(val, float):
                s = f"{val:g}"
            text.append(f"{k}", style="bold")
            text.append(f" {s}")
        return text


def live_unsupported(stream=None) -> str | None:
    """Why --live cannot draw here (None when it can): the output is not a terminal (a pipe, a
    log file), or `rich` is not installed."""
    stream = stream if stream is not None else sys.stdout
    try:
        tty = bool(stream.isatty()) and os.environ.get("TERM", "") != "dumb"
    except (AttributeError, ValueError):
        tty = False
    if not tty:
        return "--live needs a terminal"
    try:
        import rich  # noqa: F401
    except ImportError:
        return "--live needs the 'rich' package (pip install 'bt_interp[live]')"
    return None


__all__ = ["LiveView", "Pacer", "KeyReader", "tree_lines", "fit_lines", "live_unsupported", "TreeLine"]
