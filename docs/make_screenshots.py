"""The README's pictures, made by running btrun (needs the test extra: pyte for the terminal).

    python docs/make_screenshots.py    # writes docs/img/live.png, leak-plot.png, campaign-passfail.png

* `live.png`: `btrun trees/auv_mission.xml --sim --scenario leak --live` in a 100x30 terminal
  (a pseudo-terminal read back by the pyte emulator), the first frame after the leak's abort,
  drawn cell by cell with its colours;
* `leak-plot.png`: `btrun trees/auv_mission.xml --sim --scenario leak --plot ...`;
* `campaign-passfail.png`: the report's pass/fail picture of
  `btrun campaign trees/fragile_mission.xml --plan campaigns/faults.yaml -j 2` (about a minute).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"
BTRUN = [sys.executable, "-c", "from bt_interp.cli import main; main()"]

# xterm's 16 colours as rich emits them (pyte names them)
COLOURS = {"default": "#d0d0d0", "black": "#000000", "red": "#e05252", "green": "#6cc66c", "brown": "#d7b34a",
           "yellow": "#e5d55a", "blue": "#6a8cf0", "magenta": "#c678dd", "cyan": "#56b6c2", "white": "#e0e0e0",
           "brightblack": "#7a7a7a", "brightred": "#ff6e6e", "brightgreen": "#8ae68a", "brightyellow": "#fff27a",
           "brightblue": "#8fb0ff", "brightmagenta": "#e59cff", "brightcyan": "#7fe0ea", "brightwhite": "#ffffff"}


def live_frame(cols: int = 100, rows: int = 30):
    sys.path.insert(0, str(ROOT / "tests"))
    from ptyterm import Terminal  # the same harness as tests/test_live.py

    term = Terminal(cols, rows, str(ROOT / "trees" / "auv_mission.xml"), "--sim", "--scenario", "leak", "--live",
                    keep_cells=True)
    try:
        term.finish()
    finally:
        term.close()
    # the first whole frame that shows the abort under way
    i = next(i for i, f in enumerate(term.frames) if "ABORT" in f[0] and "DropWeight" in "\n".join(f))
    snap = {"buffer": term.cells[i]}
    return snap["buffer"], cols, rows


def draw_screen(buffer, cols: int, rows: int, out: Path) -> None:
    from matplotlib.figure import Figure

    cw, ch = 0.0825, 0.165  # inches a cell
    fig = Figure(figsize=(cols * cw + 0.2, rows * ch + 0.2), dpi=110)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(-1, cols + 1)
    ax.set_ylim(rows + 0.6, -0.6)
    ax.axis("off")
    fig.patch.set_facecolor("#1e1e1e")
    for y in range(rows):
        line = buffer.get(y, {})
        for x in range(cols):
            c = line.get(x)
            if c is None or c.data in (" ", ""):
                continue
            fg = c.fg if c.fg != "default" else "default"
            if c.reverse:
                ax.add_patch(_cell(x, y, "#d0d0d0"))
                color = "#1e1e1e"
            else:
                color = COLOURS.get(fg, "#" + fg if len(fg) == 6 else "#d0d0d0")
            ax.text(x, y, c.data, fontsize=8.2, family="DejaVu Sans Mono", color=color, va="center", ha="left",
                    fontweight="bold" if c.bold else "normal")
    fig.savefig(out, facecolor=fig.get_facecolor())


def _cell(x, y, color):
    from matplotlib.patches import Rectangle
    return Rectangle((x - 0.05, y - 0.5), 1.0, 1.0, color=color, linewidth=0)


def main() -> int:
    IMG.mkdir(parents=True, exist_ok=True)
    buffer, cols, rows = live_frame()
    draw_screen(buffer, cols, rows, IMG / "live.png")
    subprocess.run(BTRUN + [str(ROOT / "trees" / "auv_mission.xml"), "--sim", "--scenario", "leak", "-q",
                            "--plot", str(IMG / "leak-plot.png")], check=False, cwd=ROOT)
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(BTRUN + ["campaign", str(ROOT / "trees" / "fragile_mission.xml"), "--plan",
                                str(ROOT / "campaigns" / "faults.yaml"), "-j", "2", "-o", tmp], check=False, cwd=ROOT)
        shutil.copy(Path(tmp) / "passfail.png", IMG / "campaign-passfail.png")
    for p in sorted(IMG.glob("*.png")):
        print(f"{p.relative_to(ROOT)}: {p.stat().st_size // 1024} KB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
