"""Issue 26 item 4: backends register through the entry-point group `bt_interp.backends`, the
shipped `sim`, `mavlink` and `null` included, and the runner and CLI know none by name.  A third
party's backend is installed here as a real distribution would be: a `*.dist-info` folder with an
`entry_points.txt` on `sys.path` (nothing is pip-installed), flown by `btrun` in a subprocess."""

from __future__ import annotations

import importlib.metadata as md
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from bt_interp.backends import backend_factory, backend_names, check_backend_options
from bt_interp.backends.base import BACKEND_FEATURES, BackendFactory, features_of
from bt_interp.cli import main
from bt_interp.core.errors import LoadError

REPO = Path(__file__).resolve().parents[1]
TREE = str(REPO / "trees" / "auv_mission.xml")

BACKEND = '''
from bt_interp.backends.base import BackendFactory, CountingClock, NullVehicle, NullWorld

LOG = []


class AcmeVehicle(NullVehicle):
    """Sinks 1 m a second on the backend's clock (a NullVehicle never moves)."""

    def __init__(self, clock, tag):
        super().__init__()
        self._clock, self.tag = clock, tag

    depth = property(lambda self: self._clock.now())
    at_surface = property(lambda self: self._clock.now() < 0.5)


class AcmeBackend:
    features = frozenset({"events", "summary", "close", "start"})

    def __init__(self, tag):
        self.clock = CountingClock()
        self.vehicle = AcmeVehicle(self.clock, tag)
        self.events, self.world, self.time_limit = [], NullWorld(), None
        self._listeners = []

    time = property(lambda self: self.clock.now())

    def step(self, dt):
        self.clock.sleep(dt)

    def sample(self):
        return {"t": self.time, "x": 0.0, "y": 0.0, "depth": self.vehicle.depth}

    def add_listener(self, fn):               # the events so far first (start() came before)
        for ev in self.events:
            fn(ev)
        self._listeners.append(fn)

    def start(self):
        ev = {"time": 0.0, "kind": "acme_started", "detail": "the acme link is up", "data": {}}
        self.events.append(ev)
        for fn in self._listeners:
            fn(ev)

    def summary(self):
        return {"acme_depth": round(self.vehicle.depth, 1), "acme_tag": self.vehicle.tag}

    def close(self):
        with open("acme-closed.txt", "w") as fh:
            fh.write("closed")


def create(options):                        # a plain function taking the run's options
    return AcmeBackend(f"seed {options.seed}")


ACME_LINK = BackendFactory(create=lambda options: AcmeBackend(f"link {options.connect}"), options=("connect",),
                           capabilities=frozenset({"depth"}), description="acme over a link")
'''

NODES = '''
def register(registry):
    @registry.action("DiveBelow")
    def dive_below(vehicle, depth: float):
        while vehicle.depth < depth:
            yield
        return True
'''

ACME_TREE = ('<root BTCPP_format="4"><BehaviorTree ID="Dive"><Sequence><Timeout msec="60000"><DiveBelow depth="3"/>'
             '</Timeout><AlwaysSuccess/></Sequence></BehaviorTree></root>')


@pytest.fixture
def acme(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    (site / "acme_backend.py").write_text(BACKEND)
    info = site / "acme_backend-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-backend\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[bt_interp.backends]\nacme = acme_backend:create\n"
                                           "acme-link = acme_backend:ACME_LINK\n")
    (tmp_path / "nodes.py").write_text(NODES)
    (tmp_path / "dive.xml").write_text(ACME_TREE)
    return tmp_path


def btrun(where: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(where / "site"))
    env.pop("BTRUN_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "bt_interp", *args], cwd=where, env=env, capture_output=True,
                          text=True, timeout=120)


def test_the_shipped_backends_are_entry_points_of_the_installed_distribution(tmp_path):
    # asked away from the checkout, whose root may hold an older bt_interp.egg-info (ignored by git)
    r = subprocess.run([sys.executable, "-c", "import importlib.metadata as md, json; print(json.dumps("
                        "{ep.name: ep.value for ep in md.entry_points(group='bt_interp.backends')}))"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=60)
    eps = json.loads(r.stdout)
    assert {"sim", "mavlink", "null"} <= set(eps), "reinstall (pip install -e .): the group is in pyproject.toml"
    assert '[project.entry-points."bt_interp.backends"]' in (REPO / "pyproject.toml").read_text()
    for name in ("sim", "mavlink", "null"):
        factory = backend_factory(name)
        assert isinstance(factory, BackendFactory) and eps[name].startswith("bt_interp.backends")
    assert backend_factory("mavlink").options == ("connect", "vehicle_config")
    assert "sonar" not in backend_factory("mavlink").capabilities and "sonar" in backend_factory("sim").capabilities
    assert {"sim", "mavlink", "null"} <= set(backend_names())


def test_a_third_party_backend_flies_a_tree_through_its_entry_point(acme):
    r = btrun(acme, "dive.xml", "--backend", "acme", "--plugin", "nodes.py", "--no-default-plugins",
              "--seed", "7", "--json", "--trace", "t.jsonl")
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads(r.stdout[r.stdout.index("{"):])
    assert data["outcome"] == "tree returned SUCCESS" and data["status"] == "SUCCESS"
    # DiveBelow waited for the acme vehicle to sink 3 m at 1 m/s, ticked at 10 Hz on its clock
    assert data["sim_time"] == pytest.approx(3.0, abs=0.11) and data["ticks"] == 31
    assert data["summary"] == {"acme_depth": 3.0, "acme_tag": "seed 7"}    # its summary(), its options
    assert (acme / "acme-closed.txt").read_text() == "closed"             # close(): declared, called
    records = [json.loads(line) for line in (acme / "t.jsonl").read_text().splitlines()]
    assert [r["kind"] for r in records if r["type"] == "sim"] == ["acme_started"]  # start() before tick 1
    assert "backend: acme" in r.stderr


def test_a_third_party_backend_is_listed_and_its_own_options_go_with_it(acme):
    r = btrun(acme, "run", "--help")
    assert r.returncode == 0 and "[acme|acme-link|mavlink|null|sim|MODULE:FACTORY]" in " ".join(r.stdout.split())
    r = btrun(acme, "dive.xml", "--backend", "acmee", "--plugin", "nodes.py")
    assert r.returncode == 2 and "unknown backend 'acmee'" in r.stderr and "Did you mean 'acme'" in r.stderr
    r = btrun(acme, "dive.xml", "--backend", "acme-link", "--connect", "radio:9", "--plugin", "nodes.py",
              "--no-default-plugins", "-q", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout[r.stdout.index("{"):])["summary"]["acme_tag"] == "link radio:9"
    # --connect is now read by two backends; --vehicle-config by one
    r = btrun(acme, "dive.xml", "--backend", "acme", "--connect", "radio:9")
    assert r.returncode == 2 and "--connect goes with --backend acme-link or mavlink" in r.stderr, r.stderr
    r = btrun(acme, "validate", "--safety", "--backend", "acme-link", "--no-default-plugins", "dive.xml",
              "--plugin", "nodes.py")
    assert r.returncode == 0, r.stdout + r.stderr


def test_backend_options_are_the_backends_to_check():
    check_backend_options("mavlink", {"connect": "--connect", "vehicle_config": "--vehicle-config"})
    check_backend_options("sim", {})
    for chosen in ("sim", "null", None, "my.module:create"):
        with pytest.raises(LoadError, match="^--connect and --vehicle-config go with --backend mavlink$"):
            check_backend_options(chosen, {"vehicle_config": "--vehicle-config"})
    with pytest.raises(LoadError, match="unknown backend 'simm'") as info:
        backend_factory("simm")
    assert "did you mean 'sim'" in (info.value.hint or "")


@pytest.mark.parametrize("args, message", [
    ([TREE, "--backend", "mavlnk"], "Did you mean 'mavlink'?"),
    ([TREE, "--backend", "nocolon"], "or MODULE:FACTORY"),
    ([TREE, "--sim", "--vehicle-config", "ardusub-sitl"], "--connect and --vehicle-config go with --backend mavlink"),
    (["validate", "--safety", "--backend", "mavlnk", TREE], "Did you mean 'mavlink'?"),
])
def test_backend_usage_errors(args, message):
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2 and message in r.output, r.output


def test_backend_sim_is_the_simulator_of_sim():
    a = CliRunner().invoke(main, [TREE, "--sim", "--scenario", "leak", "-q", "--json"])
    b = CliRunner().invoke(main, [TREE, "--backend", "sim", "--scenario", "leak", "-q", "--json"])
    da, db = (json.loads(r.output[r.output.index("{"):]) for r in (a, b))
    assert a.exit_code == b.exit_code == 4 and da["outcome"] == db["outcome"] == "aborted and surfaced"
    assert (da["ticks"], da["sim_time"]) == (db["ticks"], db["sim_time"])


def test_features_are_declared_and_an_old_backend_gets_what_it_has():
    from bt_interp.backends.base import NullBackend
    from bt_interp.backends.sim import Simulator
    sim = Simulator("nominal")
    assert features_of(sim) == sim.features <= BACKEND_FEATURES and "mission_hook" in sim.features
    assert features_of(NullBackend()) == frozenset() and features_of(None) == frozenset()

    class Old:                                   # written before `features`: summary and close only
        def summary(self):
            return {}

        def close(self):
            pass
    assert features_of(Old()) == {"summary", "close"}


def test_a_backend_entry_point_that_does_not_load_is_a_clear_error(tmp_path):
    site = tmp_path / "site"
    info = site / "broken-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[bt_interp.backends]\nbroken = no_such_module_xyz:create\n")
    (tmp_path / "t.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>')
    r = btrun(tmp_path, "t.xml", "--backend", "broken")
    assert r.returncode == 2, r.stderr
    assert "backend 'broken' (no_such_module_xyz:create) does not load: ModuleNotFoundError" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_backend_whose_factory_raises_is_its_error(acme):
    (acme / "site" / "acme_backend.py").write_text(BACKEND + "\n\ndef create(options):\n    return {}['no link']\n")
    r = btrun(acme, "dive.xml", "--backend", "acme", "--plugin", "nodes.py")
    assert r.returncode == 2, r.stderr
    assert "backend 'acme' failed while starting: KeyError: 'no link'" in r.stderr and "Traceback" not in r.stderr
    assert "acme_backend.py:" in r.stderr                 # located in the backend's code


def test_the_runner_and_the_cli_name_no_backend():
    runner = (REPO / "bt_interp" / "run" / "runner.py").read_text()
    for word in ("mavlink", "Mavlink", "Simulator", "backends.sim", "load_scenario"):
        assert word not in runner, word
    cli = (REPO / "bt_interp" / "cli.py").read_text()
    for text in ('backend == "mavlink"', 'backend != "mavlink"', 'Choice(["sim", "mavlink"])'):
        assert text not in cli, text
