"""What every runtime package shares: names in messages, signals, output paths, the progress bar,
reading a TOML input file (toml_read).

Nothing here knows a scenario, a run or a command.
"""
