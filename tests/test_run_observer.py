"""Issue 26 item 5 (the `run_file` part): one `RunObserver` instead of seven callbacks.  The old
keywords still work for one release, with a DeprecationWarning, and report exactly what the
observer's methods do."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from bt_interp import Status
from bt_interp.core.errors import BTError
from bt_interp.core.mission import MissionState
from bt_interp.run.observer import HOOKS, hooks_of
from bt_interp.run.runner import RunObserver, RunOptions, make_registry, run_file

REPO = Path(__file__).resolve().parents[1]
TREE = str(REPO / "trees" / "auv_mission.xml")


class Recorder(RunObserver):
    def __init__(self):
        self.calls: list[tuple[str, object]] = []

    def on_tree(self, tree):
        self.calls.append(("tree", tree))

    def on_tick(self, tree, status):
        self.calls.append(("tick", status))

    def on_status(self, change):
        self.calls.append(("status", change))

    def on_sim_event(self, event):
        self.calls.append(("event", event["kind"]))

    def on_sample(self, sample):
        self.calls.append(("sample", sample["t"]))

    def on_mission(self, state):
        self.calls.append(("mission", state))

    def on_end(self, result):
        self.calls.append(("end", result))

    def of(self, kind):
        return [v for k, v in self.calls if k == kind]


def test_an_observer_is_told_the_whole_run_in_order():
    rec = Recorder()
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)     # the observer is not the deprecated way
        result = run_file(RunOptions(file=TREE, sim=True, scenario="leak", signals=False), observer=rec,
                          registry=make_registry())
    kinds = [k for k, _ in rec.calls]
    assert kinds[0] == "tree" and kinds[-1] == "end" and rec.of("end") == [result]
    assert kinds.index("tree") < kinds.index("tick") and len(rec.of("tick")) == result.ticks
    assert rec.of("tick")[-1] is result.status is Status.RUNNING     # ended by the surface hold
    assert "fault_injected" in rec.of("event") and rec.of("event") == [e["kind"] for e in result.events]
    # the mission's story: aborted under water, then safe at the surface, and the run ended safe
    states = rec.of("mission")
    assert states[:2] == [MissionState.ABORTED, MissionState.ABORTED_SAFE] and states[-1] is MissionState.ABORTED_SAFE
    assert result.outcome == "aborted and surfaced" and result.mission_state is MissionState.ABORTED_SAFE
    # a sample a simulated second (RunOptions.sample_every), with no trace asked for
    samples = rec.of("sample")
    assert samples[0] == 0.0 and len(samples) == pytest.approx(result.sim_time, abs=2)
    assert all(b - a == pytest.approx(1.0, abs=0.11) for a, b in zip(samples, samples[:-1][1:]))
    # and one more on the last tick, where that is not a sample's own: the run ends on the vehicle's last state
    assert 0 < samples[-1] - samples[-2] < 1.0 and samples[-1] == pytest.approx(result.sim_time)
    assert {c.path.split("/")[-1] for c in rec.of("status")} >= {"NoLeaks", "SetMissionAbort", "DropWeight"}


def test_the_old_keywords_warn_and_tell_the_same():
    rec = Recorder()
    run_file(RunOptions(file=TREE, sim=True, scenario="leak", signals=False, ticks=800), observer=rec)
    changes, events, ticks, trees = [], [], [], []
    with pytest.warns(DeprecationWarning, match=r"run_file\(on_event=\.\.\., on_sim_event=\.\.\., on_tick=\.\.\., "
                                                r"on_tree=\.\.\.\) is deprecated"):
        run_file(RunOptions(file=TREE, sim=True, scenario="leak", signals=False, ticks=800),
                 on_event=changes.append, on_sim_event=lambda e: events.append(e["kind"]),
                 on_tick=lambda t, s: ticks.append(s), on_tree=trees.append)
    assert [(c.path, c.old, c.new) for c in changes] == [(c.path, c.old, c.new) for c in rec.of("status")]
    assert events == rec.of("event") and ticks == rec.of("tick") and len(trees) == 1
    with pytest.raises(TypeError, match="not both"):
        run_file(RunOptions(file=TREE, sim=True, ticks=1), observer=rec, on_tick=lambda t, s: None)
    with pytest.raises(TypeError, match="must be a bt_interp.run.runner.RunObserver"):
        run_file(RunOptions(file=TREE, sim=True, ticks=1), observer=object())  # type: ignore[arg-type]


def test_a_method_left_as_the_default_is_not_called():
    assert all(getattr(hooks_of(RunObserver()), name) is None for name in HOOKS)

    class Ticks(RunObserver):
        def on_tick(self, tree, status):
            pass
    hooks = hooks_of(Ticks())
    assert hooks.on_tick is not None and [n for n in HOOKS if getattr(hooks, n) is not None] == ["on_tick"]
    obs = RunObserver()
    obs.on_end = lambda result: None                   # set on the instance: called too
    assert hooks_of(obs).on_end is obs.on_end


def test_plugin_errors_and_overruns_reach_the_observer(tmp_path):
    plugin = tmp_path / "slow.py"
    plugin.write_text("import time\n"
                      "def register(reg):\n"
                      "    @reg.action('Boom')\n"
                      "    def boom():\n"
                      "        raise RuntimeError('no')\n"
                      "    @reg.action('Slow')\n"
                      "    def slow():\n"
                      "        time.sleep(0.05)\n"
                      "        return True\n")
    tree = tmp_path / "t.xml"
    tree.write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><Fallback><Boom/><Slow/></Fallback>'
                    '</BehaviorTree></root>')

    class Errors(RunObserver):
        def __init__(self):
            self.errors, self.overruns = [], []

        def on_plugin_error(self, error):
            self.errors.append(error)

        def on_overrun(self, record):
            self.overruns.append(record)
    obs = Errors()
    r = run_file(RunOptions(file=str(tree), plugins=(str(plugin),), default_plugins=False, rate=1000, signals=False),
                 observer=obs)
    assert r.outcome == "tree returned SUCCESS"
    assert len(obs.errors) == 1 and isinstance(obs.errors[0], BTError) and "RuntimeError: no" in obs.errors[0].message
    assert [o["node"].split("/")[-1] for o in obs.overruns] == ["Slow"]


def test_a_hook_set_to_none_on_the_instance_is_not_called():
    class Both(RunObserver):
        def on_status(self, change):
            raise AssertionError("called")

        def on_tick(self, tree, status):
            pass

    quiet = Both()
    quiet.on_status = None       # as btrun --quiet's observer does: its narrative tells no change
    hooks = hooks_of(quiet)
    assert hooks.on_status is None and hooks.on_tick is not None
    assert hooks_of(Both()).on_status is not None
