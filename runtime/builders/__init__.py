"""Scenarios built in code: the paper's reconstruction (paper.py) and random feasible ones (random.py)."""
