"""Flying a tree file end to end (`run_file`): the observer, the verdict and exit code, harm measures,
pacing, the overrun watch, btrun's own output, and the project's settings.
"""
