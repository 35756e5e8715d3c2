"""bt_interp: a behaviour-tree interpreter for mission-critical autonomy."""
