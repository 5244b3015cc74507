"""What every runtime package shares: names in messages, signals, output paths, the progress bar.

Nothing here knows a scenario, a run or a command.
"""
