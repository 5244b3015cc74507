"""The commands of the code-generation layer (``mmgen generate``, ``mmgen verify``) and the
command-line rules every ``mmgen`` command shares (:mod:`.rules`).

The ``mmgen`` entry point itself lives at the top of the tree (the runtime
layer's commands, runtime/commands/main.py) and dispatches here by name;
nothing in this package knows the runtime exists.
"""
