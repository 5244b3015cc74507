"""One exit-status scheme for every ``mmgen`` command (README "Exit status").

0  done: the command did what was asked (a simulation: every robot arrived)
1  ran, but the answer is negative: a simulation or campaign that did not converge
2  bad input or usage: nothing was run; one line names the problem
3  environment: no C compiler, a file that cannot be read or written, a lost cluster
128 + N  stopped by signal N (130 Ctrl-C, 143 SIGTERM), the shell's convention; what
   was computed so far is saved first
"""
DONE = 0
NOT_CONVERGED = 1
USAGE = 2
ENVIRONMENT = 3


def stopped_by(signum: int) -> int:
    """The exit status of a command stopped by signal ``signum``."""
    return 128 + int(signum)
