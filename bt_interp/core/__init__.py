"""What every layer shares: the error family, the parsed model, node statuses, the mission hooks (a
domain's word on how a run ends), how a run is interrupted, importing a plugin file, and the one
safe way to read and write files.
"""
