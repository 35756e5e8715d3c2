"""What the whole suite runs by default, and what CI runs in its second step.

`pytest -n 2` (README, `.ci/run`'s first step) runs every test but those marked `slow` (long
fuzzing, soak and exhaustive differential runs) or `install` (a wheel built and installed into
fresh venvs, pre-commit included): CI runs those in its second step,
`pytest -n 2 --dist loadgroup -m "slow or install"` (the install tests share one worker, so the
wheel is built once).  The deselection applies only to a run of the whole suite with no `-m`:
`pytest tests/test_install.py`, `pytest -k fuzz tests/test_fuzz.py` or any `-m` expression run
exactly what they name.
"""

from __future__ import annotations

import pytest

#: marks left out of a plain run of the whole suite (CI's second step runs them)
SECOND_STEP = ("slow", "install")

#: the long runs, marked `slow` here in one table (not in each file): (test file, test name
#: prefix, why).  A parametrised test listed with a number keeps its first N cases in the first
#: step (a sample of every kind) and moves the rest to the second.
SLOW: list[tuple[str, str, int, str]] = [
    ("test_fuzz.py", "test_fuzz_", 0, "hypothesis fuzzing of every reader (the kept corpus is replayed in the first step)"),
    ("test_diff_btcpp.py", "test_random_tree", 100, "random trees ticked in BT.CPP and bt_interp: 100 of 400 first"),
    ("test_verify_spin.py", "test_spin_agrees", 0, "btrun verify's graphs model-checked again by SPIN (minutes)"),
]


def _slow(item: pytest.Item) -> bool:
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
    if _defaults_apply(config):  # (the controller of `-n 2` collects nothing itself: said always)
        terminalreporter.write_line("tests marked slow or install are left for CI's second step: "
                                    "pytest -n 2 --dist loadgroup -m 'slow or install'")
