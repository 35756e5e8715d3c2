"""What the whole suite runs by default, and what CI runs in its second step.

`pytest -n 3` (README, `.ci/run`'s first step: three workers on two cores, the third using the time
the others wait on real-time tests, sockets and child processes) runs every test but those marked `slow` (long
fuzzing, soak and exhaustive differential runs) or `install` (a wheel built and installed into
fresh venvs, pre-commit included): CI runs those in its second step,
`pytest -n 2 --dist loadgroup -m "slow or install"` (the install tests share one worker, so the
wheel is built once).  The deselection applies only to a run of the whole suite with no `-m`:
`pytest tests/test_install.py`, `pytest -k fuzz tests/test_fuzz.py` or any `-m` expression run
exactly what they name.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile

import pytest

#: marks left out of a plain run of the whole suite (CI's second step runs them)
SECOND_STEP = ("slow", "install")

#: the long runs, marked `slow` here in one table (not in each file): (test file, test name
#: prefix, why).  A parametrised test listed with a number keeps its first N cases in the first
#: step (a sample of every kind) and moves the rest to the second.
SLOW: list[tuple[str, str, int, str]] = [
    ("test_fuzz.py", "test_fuzz_", 0, "hypothesis fuzzing of every reader (the kept corpus is replayed in the first step)"),
    ("test_diff_btcpp.py", "test_random_tree", 100, "random trees ticked in BT.CPP and bt_interp: 100 of 400 first"),
    ("test_groot_diff.py", "test_random_tree_protocol_and_btlog", 10,
     "random trees served to a Groot2 client and logged, by BT.CPP and bt_interp: 10 of 40 first"),
    ("test_groot_diff.py", "test_random_scripted_tree_protocol_and_btlog", 10, "the same, scripted trees: 10 of 40 first"),
    ("test_groot_diff.py", "test_replace_hook_substitutes_as_btcpp", 12, "REPLACE hooks against BT.CPP: 12 of 40 first"),
    ("test_verify_spin.py", "test_spin_agrees", 0, "btrun verify's graphs model-checked again by SPIN (minutes)"),
    ("test_fastpath_equivalence.py", "test_the_random_trees_cover_the_shapes", 0,
     "the full seed sets of every random-tree generator loaded and counted (the full equivalence runs' premise)"),
    ("test_verify_mutants.py", "test_unsafe_mutant_is_found[abort-ends", 0,
     "the abort-ends mutant's graph is the largest (a minute)"),
    ("test_verify_mutants.py", "test_unsafe_mutant_is_found", 6, "each mutant is a whole verify: 6 kinds of 16 first"),
    ("test_ardusub_sitl.py", "test_", 0, "flies ArduSub SITL in real time (a minute each)"),
    ("test_mavlink_e2e.py", "test_nominal_mission_finalises_over_mavlink", 0,
     "the whole nominal mission over MAVLink and again in the simulator"),
    ("test_mavlink_e2e.py", "test_leak_aborts_drops_the_weight_and_surfaces_over_mavlink[udp]", 0,
     "UDP flies at 40x (no back-pressure): 20 s"),
    ("test_mavlink_e2e.py", "test_lost_link_fires_the_vehicle_failsafe", 0, "a link loss long enough for the failsafe"),
    ("test_typing.py", "test_", 0, "mypy over the package (minutes of CPU)"),
    ("test_groot.py", "test_log_export_and_replay_agree_with_the_trace", 0,
     "the whole mission logged, exported to every format and replayed"),
    ("test_docs.py", "test_shell_block[docs/groot2.md:11]", 0, "a whole mission with a Groot2 publisher and its log"),
    ("test_untrusted_input.py", "test_long_one_line_files_are_linear", 0, "times readers on megabyte lines"),
    # whole campaigns of the paper's mission (each fault and condition also has its own test in the first step)
    ("test_at_sea.py", "test_the_at_sea_campaign_passes_on_the_papers_tree", 0, "the at_sea.yaml campaign, both trees"),
    ("test_campaign_safety.py", "test_the_papers_tree_passes_every_fault_of_faults_yaml", 0,
     "the faults.yaml campaign (56 whole missions)"),
    ("test_newcomer.py", "test_faults_yaml_header_says_what_the_fragile_tree_fails", 0,
     "the faults.yaml campaign on the fragile tree"),
]


@pytest.fixture(params=["sample", "full"])
def depth(request: pytest.FixtureRequest) -> str:
    """A sampling test (random trees, mutants, hypothesis examples) that takes this fixture runs
    twice: "sample" (a fixed share of its cases, in the first step) and "full" (all of them,
    marked slow: CI's second step).  `pytest -m slow -k full` runs the full sizes only."""
    return str(request.param)


def _slow(item: pytest.Item) -> bool:
    if getattr(getattr(item, "callspec", None), "params", {}).get("depth") == "full":
        return True
    name = item.name
    for file, prefix, keep, _ in SLOW:
        if item.path.name != file or not name.startswith(prefix):
            continue
        if file == "test_fuzz.py" and name.startswith("test_fuzz_corpus"):
            return False
        if keep and "[" in name:
            index = getattr(getattr(item, "callspec", None), "indices", {})
            if index and max(index.values()) < keep:
                return False
        return True
    return False


def pytest_itemcollected(item: pytest.Item) -> None:
    if _slow(item):
        item.add_marker(pytest.mark.slow)


def _whole_suite(config: pytest.Config) -> bool:
    """No paths or node ids given: pytest runs `testpaths`."""
    source = getattr(config, "args_source", None)
    if source is not None:
        return source == pytest.Config.ArgsSource.TESTPATHS
    return not config.invocation_params.args or all(a.startswith("-") for a in config.invocation_params.args)


def _defaults_apply(config: pytest.Config) -> bool:
    return not config.getoption("markexpr") and not config.getoption("keyword") and _whole_suite(config)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if not _defaults_apply(config):
        return
    keep, later = [], []
    for item in items:
        (later if any(item.get_closest_marker(m) for m in SECOND_STEP) else keep).append(item)
    if later:
        config.hook.pytest_deselected(items=later)
        items[:] = keep


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter, config: pytest.Config) -> None:
    if _defaults_apply(config):  # (the controller of `-n 3` collects nothing itself: said always)
        terminalreporter.write_line("tests marked slow or install are left for CI's second step: "
                                    "pytest -n 2 --dist loadgroup -m 'slow or install'")



_SESSION_FOLDERS: list[str] = []


def pytest_configure(config: pytest.Config) -> None:
    """One bytecode cache for the session, outside the checkout.  Where PYTHONDONTWRITEBYTECODE is
    set (this machine sets it), every `btrun` the tests start compiled bt_interp from source again,
    0.2 s of CPU a process, hundreds of processes a run: here the session's processes (the xdist
    workers and every `btrun` they start inherit the environment) share a private cache in a fresh
    temporary folder (`PYTHONPYCACHEPREFIX`), removed at the end; nothing is written into the tree.
    A test that starts a child under a file-size limit gives it PYTHONDONTWRITEBYTECODE: CPython
    would write a .pyc cut at the limit into this shared cache (test_log_write_failures)."""
    import signal
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        # started in the background of a shell (`cmd &`): SIGINT ignored, which every child would
        # inherit, and the Ctrl-C tests need it heard: the children start with the default again
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if hasattr(config, "workerinput"):
        return
    if not os.environ.get("BT_INTERP_CODE_CACHE"):
        # the fast path's on-disk cache of compiled code (bt_interp.nodes.composite): the session's
        # own, not the user's ~/.cache (tests/test_fastpath_codecache.py sets its own per test)
        cache = tempfile.mkdtemp(prefix="bt_interp-codecache-")
        _SESSION_FOLDERS.append(cache)
        os.environ["BT_INTERP_CODE_CACHE"] = cache
    if not os.environ.get("PYTHONDONTWRITEBYTECODE") or os.environ.get("PYTHONPYCACHEPREFIX"):
        return
    prefix = tempfile.mkdtemp(prefix="bt_interp-pycache-")
    _SESSION_FOLDERS.append(prefix)
    del os.environ["PYTHONDONTWRITEBYTECODE"]
    os.environ["PYTHONPYCACHEPREFIX"] = prefix
    sys.pycache_prefix = prefix
    sys.dont_write_bytecode = False


def pytest_unconfigure(config: pytest.Config) -> None:
    for prefix in _SESSION_FOLDERS:
        shutil.rmtree(prefix, ignore_errors=True)
