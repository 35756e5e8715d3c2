"""Ticking a built tree: the tree and its run loop, the compiled fast path, status changes (watch,
trace), the blackboard, clocks, scripted conditions, and the registry of what plugins declare.  It
reads no file.
"""
