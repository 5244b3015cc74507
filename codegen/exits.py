"""One exit-status scheme for every ``mmgen`` command (README "Exit status").

0  done: the command did what was asked (a simulation: every robot arrived)
1  ran, but the answer is negative: a simulation or campaign that did not converge
2  bad input or usage: nothing was run; one line names the problem
3  environment: no C compiler, a file that cannot be read or written, a lost cluster
"""
DONE = 0
NOT_CONVERGED = 1
USAGE = 2
ENVIRONMENT = 3
