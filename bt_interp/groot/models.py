"""BT.CPP 4.8's built-in node models, as its `WriteTreeToXML(tree, true, true)` lists them.

Groot2 reads the `<TreeNodesModel>` of the FULLTREE reply (and of a `.btlog`) to draw the tree
and its ports; BT.CPP always includes its built-ins there. This is that interface data: per ID,
the kind and the ports `(direction, name, C++ type or None, default or None, description)`,
written to match what BT.CPP 4.8.2 sends, so Groot2 shows a Python-run tree as it shows a C++
one. Our built-ins that BT.CPP 4.8 does not have (TryCatch, SequenceStar) are described from our
registry when a tree uses them.
"""

from __future__ import annotations

_STATUS = "BT::NodeStatus"
_UINT = "unsigned int"
_ENTRY = (("input", "entry", "BT::Any", None, "Entry to check"),)


def _loop(tp: str, queue: str) -> tuple:
    return (("output", "value", tp, None, ""),
            ("input", "if_empty", _STATUS, "SUCCESS", "Status to return if queue is empty: SUCCESS, FAILURE, SKIPPED"),
            ("inout", "queue", f"std::shared_ptr<std::deque<{queue}, std::allocator<{queue}> > >", None, ""))


def _switch(n: int) -> tuple:
    return tuple(("input", f"case_{i}", "std::string", None, "") for i in range(n, 0, -1)) + \
        (("input", "variable", "std::string", None, ""),)


BUILTIN_MODELS: dict[str, tuple[str, tuple]] = {
    "AlwaysFailure": ("Action", ()),
    "AlwaysSuccess": ("Action", ()),
    "AsyncFallback": ("Control", ()),
    "AsyncSequence": ("Control", ()),
    "Delay": ("Decorator", (("input", "delay_msec", _UINT, None, "Tick the child after a few milliseconds"),)),
    "Fallback": ("Control", ()),
    "ForceFailure": ("Decorator", ()),
    "ForceSuccess": ("Decorator", ()),
    "IfThenElse": ("Control", ()),
    "Inverter": ("Decorator", ()),
    "KeepRunningUntilFailure": ("Decorator", ()),
    "LoopBool": ("Decorator", _loop("bool", "bool")),
    "LoopDouble": ("Decorator", _loop("double", "double")),
    "LoopInt": ("Decorator", _loop("int", "int")),
    "LoopString": ("Decorator", _loop("std::string", "std::string")),
    "Parallel": ("Control", (
        ("input", "failure_count", "int", "1", "number of children that need to fail to trigger a FAILURE"),
        ("input", "success_count", "int", "-1", "number of children that need to succeed to trigger a SUCCESS"))),
    "ParallelAll": ("Control", (
        ("input", "max_failures", "int", "1",
         "If the number of children returning FAILURE exceeds this value, ParallelAll returns FAILURE"),)),
    "Precondition": ("Decorator", (("input", "else", _STATUS, "FAILURE", "Return status if condition is false"),
                                   ("input", "if", "std::string", None, ""))),
    "ReactiveFallback": ("Control", ()),
    "ReactiveSequence": ("Control", ()),
    "Repeat": ("Decorator", (("input", "num_cycles", "int", None,
                              "Repeat a successful child up to N times. Use -1 to create an infinite loop."),)),
    "RetryUntilSuccessful": ("Decorator", (("input", "num_attempts", "int", None,
                                            "Execute again a failing child up to N times. Use -1 to create an "
                                            "infinite loop."),)),
    "RunOnce": ("Decorator", (("input", "then_skip", "bool", "true",
                               "If true, skip after the first execution, otherwise return the same NodeStatus "
                               "returned once by the child."),)),
    "Script": ("Action", (("input", "code", "std::string", None, "Piece of code that can be parsed"),)),
    "ScriptCondition": ("Condition", (("input", "code", "BT::AnyTypeAllowed", None,
                                       "Piece of code that can be parsed. Must return false or true"),)),
    "Sequence": ("Control", ()),
    "SequenceWithMemory": ("Control", ()),
    "SetBlackboard": ("Action", (
        ("inout", "output_key", "BT::AnyTypeAllowed", None, "Name of the blackboard entry where the value should be "
                                                            "written"),
        ("input", "value", "BT::AnyTypeAllowed", None, "Value to be written into the output_key"))),
    "SkipUnlessUpdated": ("Decorator", _ENTRY),
    "Sleep": ("Action", (("input", "msec", _UINT, None, ""),)),
    "SubTree": ("SubTree", (("input", "_autoremap", "bool", "false",
                             "If true, all the ports with the same name will be remapped"),)),
    "Switch2": ("Control", _switch(2)),
    "Switch3": ("Control", _switch(3)),
    "Switch4": ("Control", _switch(4)),
    "Switch5": ("Control", _switch(5)),
    "Switch6": ("Control", _switch(6)),
    "Timeout": ("Decorator", (("input", "msec", _UINT, None,
                               "After a certain amount of time, halt() the child if it is still running."),)),
    "UnsetBlackboard": ("Action", (("input", "key", "std::string", None, "Key of the entry to remove"),)),
    "WaitValueUpdate": ("Decorator", _ENTRY),
    "WasEntryUpdated": ("Action", _ENTRY),
    "WhileDoElse": ("Control", ()),
}

__all__ = ["BUILTIN_MODELS"]
