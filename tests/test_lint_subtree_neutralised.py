"""S109 through SubTrees (issue 25): a safety check inside a SubTree whose result its caller neutralises
(ForceSuccess around the SubTree, `_skipIf`/`_successIf="true"` on the SubTree node, an Inverter over a
ForceFailure, a SubTree of a SubTree) is S109 as the same check written inline is, also when the
SubTree is used live at another place: each call site is its own copy of the SubTree's checks."""

from __future__ import annotations

import pytest

from test_lint import lint, run, tree

CHECKS = '  <BehaviorTree ID="Checks"><NoLeaks/></BehaviorTree>\n'
#: a SubTree whose check guards an action of its own: neutralising the SubTree's result leaves it a check
GUARD = '  <BehaviorTree ID="Guard"><ReactiveSequence><NoLeaks/><Survey/></ReactiveSequence></BehaviorTree>\n'
LIVE = '<ReactiveSequence><SubTree ID="Checks"/><Survey/></ReactiveSequence>'
TAIL = "[S109 safety-check-neutralised]"


def s109(text):
    return [(d.loc.line, d.loc.col, d.message) for d in lint(text) if d.code == "S109"]


def at(text: str, token: str, nth: int = 0) -> tuple[int, int]:
    """(line, col) of the `nth` occurrence of `token` in `text` (1-based, as diagnostics say)."""
    lines = text.splitlines()
    for no, line in enumerate(lines, 1):
        i = -1
        while True:
            i = line.find(token, i + 1)
            if i < 0:
                break
            if nth == 0:
                return no, i + 1
            nth -= 1
    raise AssertionError(token)


#: (the neutralised call site, what S109 says, the token it points at)
CASES = {
    "ForceSuccess": ('<ForceSuccess><SubTree ID="Checks"/></ForceSuccess>',
                     "ForceSuccess above it decides the result", "<ForceSuccess"),
    "_skipIf": ('<SubTree ID="Checks" _skipIf="true"/>',
                "_skipIf=\"true\" on SubTree 'Checks' is always true: it is skipped", 'true"/>'),
    "_successIf": ('<SubTree ID="Checks" _successIf="true"/>',
                   "_successIf=\"true\" on SubTree 'Checks' is always true: it succeeds without being ticked",
                   'true"/>'),
    "Inverter-ForceFailure": ('<Inverter><ForceFailure><SubTree ID="Checks"/></ForceFailure></Inverter>',
                              "ForceFailure above it decides the result", "<ForceFailure"),
    "ForceSuccess-Inverter-pair": ('<ForceSuccess><Inverter><Inverter><SubTree ID="Checks"/></Inverter></Inverter>'
                                   "</ForceSuccess>", "ForceSuccess above it decides the result", "<ForceSuccess"),
}


@pytest.mark.parametrize("how", sorted(CASES))
def test_a_subtree_neutralised_by_its_caller_is_s109_as_inline(how):
    site, why, token = CASES[how]
    text = tree(f"<ReactiveSequence>{site}<Survey/></ReactiveSequence>", CHECKS)
    assert s109(text) == [(*at(text, token), f"safety check NoLeaks can never stop anything: {why} {TAIL}")]


@pytest.mark.parametrize("how", sorted(CASES))
def test_used_live_elsewhere_the_neutralised_call_site_is_still_s109(how):
    """Was clean: the check was one node, and its live use elsewhere counted for both call sites."""
    site, why, token = CASES[how]
    text = tree(f"<Sequence>{LIVE}<ReactiveSequence>{site}<Survey/></ReactiveSequence></Sequence>", CHECKS)
    assert s109(text) == [(*at(text, token), f"safety check NoLeaks can never stop anything: {why} {TAIL}")]
    d104 = [d for d in lint(text) if d.code == "S104"]
    assert [(d.loc.line, d.loc.col) for d in d104] == [at(text, "<Survey/>", 1)]    # the second survey only


def test_the_inline_equivalent_says_the_same():
    text = tree("<Sequence><ReactiveSequence><NoLeaks/><Survey/></ReactiveSequence>"
                "<ReactiveSequence><ForceSuccess><NoLeaks/></ForceSuccess><Survey/></ReactiveSequence></Sequence>")
    assert s109(text) == [(*at(text, "<ForceSuccess"),
                           f"safety check NoLeaks can never stop anything: ForceSuccess above it decides the result "
                           f"{TAIL}")]


def test_a_subtree_of_a_subtree_neutralised_inside_the_outer_one():
    outer = '  <BehaviorTree ID="Outer"><ForceSuccess><SubTree ID="Checks"/></ForceSuccess></BehaviorTree>\n'
    text = tree(f'<Sequence>{LIVE}<ReactiveSequence><SubTree ID="Outer"/><Survey/></ReactiveSequence></Sequence>',
                CHECKS + outer)
    assert s109(text) == [(*at(text, "<ForceSuccess"),
                           f"safety check NoLeaks can never stop anything: ForceSuccess above it decides the result "
                           f"{TAIL}")]


@pytest.mark.parametrize("body,extra", [
    (f"<Sequence>{LIVE}{LIVE}</Sequence>", CHECKS),                                     # live at both places
    ('<ForceSuccess><SubTree ID="Guard"/></ForceSuccess>', GUARD),                        # it guards its own action
    ('<Sequence><SubTree ID="Guard"/><ForceSuccess><SubTree ID="Guard"/></ForceSuccess></Sequence>', GUARD),
    ('<ReactiveSequence><Inverter><Inverter><SubTree ID="Checks"/></Inverter></Inverter><Survey/></ReactiveSequence>',
     CHECKS),                                                                            # a pair passes it through
])
def test_a_subtree_check_that_can_still_fail_is_no_s109(body, extra):
    assert s109(tree(body, extra)) == []


def test_through_the_cli(tmp_path):
    f = tmp_path / "t.xml"
    live = LIVE.replace("Survey", "GoToSurface")
    f.write_text(tree(f'<Sequence>{live}<ReactiveSequence><SubTree ID="Checks" _successIf="true"/><GoToSurface/>'
                      "</ReactiveSequence></Sequence>", CHECKS), encoding="utf-8")
    r = run("--safety", str(f))
    assert r.exit_code == 1, r.output
    line, col = at(f.read_text(), 'true"/><GoToSurface')
    assert (f"{f}:{line}:{col}: error: safety check NoLeaks can never stop anything: _successIf=\"true\" on "
            f"SubTree 'Checks' is always true: it succeeds without being ticked {TAIL}") in r.output, r.output
