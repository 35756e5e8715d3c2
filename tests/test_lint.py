"""Safety lints (bt_interp/loading/lint.py, `btrun validate --safety`): every rule has a tree that
triggers it (positive) and a near-identical one that does not (negative); the shipped trees."""

from __future__ import annotations

import json
from pathlib import Path
import textwrap

import pytest
from click.testing import CliRunner

from bt_interp import Registry, formats
from bt_interp.cli import main
from bt_interp.loading.lint import RULES, lint_document
from bt_interp.nodes.ports import Output


def registry() -> Registry:
    reg = Registry()

    @reg.condition("NoLeaks", safety=True)
    def no_leaks(vehicle) -> bool:
        return not vehicle.leak
    no_leaks.readings = ("leak",)  # what S110 reads: the backend must supply the leak reading

    @reg.condition("DepthOkay", safety=True)
    def depth_okay(vehicle) -> bool:
        return True

    @reg.condition("MissionNotAborted", safety=True)
    def not_aborted(blackboard) -> bool:
        return not blackboard.get("@mission_aborted", False)

    @reg.condition("AtGoal")
    def at_goal() -> bool:
        return False

    @reg.action("Survey")
    def survey():
        yield

    @reg.action("Transit")
    def transit():
        yield

    @reg.action("SetMissionAbort")
    def set_abort(blackboard) -> bool:
        blackboard["@mission_aborted"] = True
        return True

    @reg.action("Surface")
    def surface():
        yield

    @reg.action("Log")
    def log(message: str = "") -> bool:
        return True

    @reg.action("ReadGoal")
    def read_goal(goal: str = "") -> bool:
        return True

    @reg.action("FindGoal")
    def find_goal(goal: Output[str] = "{goal}") -> bool:
        return True

    return reg


def tree(body: str, extra: str = "") -> str:
    return (f'<root BTCPP_format="4" main_tree_to_execute="Main">\n'
            f'  <BehaviorTree ID="Main">\n{textwrap.indent(textwrap.dedent(body).strip(), "    ")}\n'
            f'  </BehaviorTree>\n{extra}</root>\n')


def lint(text: str, **kw):
    doc = formats.parse(text, path="t.xml", format="xml")
    return lint_document(doc, registry(), **kw)


def codes(text: str, **kw) -> list[str]:
    return [d.code for d in lint(text, **kw)]


GUARDED = """
<ReactiveSequence>
  <NoLeaks/>
  <Survey/>
</ReactiveSequence>"""

CASES = {
    "S101": (
        """<Sequence>
             <NoLeaks/>
             <Survey/>
           </Sequence>""",
        """<ReactiveSequence>
             <NoLeaks/>
             <Survey/>
           </ReactiveSequence>"""),
    "S102": (
        """<ReactiveSequence>
             <ReactiveFallback><AtGoal/><Survey/></ReactiveFallback>
             <NoLeaks/>
           </ReactiveSequence>""",
        """<ReactiveSequence>
             <NoLeaks/>
             <ReactiveFallback><AtGoal/><Survey/></ReactiveFallback>
           </ReactiveSequence>"""),
    "S103": (
        """<ReactiveFallback>
             <NoLeaks/>
             <Sequence><SetMissionAbort/><Surface/></Sequence>
           </ReactiveFallback>""",
        """<ReactiveFallback>
             <ReactiveSequence><MissionNotAborted/><NoLeaks/></ReactiveSequence>
             <Sequence><SetMissionAbort/><Surface/></Sequence>
           </ReactiveFallback>"""),
    "S104": (
        """<Survey/>""",
        """<Timeout msec="1000"><Survey/></Timeout>"""),
    "S105": (
        """<ReactiveSequence>
             <NoLeaks/>
             <Fallback><AlwaysSuccess/><Survey/></Fallback>
           </ReactiveSequence>""",
        """<ReactiveSequence>
             <NoLeaks/>
             <Fallback><AlwaysFailure/><Survey/></Fallback>
           </ReactiveSequence>"""),
    "S106": (
        """<ReactiveSequence>
             <NoLeaks/>
             <FindGoal goal="{goal}"/>
             <ReadGoal goal="{gaol}"/>
           </ReactiveSequence>""",
        """<ReactiveSequence>
             <NoLeaks/>
             <FindGoal goal="{goal}"/>
             <ReadGoal goal="{goal}"/>
           </ReactiveSequence>"""),
    "S107": (
        """<ReactiveSequence>
             <NoLeaks/>
             <FindGoal goal="{goal}"/>
           </ReactiveSequence>""",
        """<ReactiveSequence>
             <NoLeaks/>
             <FindGoal goal="{goal}"/>
             <ReadGoal goal="{goal}"/>
           </ReactiveSequence>"""),
    "S108": (
        """<ReactiveSequence>
             <NoLeaks/>
             <Transit/>
             <Survey/>
           </ReactiveSequence>""",
        """<ReactiveSequence>
             <NoLeaks/>
             <ReactiveFallback><AtGoal/><Transit/></ReactiveFallback>
             <Survey/>
           </ReactiveSequence>"""),
    "S109": (
        """<ReactiveSequence>
             <ForceSuccess><NoLeaks/></ForceSuccess>
             <Survey/>
           </ReactiveSequence>""",
        """<ReactiveSequence>
             <NoLeaks/>
             <Survey/>
           </ReactiveSequence>"""),
    "S110": (
        """<ReactiveSequence>
             <NoLeaks/>
             <Survey/>
           </ReactiveSequence>""",
        """<ReactiveSequence>
             <NoLeaks/>
             <Survey/>
           </ReactiveSequence>"""),
}
#: the lint's arguments for a case (positive, negative): S110 needs a backend's capabilities
CASE_KW = {"S110": ({"capabilities": frozenset({"depth"}), "backend": "mavlink"},
                    {"capabilities": frozenset({"depth", "leak"}), "backend": "mavlink"})}


def test_every_rule_has_a_case():
    assert set(CASES) == set(RULES)


@pytest.mark.parametrize("code", sorted(CASES))
def test_positive_tree_triggers_the_rule(code):
    ds = [d for d in lint(tree(CASES[code][0]), **CASE_KW.get(code, ({}, {}))[0]) if d.code == code]
    assert ds, code
    d = ds[0]
    assert d.severity == RULES[code].severity
    assert f"[{code} {RULES[code].name}]" in d.message
    assert d.loc is not None and d.loc.file == "t.xml" and d.loc.line >= 3 and d.hint


@pytest.mark.parametrize("code", sorted(CASES))
def test_negative_tree_is_clean_of_the_rule(code):
    assert code not in codes(tree(CASES[code][1]), **CASE_KW.get(code, ({}, {}))[1])


def test_unmonitored_check_names_the_reading_and_the_backend():
    (d,) = [d for d in lint(tree(CASES["S110"][0]), **CASE_KW["S110"][0]) if d.code == "S110"]
    assert d.message.startswith("safety check NoLeaks needs the reading(s) leak, which the mavlink backend "
                                "cannot supply")
    assert (d.loc.file, d.loc.line, d.loc.col) == ("t.xml", 4, 18)   # the <NoLeaks/> element
    assert "S110" not in codes(tree(CASES["S110"][0]))     # no backend named: nothing to judge


def test_messages_and_locations():
    (d,) = [d for d in lint(tree(CASES["S101"][0])) if d.code == "S101"]
    assert d.message == ("Sequence does not re-check the safety check(s) NoLeaks in NoLeaks while Survey runs "
                         "[S101 safety-not-reactive]")
    assert (d.loc.line, d.loc.col) == (3, 5)
    assert "use ReactiveSequence" in d.hint
    (d,) = [d for d in lint(tree(CASES["S106"][0])) if d.code == "S106"]
    assert d.message.startswith("blackboard key 'gaol' is read by ReadGoal but written nowhere")
    assert d.hint == "did you mean 'goal'?"
    (d,) = [d for d in lint(tree(CASES["S105"][0])) if d.code == "S105"]
    assert d.message.startswith("Survey can never be ticked: AlwaysSuccess always succeeds before it in Fallback")
    (d,) = [d for d in lint(tree(CASES["S103"][0])) if d.code == "S103"]
    assert "MissionNotAborted" in d.hint and (d.loc.line, d.loc.col) == (5, 28)


def test_s101_covers_if_then_else_not_a_fallbacks_response():
    (d,) = [d for d in lint(tree("<IfThenElse><NoLeaks/><Survey/><Surface/></IfThenElse>")) if d.code == "S101"]
    assert "use WhileDoElse" in d.hint
    assert "S101" not in codes(tree("<WhileDoElse><NoLeaks/><Survey/><Surface/></WhileDoElse>"))
    assert "S101" not in codes(tree("<Fallback><NoLeaks/><Surface/></Fallback>"))


def test_a_safety_check_through_a_subtree_and_the_palette_attribute():
    text = tree("""<Sequence>
                     <SubTree ID="Checks"/>
                     <Survey/>
                   </Sequence>""",
                """  <BehaviorTree ID="Checks"><PumpOkay/></BehaviorTree>
  <TreeNodesModel><Condition ID="PumpOkay" safety="true"/></TreeNodesModel>
""")
    ds = [d for d in lint(text) if d.code == "S101"]
    assert len(ds) == 1 and "PumpOkay in SubTree 'Checks' while Survey runs" in ds[0].message
    # without the declaration PumpOkay is an ordinary condition
    assert "S101" not in codes(text.replace(' safety="true"', ""))


def test_subtree_remapping_connects_keys_and_isolates_scopes():
    sub = """  <BehaviorTree ID="Find"><FindGoal goal="{target}"/></BehaviorTree>
"""
    remapped = tree("""<ReactiveSequence>
                         <NoLeaks/>
                         <SubTree ID="Find" target="{goal}"/>
                         <ReadGoal goal="{goal}"/>
                       </ReactiveSequence>""", sub)
    assert [c for c in codes(remapped) if c in ("S106", "S107")] == []
    isolated = remapped.replace(' target="{goal}"', "")
    got = sorted(c for c in codes(isolated) if c in ("S106", "S107"))
    assert got == ["S106", "S107"]   # parent's goal never written; the subtree's target never read
    auto = isolated.replace('<SubTree ID="Find"/>', '<SubTree ID="Find" _autoremap="true"/>').replace(
        '{target}', '{goal}')
    assert [c for c in codes(auto) if c in ("S106", "S107")] == []


def test_a_port_of_unknown_direction_is_neither_reported():
    text = tree("""<ReactiveSequence>
                     <NoLeaks/>
                     <RecColor color="{color}"/>
                   </ReactiveSequence>""")
    assert [c for c in codes(text) if c in ("S106", "S107")] == []
    declared = text.replace("</root>", '<TreeNodesModel><Action ID="RecColor"><input_port name="color"/>'
                            "</Action></TreeNodesModel></root>")
    assert "S106" in codes(declared)


def test_script_reads_and_writes_count():
    text = tree("""<ReactiveSequence>
                     <NoLeaks/>
                     <Script code="count := 0; label := 'a := b'"/>
                     <ReadGoal goal="{label}" _skipIf="count &gt; 3"/>
                   </ReactiveSequence>""")
    assert [c for c in codes(text) if c in ("S106", "S107")] == []
    unread = text.replace(' _skipIf="count &gt; 3"', "")
    ds = [d for d in lint(unread) if d.code == "S107"]
    assert [d.message.split("'")[1] for d in ds] == ["count"]     # nothing in the string literal counts


def test_keys_seeded_by_the_backend_count_as_written():
    text = tree(CASES["S106"][0].replace("{gaol}", "{max_depth}"))
    assert "S106" in codes(text)
    assert "S106" not in codes(text, known_keys=("max_depth",))


def test_disable_per_node_and_by_config():
    text = tree(CASES["S104"][0].replace("<Survey/>", '<Survey _lint="off:S104"/>'))
    assert "S104" not in codes(text)
    # on an ancestor: everything under it
    text = tree('<Sequence _lint="off:S101,S104"><NoLeaks/><Survey/></Sequence>')
    assert codes(text) == []
    assert "S104" in codes(tree('<Sequence _lint="off:S101"><NoLeaks/><Survey/></Sequence>'))
    assert "S104" not in codes(tree(CASES["S104"][0]), disabled=("S104",))


# ---- a check that cannot fail is no check (issue 25) -----------------------------------------
CHECKS_SUB = '  <BehaviorTree ID="Checks"><NoLeaks/></BehaviorTree>\n'
#: (how the check is neutralised, the S109 message's reason, (line, col) of the S109 in tree())
NEUTRALISED = {
    "ForceSuccess": ("<ForceSuccess><NoLeaks/></ForceSuccess>", "ForceSuccess above it decides the result", (3, 23)),
    "_skipIf": ('<NoLeaks _skipIf="true"/>', '_skipIf="true" on NoLeaks is always true: it is skipped', (3, 41)),
    "_successIf": ('<NoLeaks _successIf="true"/>',
                   '_successIf="true" on NoLeaks is always true: it succeeds without being ticked', (3, 44)),
    "_successIf-expression": ('<NoLeaks _successIf="1 == 1 &amp;&amp; !false"/>',
                              '_successIf="1 == 1 && !false" on NoLeaks is always true: it succeeds without '
                              'being ticked', (3, 44)),
    "_skipIf-arithmetic": ('<NoLeaks _skipIf="2 &gt; 1"/>', '_skipIf="2 > 1" on NoLeaks is always true: it is skipped',
                           (3, 41)),
    "_while": ('<NoLeaks _while="false"/>', '_while="false" on NoLeaks is always false: it is skipped', (3, 40)),
    "_while-zero": ('<NoLeaks _while="0"/>', '_while="0" on NoLeaks is always false: it is skipped', (3, 40)),
    "Inverter-ForceFailure": ("<Inverter><ForceFailure><NoLeaks/></ForceFailure></Inverter>",
                              "ForceFailure above it decides the result", (3, 33)),
    "ForceSuccess-Inverter-pair": ("<ForceSuccess><Inverter><Inverter><NoLeaks/></Inverter></Inverter></ForceSuccess>",
                                   "ForceSuccess above it decides the result", (3, 23)),
    "RunOnce": ("<RunOnce><NoLeaks/></RunOnce>", "RunOnce above it ticks it once only", (3, 23)),
    "Retry-forever": ('<RetryUntilSuccessful num_attempts="-1"><NoLeaks/></RetryUntilSuccessful>',
                      'RetryUntilSuccessful num_attempts="-1" above it retries it until it succeeds', (3, 59)),
    "Precondition-false": ('<Precondition if="false" else="SUCCESS"><NoLeaks/></Precondition>',
                           'Precondition if="false" above it is always false: it is never ticked', (3, 41)),
    "SubTree-_skipIf": ('<SubTree ID="Checks" _skipIf="true"/>',
                        "_skipIf=\"true\" on SubTree 'Checks' is always true: it is skipped", (3, 53)),
    "SubTree-_successIf": ('<SubTree ID="Checks" _successIf="true" _autoremap="true"/>',
                           "_successIf=\"true\" on SubTree 'Checks' is always true: it succeeds without being ticked",
                           (3, 56)),
    "Fallback-AlwaysSuccess": ("<Fallback><NoLeaks/><AlwaysSuccess/></Fallback>", None, None),
    # (these two get S104; the fallback itself still "uses" the check as a guard of its response)
    "Fallback-ScriptCondition-true": ('<Fallback><NoLeaks/><ScriptCondition code="1 == 1"/></Fallback>', None, None),
}


@pytest.mark.parametrize("how", sorted(NEUTRALISED))
def test_a_neutralised_check_is_no_check(how):
    """`<ForceSuccess><NoLeaks/></ForceSuccess>`, `_skipIf="true"`, `_successIf="true"` on the check
    came out clean where the same tree without the check gets S104."""
    wrapped, reason, where = NEUTRALISED[how]
    text = tree(f"<ReactiveSequence>{wrapped}<Survey/></ReactiveSequence>", CHECKS_SUB)
    without = tree("<ReactiveSequence><AlwaysSuccess/><Survey/></ReactiveSequence>", CHECKS_SUB)
    ds = lint(text)
    assert [d.code for d in ds if d.code == "S104"] == [d.code for d in lint(without) if d.code == "S104"] == ["S104"]
    s109 = [d for d in ds if d.code == "S109"]
    if reason is None:
        return
    (d,) = s109
    assert d.message == f"safety check NoLeaks can never stop anything: {reason} [S109 safety-check-neutralised]"
    assert (d.loc.line, d.loc.col) == where and d.severity == "error"


@pytest.mark.parametrize("live", [
    '<NoLeaks _successIf="done"/>',                          # depends on the blackboard
    '<NoLeaks _skipIf="false"/>', '<NoLeaks _while="true"/>', '<NoLeaks _failureIf="1 &gt; 2"/>',
    "<Inverter><Inverter><NoLeaks/></Inverter></Inverter>",   # an Inverter pair passes the result through
    "<Inverter><NoLeaks/></Inverter>",
    '<RetryUntilSuccessful num_attempts="3"><NoLeaks/></RetryUntilSuccessful>',
    '<Precondition if="true" else="FAILURE"><NoLeaks/></Precondition>',
    '<Timeout msec="100"><NoLeaks/></Timeout>',
    '<KeepRunningUntilFailure><NoLeaks/></KeepRunningUntilFailure>',
])
def test_a_check_that_can_still_fail_counts(live):
    codes_ = codes(tree(f"<ReactiveSequence>{live}<Survey/></ReactiveSequence>"))
    assert "S104" not in codes_ and "S109" not in codes_, codes_


def test_neutralised_checks_in_the_other_rules():
    # S101: a non-reactive Sequence whose only check is skipped re-checks nothing, and S104 says so
    assert sorted(set(codes(tree('<Sequence><NoLeaks _skipIf="true"/><Survey/></Sequence>')))) == ["S104", "S109"]
    # a ForceFailure check in a reactive fallback: the action always runs, never halted
    assert "S104" in codes(tree("<ReactiveFallback><ForceFailure><NoLeaks/></ForceFailure><Survey/></ReactiveFallback>"))
    # where ForceFailure only makes the rest unreachable, that is S105, not an unguarded action
    got = codes(tree("<ReactiveSequence><ForceFailure><NoLeaks/></ForceFailure><Survey/></ReactiveSequence>"))
    assert "S105" in got and "S104" not in got
    # S103: the abort fallback whose checks are all neutralised is not a latch question any more
    text = tree("""<ReactiveFallback>
                     <ForceSuccess><NoLeaks/></ForceSuccess>
                     <Sequence><SetMissionAbort/><Surface/></Sequence>
                   </ReactiveFallback>""")
    assert "S103" not in codes(text) and "S109" in codes(text)
    # a neutralised copy beside a live one: the live one counts, no S109 for a check that decides somewhere
    both = tree("<ReactiveSequence><NoLeaks/><ForceSuccess><DepthOkay/></ForceSuccess><Survey/></ReactiveSequence>")
    assert [d.message.split(":")[0] for d in lint(both) if d.code == "S109"] == [
        "safety check DepthOkay can never stop anything"]
    assert "S104" not in codes(both)
    # off per node
    assert "S109" not in codes(tree('<ReactiveSequence><ForceSuccess _lint="off:S109"><NoLeaks/></ForceSuccess>'
                                    '<Survey/></ReactiveSequence>'))


def test_neutralised_check_through_the_cli(tmp_path):
    f = tmp_path / "t.xml"
    f.write_text(tree('<ReactiveSequence><NoLeaks _successIf="true"/><GoToSurface/></ReactiveSequence>'),
                 encoding="utf-8")
    r = run("--safety", str(f))
    assert r.exit_code == 1, r.output
    assert f"{f}:3:44: error: safety check NoLeaks can never stop anything: _successIf=\"true\" on NoLeaks " \
           "is always true: it succeeds without being ticked [S109 safety-check-neutralised]" in r.output
    assert f"{f}:3:51: error: long-running action GoToSurface has no Timeout ancestor" in r.output
    f.write_text(tree('<ReactiveSequence><NoLeaks/><GoToSurface/></ReactiveSequence>'), encoding="utf-8")
    assert run("--safety", str(f)).exit_code == 0


# ---- the shipped trees, through the CLI ------------------------------------------------------
def run(*args):
    return CliRunner().invoke(main, ["validate", "--no-default-plugins", "--plugin", "plugins/auv.py", *args])


@pytest.mark.parametrize("path", ["trees/auv_mission.xml", "trees/auv_mission.yaml", "trees/general_mission.xml",
                                  "trees/general_mission.yaml"])
def test_the_papers_trees_are_clean(path):
    r = run("--safety", path)
    assert r.exit_code == 0, r.output
    assert r.output.strip() == "1 file(s) checked: 1 clean, 0 error(s), 0 warning(s)"


@pytest.mark.parametrize("path", ["trees/fragile_mission.xml", "trees/fragile_mission.yaml"])
def test_the_fragile_tree_reports_the_rules_its_campaign_failures_come_from(path):
    r = run("--safety", "--format", "json", path)
    assert r.exit_code == 1
    ds = json.loads(r.output)["files"][path]
    s101 = [d for d in ds if d["code"] == "S101"]
    assert len(s101) == 1 and s101[0]["file"] == path and "NoLeaks" in s101[0]["message"]
    unguarded = {d["message"].split()[2] for d in ds if d["code"] == "S104"}
    # the survey leg (a leak there goes unnoticed) and the waits (a stuck propeller times out)
    assert {"GoToTargetWaypoint", "WaitForContinue", "KeepDistance"} <= unguarded
    assert {d["code"] for d in ds} == {"S101", "S104"}


def test_without_safety_the_fragile_tree_validates_and_github_format():
    assert run("trees/fragile_mission.xml").exit_code == 0
    r = run("--safety", "--format", "github", "trees/fragile_mission.xml")
    lines = r.output.splitlines()
    assert r.exit_code == 1
    assert "::error file=trees/fragile_mission.xml,line=13,col=5::Sequence does not re-check" in r.output
    assert all(line.startswith("::error ") for line in lines[:-1])
    assert lines[-1].startswith("::notice title=btrun validate::1 file(s) checked: 0 clean, ")


def test_cli_disable_option():
    r = run("--safety", "--lint-disable", "S104", "--lint-disable", "S101", "trees/fragile_mission.xml")
    assert r.exit_code == 0, r.output


def test_registry_declaration_and_marked_plugins(tmp_path):
    p = tmp_path / "nodes.py"
    p.write_text("import bt_interp\n\n@bt_interp.condition('HullOkay', safety=True)\ndef hull_okay() -> bool:\n"
                 "    return True\n\n@bt_interp.condition('Plain')\ndef plain() -> bool:\n    return True\n")
    reg = Registry()
    reg.load_plugin(str(p))
    assert reg["HullOkay"].safety is True and reg["Plain"].safety is False
    import plugins.auv as auv
    reg2 = Registry()
    reg2.load_plugin("plugins/auv.py")
    assert {nt.id for nt in reg2 if nt.safety} == set(auv.SAFETY_CHECKS)


CORPUS = sorted((Path(__file__).resolve().parents[2] / "shared" / "corpus" / "btcpp").glob("*.xml"))


@pytest.mark.skipif(not CORPUS, reason="shared corpus not found")
def test_the_lints_run_over_the_real_corpus_and_locate_everything():
    from bt_interp.core.errors import LoadError
    from bt_interp.run.runner import make_registry
    reg = make_registry((), True)
    linted = 0
    for path in CORPUS:
        try:
            doc = formats.load_file(str(path))
        except LoadError:
            continue
        linted += 1
        for d in lint_document(doc, reg):
            assert d.code in RULES and d.loc is not None and d.loc.line > 0 and d.hint, (path, d)
    assert linted > 40


def test_sarif_carries_the_lint_rules():
    r = run("--safety", "--format", "sarif", "trees/fragile_mission.xml")
    assert r.exit_code == 1
    log = json.loads(r.output)["runs"][0]
    assert {rule["id"] for rule in log["tool"]["driver"]["rules"]} == {"S101", "S104"}
    s101 = next(x for x in log["results"] if x["ruleId"] == "S101")
    assert s101["locations"][0]["physicalLocation"]["artifactLocation"]["uri"] == "trees/fragile_mission.xml"
