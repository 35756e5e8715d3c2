"""Plugins shipped with bt_interp: the paper's AUV conditions and actions (entry point `auv`)."""
